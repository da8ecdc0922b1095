"""Shared pieces of the property tests that feed readers bad input: the settings (few
examples, no deadline, derandomized so CI never flakes) and a strategy that breaks one
place of a valid document (a value replaced by any other, a key dropped or added).

Each reader must answer any such input with a valid object or unsnap's own error
(`UnsnapError`), never another exception."""

from __future__ import annotations

import copy
import os
from typing import Any

from hypothesis import HealthCheck, settings
from hypothesis import strategies as st

_HUNT = os.environ.get("UNSNAP_FUZZ_EXAMPLES")
PROPERTY_SETTINGS = settings(
    # CI: the same modest set of examples on every run, so a failure is reproducible and
    # nothing flakes. UNSNAP_FUZZ_EXAMPLES=5000 hunts with that many fresh random ones.
    max_examples=int(_HUNT) if _HUNT else 120,
    derandomize=not _HUNT,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)

_SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([10**400, -(10**400), 2**63, -(2**63) - 1]),  # beyond any float or int64
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 1, -1, 0.0, 1e-300, 1e300, float("nan"), float("inf")]),
    st.text(max_size=12),
    st.sampled_from(["", "nan", "inf", "1e400", "left", "right", "0x10", "yes"]),
)

ANY_VALUE: st.SearchStrategy[Any] = st.recursive(
    _SCALARS,
    lambda inner: st.one_of(
        st.lists(inner, max_size=5),
        st.dictionaries(st.text(max_size=8), inner, max_size=4),
    ),
    max_leaves=12,
)
"""A JSON- or YAML-like value of any shape: numbers beyond float and int64, NaN, strings
that look like numbers, nested lists and mappings."""


def _paths(doc: Any, here: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = [here]
    if isinstance(doc, dict):
        for k, v in doc.items():
            out += _paths(v, (*here, k))
    elif isinstance(doc, list):
        for i, v in enumerate(doc):
            out += _paths(v, (*here, i))
    return out


@st.composite
def broken(draw: st.DrawFn, doc: Any, values: st.SearchStrategy[Any] = ANY_VALUE) -> Any:
    """A deep copy of `doc` with one to three places broken: a value replaced by any
    value, a mapping key removed, or an unknown key added."""
    out = copy.deepcopy(doc)
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(out)[1:]  # not the root: the readers' any-bytes tests cover that
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = out
        for p in path[:-1]:
            parent = parent[p]
        key = path[-1]
        op = draw(st.sampled_from(["replace", "replace", "drop", "add"]))
        if op == "drop" and isinstance(parent, dict):
            del parent[key]
        elif op == "add" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(values)
        else:
            parent[key] = draw(values)
    return out
