"""JSON-safe conversion of the numbers inside messages: arrays with a checked shape, poses as
4x4 nested lists, optional values as null.

JSON is the wire encoding (stdlib, readable in a packet dump, no extra dependency; msgpack is
not a dependency of unsnap). Python writes a float with its shortest repr, which reads back to
the same float, so arrays round-trip bit for bit. NaN and infinity are not JSON: encoding a
non-finite number raises `MessageError`, except where a field is optional (a lost hand pose
is sent as null).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from unsnap.geometry.se3 import F64
from unsnap.teleop.transport.errors import MessageError


def array_out(value: Any, *, shape: tuple[int, ...] | None, field: str, schema: str) -> list:
    """An array as nested lists of floats; raises when the shape differs from `shape` (None:
    any shape) or a value is not finite."""
    a = np.asarray(value, dtype=float)
    if shape is not None and a.shape != shape:
        raise MessageError(f"expected shape {shape}, got {a.shape}", schema=schema, field=field)
    if not np.all(np.isfinite(a)):
        raise MessageError("values must be finite", schema=schema, field=field)
    return a.tolist()


def array_in(value: Any, *, shape: tuple[int, ...] | None, field: str, schema: str) -> F64:
    """The inverse of `array_out`: a float64 array of `shape` (None: any shape)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError, RecursionError):
        raise MessageError("expected an array of numbers", schema=schema, field=field) from None
    if shape is not None and a.shape != shape:
        raise MessageError(f"expected shape {shape}, got {a.shape}", schema=schema, field=field)
    if not np.all(np.isfinite(a)):
        raise MessageError("values must be finite", schema=schema, field=field)
    return a


def pose_out(T: Any, *, field: str, schema: str) -> list:
    return array_out(T, shape=(4, 4), field=field, schema=schema)


def pose_in(value: Any, *, field: str, schema: str) -> F64:
    return array_in(value, shape=(4, 4), field=field, schema=schema)


def number_in(body: Mapping[str, Any], key: str, *, schema: str, finite: bool = True) -> float:
    v = get(body, key, schema=schema)
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise MessageError(f"expected a number, got {v!r}", schema=schema, field=key)
    try:
        f = float(v)
    except OverflowError:  # an integer beyond float
        raise MessageError("must be finite", schema=schema, field=key) from None
    if finite and not math.isfinite(f):
        raise MessageError("must be finite", schema=schema, field=key)
    return f


def number_out(v: float, *, field: str, schema: str) -> float:
    f = float(v)
    if not math.isfinite(f):
        raise MessageError(f"must be finite, got {f}", schema=schema, field=field)
    return f


def bool_in(body: Mapping[str, Any], key: str, *, schema: str) -> bool:
    v = get(body, key, schema=schema)
    if not isinstance(v, bool):
        raise MessageError(f"expected true or false, got {v!r}", schema=schema, field=key)
    return v


def str_in(body: Mapping[str, Any], key: str, *, schema: str) -> str:
    v = get(body, key, schema=schema)
    if not isinstance(v, str):
        raise MessageError(f"expected a string, got {v!r}", schema=schema, field=key)
    return v


def get(body: Mapping[str, Any], key: str, *, schema: str) -> Any:
    if not isinstance(body, Mapping):
        raise MessageError("expected an object", schema=schema)
    if key not in body:
        raise MessageError("missing", schema=schema, field=key)
    return body[key]


def mapping_in(body: Mapping[str, Any], key: str, *, schema: str) -> Mapping[str, Any]:
    v = get(body, key, schema=schema)
    if not isinstance(v, Mapping):
        raise MessageError("expected an object", schema=schema, field=key)
    return v


def list_in(body: Mapping[str, Any], key: str, *, schema: str) -> list:
    v = get(body, key, schema=schema)
    if not isinstance(v, list):
        raise MessageError("expected a list", schema=schema, field=key)
    return v
