"""Validation of the controller's run-time inputs: finite numbers of the right shape and
proper rigid transforms. Invalid input is rejected (the caller holds), never clipped into
something that moves the arm."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.compiled import as_c64, compiled
from unsnap.geometry.se3 import F64


def finite_vector(x: ArrayLike | None, n: int) -> bool:
    """True when x is an (n,) array of finite numbers."""
    if x is None:
        return False
    if type(x) is np.ndarray and x.dtype == np.float64:
        # A few python floats are checked faster one by one than by a numpy reduction.
        return x.shape == (n,) and all(map(math.isfinite, x.tolist()))
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.shape == (n,) and bool(np.isfinite(a).all())


def valid_transform(T: ArrayLike | None, *, tol: float = 1e-6) -> bool:
    """True when T is a finite (4, 4) rigid transform: orthonormal right-handed rotation
    (to `tol`), bottom row (0, 0, 0, 1)."""
    if T is None:
        return False
    try:
        a = as_c64(T)
    except (TypeError, ValueError):
        return False
    if a.shape != (4, 4):
        return False
    return bool(_rigid(a, float(tol)))


@compiled
def _rigid(a: F64, tol: float) -> bool:
    """`valid_transform`'s test of a (4, 4) float array, the float form's operations."""
    # A sum of floats is finite only when every term is (inf - inf is nan).
    s = 0.0
    for i in range(3):
        r = 0.0
        for j in range(4):
            r += a[i, j]
        s = r if i == 0 else s + r
    if not math.isfinite(s):
        return False
    if not (a[3, 0] == 0.0 and a[3, 1] == 0.0 and a[3, 2] == 0.0 and a[3, 3] == 1.0):
        return False
    a0, a1, a2 = a[0, 0], a[0, 1], a[0, 2]
    b0, b1, b2 = a[1, 0], a[1, 1], a[1, 2]
    c0, c1, c2 = a[2, 0], a[2, 1], a[2, 2]
    # R R^T = I (unit, orthogonal rows) and det R > 0 (right-handed).
    if (
        abs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0) > tol
        or abs(b0 * b0 + b1 * b1 + b2 * b2 - 1.0) > tol
        or abs(c0 * c0 + c1 * c1 + c2 * c2 - 1.0) > tol
        or abs(a0 * b0 + a1 * b1 + a2 * b2) > tol
        or abs(a0 * c0 + a1 * c1 + a2 * c2) > tol
        or abs(b0 * c0 + b1 * c1 + b2 * c2) > tol
    ):
        return False
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    return det > 0.0


def warm_input_check() -> None:
    """Compile (or load from numba's cache) `valid_transform`'s kernel: call when the
    object that will check targets per tick is built."""
    _rigid(np.eye(4), 1e-6)
