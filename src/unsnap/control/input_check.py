"""Validation of the controller's run-time inputs: finite numbers of the right shape and
proper rigid transforms. Invalid input is rejected (the caller holds), never clipped into
something that moves the arm."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike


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
        a = np.asarray(T, dtype=float)
    except (TypeError, ValueError):
        return False
    if a.shape != (4, 4):
        return False
    r0, r1, r2, r3 = a.tolist()
    # A sum of floats is finite only when every term is (inf - inf is nan).
    if not math.isfinite(sum(r0) + sum(r1) + sum(r2)):
        return False
    if r3 != [0.0, 0.0, 0.0, 1.0]:
        return False
    a0, a1, a2, _ = r0
    b0, b1, b2, _ = r1
    c0, c1, c2, _ = r2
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
