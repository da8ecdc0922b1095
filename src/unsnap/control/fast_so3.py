"""Rotation helpers for the 1 kHz loop, on plain floats (a few times cheaper than the
general numpy versions in `unsnap.geometry.se3`, which they match to rounding; see
tests/control/test_fast_so3.py)."""

from __future__ import annotations

import math

import numpy as np

from unsnap.geometry.se3 import F64, matrix_to_rotvec

Vec3 = tuple[float, float, float]


def rotvec_between(R_target: F64, R: F64) -> Vec3:
    """Rotation vector [rad] of R_target R^T (world frame): the rotation that takes R to
    R_target, angle in [0, pi]."""
    E = np.asarray(R_target).dot(R.T)  # ndarray.dot: the same BLAS call as @, less overhead
    e = E.ravel().tolist()  # python floats: indexing them is far cheaper than numpy's
    wx = 0.5 * (e[7] - e[5])
    wy = 0.5 * (e[2] - e[6])
    wz = 0.5 * (e[3] - e[1])
    s = math.sqrt(wx * wx + wy * wy + wz * wz)
    c = 0.5 * (e[0] + e[4] + e[8] - 1.0)
    if s < 1e-6 and c < 0.0:  # near pi the skew part loses the axis
        r = matrix_to_rotvec(E)
        return float(r[0]), float(r[1]), float(r[2])
    k = math.atan2(s, c) / s if s > 1e-12 else 1.0
    return k * wx, k * wy, k * wz


def exp_rotvec(x: float, y: float, z: float) -> F64:
    """(3, 3) rotation matrix of the rotation vector (x, y, z) [rad] (Rodrigues)."""
    t2 = x * x + y * y + z * z
    if t2 < 1e-16:
        a, b = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        t = math.sqrt(t2)
        a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
    # A flat tuple reshaped is cheaper for numpy to take in than nested lists.
    return np.array(
        (
            1.0 - b * (y * y + z * z),
            -a * z + b * x * y,
            a * y + b * x * z,
            a * z + b * x * y,
            1.0 - b * (x * x + z * z),
            -a * x + b * y * z,
            -a * y + b * x * z,
            a * x + b * y * z,
            1.0 - b * (x * x + y * y),
        )
    ).reshape(3, 3)
