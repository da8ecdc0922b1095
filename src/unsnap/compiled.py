"""Compiled kernels: numba in nopython mode, machine code cached on disk. Every package
that compiles per-step math (the hook law in affordance, the control tick, the sim's
loops) decorates it with these, so the cache rules live in one place.

The machine code is kept beside the source (`__pycache__`) or in numba's user cache; where
neither can be written (a read-only install with no writable home) a kernel is compiled per
process instead. Compiled code is plain IEEE double arithmetic (no fast-math, no
contraction), so it gives the interpreter's results to the bit. numba compiles a function
on its first call with new argument types, which is why owners in a real-time loop call
theirs once when they are built.

The cache trap: numba checks a cached kernel only against its own file, so a kernel that
calls (inlines) a compiled function of another file would go on running that callee as it
was when the cache was written. `compiled_calling(*callees)` and `compiled_keyed_on(*files)`
key the cache on those files too (their modification time and size).
"""

from __future__ import annotations

import inspect
import os
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any, TypeVar, cast

import numba

_Fn = TypeVar("_Fn", bound=Callable[..., Any])


def files_stamp(files: Iterable[str | Path]) -> tuple[tuple[str, float, int], ...]:
    """(name, mtime, size) of each file, in path order: what a kernel's cache is keyed on."""
    out = []
    for f in sorted({str(f) for f in files}):
        st = os.stat(f)
        out.append((Path(f).name, st.st_mtime, st.st_size))
    return tuple(out)


def compiled_keyed_on(*files: str | Path) -> Callable[[_Fn], _Fn]:
    """`compiled`, its disk cache stale also when one of `files` changes."""
    stamp = files_stamp(files)

    def wrap(fn: _Fn) -> _Fn:
        try:
            d = numba.njit(cache=True)(fn)
        except RuntimeError:  # "cannot cache function ...: no locator available"
            return cast(_Fn, numba.njit(fn))
        if stamp:
            index: Any = getattr(getattr(d, "_cache", None), "_cache_file", None)
            if not hasattr(index, "_source_stamp"):  # another numba's internals: no disk cache
                return cast(_Fn, numba.njit(fn))
            index._source_stamp = (index._source_stamp, stamp)
        return cast(_Fn, d)

    return wrap


def compiled_calling(*callees: Callable[..., Any]) -> Callable[[_Fn], _Fn]:
    """`compiled` for a function that calls the compiled `callees` of other files (directly
    or through each other): keyed on their files too."""
    return compiled_keyed_on(*(inspect.getfile(getattr(c, "py_func", c)) for c in callees))


def compiled(fn: _Fn) -> _Fn:
    """`fn` compiled by numba and cached on disk (a function that calls compiled functions
    of other files needs `compiled_calling` or `compiled_keyed_on`)."""
    return compiled_keyed_on()(fn)
