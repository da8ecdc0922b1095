"""Rotation helpers for the 1 kHz loop, on plain floats (a few times cheaper than the
general numpy versions in `unsnap.geometry.se3`, which they match to rounding; see
tests/control/test_fast_so3.py), and the same maps for compiled kernels (below the float
functions: 3x3 matrices as 9-tuples), which give the float functions' results to the bit."""

from __future__ import annotations

import math

import numpy as np

from unsnap.control.compiled import compiled, fma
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


# ---------------------------------------------------------------- compiled forms
# The same maps inside compiled kernels (`unsnap.control.compiled`), on 3x3 matrices held
# as 9-tuples (row-major): what the float functions above compute, to the bit where they
# used numpy's 3x3 product (see `mul`), without an array per call.

Mat9 = tuple[float, float, float, float, float, float, float, float, float]


@compiled
def mat9(a: F64, i: int, stride: int) -> Mat9:
    """The 3x3 block of the flat array a whose (0, 0) is a[i], rows `stride` apart."""
    j, k = i + stride, i + 2 * stride
    return (a[i], a[i + 1], a[i + 2], a[j], a[j + 1], a[j + 2], a[k], a[k + 1], a[k + 2])


@compiled
def mul(A: Mat9, B: Mat9) -> Mat9:
    """A B, each entry summed as numpy's 3x3 `A.dot(B)` sums it (fma, k = 0, 1, 2)."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return (
        fma(a2, b6, fma(a1, b3, a0 * b0)),
        fma(a2, b7, fma(a1, b4, a0 * b1)),
        fma(a2, b8, fma(a1, b5, a0 * b2)),
        fma(a5, b6, fma(a4, b3, a3 * b0)),
        fma(a5, b7, fma(a4, b4, a3 * b1)),
        fma(a5, b8, fma(a4, b5, a3 * b2)),
        fma(a8, b6, fma(a7, b3, a6 * b0)),
        fma(a8, b7, fma(a7, b4, a6 * b1)),
        fma(a8, b8, fma(a7, b5, a6 * b2)),
    )


@compiled
def mul_t(A: Mat9, B: Mat9) -> Mat9:
    """A B^T, summed as numpy's `A.dot(B.T)`."""
    a0, a1, a2, a3, a4, a5, a6, a7, a8 = A
    b0, b1, b2, b3, b4, b5, b6, b7, b8 = B
    return (
        fma(a2, b2, fma(a1, b1, a0 * b0)),
        fma(a2, b5, fma(a1, b4, a0 * b3)),
        fma(a2, b8, fma(a1, b7, a0 * b6)),
        fma(a5, b2, fma(a4, b1, a3 * b0)),
        fma(a5, b5, fma(a4, b4, a3 * b3)),
        fma(a5, b8, fma(a4, b7, a3 * b6)),
        fma(a8, b2, fma(a7, b1, a6 * b0)),
        fma(a8, b5, fma(a7, b4, a6 * b3)),
        fma(a8, b8, fma(a7, b7, a6 * b6)),
    )


@compiled
def _log_near_pi(E: Mat9) -> tuple[float, float, float]:
    """`geometry.se3.matrix_to_rotvec` (Shepperd's quaternion, then its log) on plain
    floats: the branch of `rotvec_between` within 1e-6 of pi."""
    e0, e1, e2, e3, e4, e5, e6, e7, e8 = E
    tr = e0 + e4 + e8
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        qw, qx, qy, qz = 0.25 * s, (e7 - e5) / s, (e2 - e6) / s, (e3 - e1) / s
    elif e0 > e4 and e0 > e8:
        s = 2.0 * math.sqrt(1.0 + e0 - e4 - e8)
        qw, qx, qy, qz = (e7 - e5) / s, 0.25 * s, (e1 + e3) / s, (e2 + e6) / s
    elif e4 > e8:
        s = 2.0 * math.sqrt(1.0 + e4 - e0 - e8)
        qw, qx, qy, qz = (e2 - e6) / s, (e1 + e3) / s, 0.25 * s, (e5 + e7) / s
    else:
        s = 2.0 * math.sqrt(1.0 + e8 - e0 - e4)
        qw, qx, qy, qz = (e3 - e1) / s, (e2 + e6) / s, (e5 + e7) / s, 0.25 * s
    for _ in range(2):  # matrix_to_quat normalises, and quat_to_rotvec once more
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
        if qw < 0:
            qw, qx, qy, qz = -qw, -qx, -qy, -qz
    s = math.sqrt(qx * qx + qy * qy + qz * qz)
    if s < 1e-9:
        return 2.0 * qx, 2.0 * qy, 2.0 * qz
    angle = 2.0 * math.atan2(s, qw)
    return qx / s * angle, qy / s * angle, qz / s * angle


@compiled
def log_of(E: Mat9) -> tuple[float, float, float]:
    """Rotation vector [rad] of the rotation E, angle in [0, pi]: `rotvec_between`'s map
    after its product."""
    e0, e1, e2, e3, e4, e5, e6, e7, e8 = E
    wx = 0.5 * (e7 - e5)
    wy = 0.5 * (e2 - e6)
    wz = 0.5 * (e3 - e1)
    s = math.sqrt(wx * wx + wy * wy + wz * wz)
    c = 0.5 * (e0 + e4 + e8 - 1.0)
    if s < 1e-6 and c < 0.0:
        return _log_near_pi(E)
    k = math.atan2(s, c) / s if s > 1e-12 else 1.0
    return k * wx, k * wy, k * wz


@compiled
def exp_of(x: float, y: float, z: float) -> Mat9:
    """`exp_rotvec` as a 9-tuple."""
    t2 = x * x + y * y + z * z
    if t2 < 1e-16:
        a, b = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0
    else:
        t = math.sqrt(t2)
        a, b = math.sin(t) / t, (1.0 - math.cos(t)) / t2
    return (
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


@compiled
def rot_of(T: F64) -> Mat9:
    """The rotation block T[:3, :3] of a (3, 3) or (4, 4) array."""
    return (T[0, 0], T[0, 1], T[0, 2], T[1, 0], T[1, 1], T[1, 2], T[2, 0], T[2, 1], T[2, 2])
