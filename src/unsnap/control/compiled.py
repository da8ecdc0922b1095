"""How control's per-tick math is compiled: numba in nopython mode, machine code cached on
disk, plus the one primitive plain Python lacks (a fused multiply-add).

The kernels are written on float64 arrays and plain floats. They are plain IEEE double
arithmetic (no fast-math, no contraction): each float operation of the Python form they
replace gives the same bits. Where that form called numpy's BLAS for a 3x3 product
(`A.dot(B)`, `A.dot(B.T)`), the kernels use `fma` in the order OpenBLAS's kernels sum
(k = 0, 1, 2), which reproduces numpy's products to the bit on this machine class; the IK's
larger products and its solve call numpy's and scipy's own routines (`control.blas`).
tests/control/test_compiled_*.py check every kernel against the float form it replaced.

numba compiles a kernel on its first call with new argument types; the objects that own
kernels call theirs once when they are built, with the array types the tick passes
(`as_c64`), so no tick ever compiles (tests/control/test_compiled_warm.py).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

import numpy as np
from numba import types
from numba.extending import intrinsic
from numpy.typing import ArrayLike, NDArray

from unsnap.compiled import compiled_keyed_on, files_stamp

_Fn = TypeVar("_Fn", bound=Callable[..., Any])


@functools.cache
def kernel_files() -> tuple[Path, ...]:
    """Each module of unsnap.control that defines compiled code."""
    here = Path(__file__).parent
    return tuple(
        f
        for f in sorted(here.glob("*.py"))
        if "@compiled" in (text := f.read_text(encoding="utf-8")) or "@intrinsic" in text
    )


def kernel_files_stamp() -> tuple[tuple[str, float, int], ...]:
    """(name, mtime, size) of each of `kernel_files`: what every control kernel's disk
    cache is keyed on besides its own file."""
    return files_stamp(kernel_files())


def compiled(fn: _Fn) -> _Fn:
    """`unsnap.compiled.compiled`, keyed on every file of this package that defines kernels
    (`kernel_files`): most kernels here inline fast_so3's, blas's or fma, so an edit of any
    of those files must recompile them (see `unsnap.compiled` for the trap)."""
    return compiled_keyed_on(*kernel_files())(fn)


@intrinsic
def _fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.fma(*args)

    return sig, codegen


@compiled
def fma(a: float, b: float, c: float) -> float:
    """a * b + c rounded once (inside compiled code only)."""
    return _fma(a, b, c)


def as_c64(a: ArrayLike) -> NDArray[np.float64]:
    """a as the one array type the kernels are compiled for: float64, C-ordered, writable
    (no copy when it already is one; another layout would make numba compile anew)."""
    if type(a) is np.ndarray and a.dtype == np.float64:
        f = a.flags
        if f.c_contiguous and f.writeable:
            return a
    return np.array(a, dtype=np.float64, order="C")
