"""The versioned envelope around every message, and `Schema`: one message type's name, version
and body converters.

On the wire a message is one UTF-8 JSON object:

    {"schema": "unsnap.hand_command", "version": 1, "seq": 17, "stamp": 1718000000.123,
     "sender": "3f2a...", "reply_to": 16, "body": {...}}

- `schema`, `version`: what the body is. A reader accepts its own version and older ones it
  knows, and rejects newer ones with a clear `MessageError` (upgrade the other side).
- `seq`: counts the sender's messages on this topic from 0; with `sender` (a random id per
  publisher) it lets a reader drop duplicates and reordered messages and notice a restart.
- `stamp` [s]: the sender's wall clock (Unix time) when it sent. Informative only: staleness
  is judged on the receiver's own monotonic clock at arrival, so the two machines' clocks
  need not agree.
- `reply_to`: for a hand command, the `seq` of the view it answered (-1 when none); lets
  the controller measure the round trip on its own clock.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

from unsnap.teleop.transport.errors import MessageError

T = TypeVar("T")


@dataclass(frozen=True)
class Envelope:
    """The header of a received message (see the module docstring for each field)."""

    schema: str
    version: int
    seq: int
    stamp: float
    sender: str
    reply_to: int
    body: dict[str, Any]


def _int(obj: dict[str, Any], key: str, schema: str | None) -> int:
    v = obj.get(key)
    if isinstance(v, bool) or not isinstance(v, int):
        raise MessageError(f"expected an integer, got {v!r}", schema=schema, field=key)
    return v


def read_envelope(data: bytes) -> Envelope:
    """Parse the JSON envelope of `data`; raises `MessageError` when it is not one."""
    try:
        obj = json.loads(data)
    except (UnicodeDecodeError, ValueError) as e:
        raise MessageError(f"not a JSON message ({e})") from None
    except RecursionError:  # arrays or objects nested deeper than the parser's stack
        raise MessageError("not a JSON message (nested too deep)") from None
    if not isinstance(obj, dict):
        raise MessageError("a message must be a JSON object")
    schema = obj.get("schema")
    if not isinstance(schema, str):
        raise MessageError("missing or non-string", field="schema")
    stamp = obj.get("stamp")
    if isinstance(stamp, bool) or not isinstance(stamp, int | float):
        raise MessageError(f"expected a number, got {stamp!r}", schema=schema, field="stamp")
    try:
        stamp = float(stamp)
    except OverflowError:  # an integer beyond float
        raise MessageError("must be finite", schema=schema, field="stamp") from None
    if not math.isfinite(stamp):
        raise MessageError("must be finite", schema=schema, field="stamp")
    sender = obj.get("sender")
    if not isinstance(sender, str):
        raise MessageError("missing or non-string", schema=schema, field="sender")
    body = obj.get("body")
    if not isinstance(body, dict):
        raise MessageError("missing or not an object", schema=schema, field="body")
    return Envelope(
        schema=schema,
        version=_int(obj, "version", schema),
        seq=_int(obj, "seq", schema),
        stamp=stamp,
        sender=sender,
        reply_to=_int(obj, "reply_to", schema) if "reply_to" in obj else -1,
        body=body,
    )


@dataclass(frozen=True)
class Schema(Generic[T]):
    """One message type: `encode(value)` -> bytes and `decode(bytes)` -> (value, envelope).

    `to_body` turns a value into a JSON-safe dict; `from_body(body, version)` reads a body of
    any version up to `version` back into a value.
    """

    name: str
    version: int
    to_body: Callable[[T], dict[str, Any]]
    from_body: Callable[[dict[str, Any], int], T]

    def encode(
        self, value: T, *, seq: int = 0, stamp: float = 0.0, sender: str = "", reply_to: int = -1
    ) -> bytes:
        env = {
            "schema": self.name,
            "version": self.version,
            "seq": int(seq),
            "stamp": float(stamp),
            "sender": sender,
            "reply_to": int(reply_to),
            "body": self.to_body(value),
        }
        try:
            return json.dumps(env, allow_nan=False, separators=(",", ":")).encode()
        except ValueError as e:  # a non-finite float slipped past the body converter
            raise MessageError(str(e), schema=self.name) from None

    def decode(self, data: bytes) -> tuple[T, Envelope]:
        env = read_envelope(data)
        if env.schema != self.name:
            raise MessageError(f"expected schema {self.name!r}", schema=env.schema)
        if env.version > self.version:
            raise MessageError(
                f"version {env.version} is newer than this unsnap reads ({self.version}); "
                "upgrade unsnap on this machine",
                schema=env.schema,
                field="version",
            )
        if env.version < 1:
            raise MessageError(f"invalid version {env.version}", schema=env.schema, field="version")
        return self.from_body(env.body, env.version), env
