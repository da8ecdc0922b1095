"""SE(3), SO(3) and unit-quaternion helpers in plain numpy.

Conventions (DESIGN §3): quaternions are (w, x, y, z); `T_a_b` is the 4x4 homogeneous
transform mapping coordinates in frame b to frame a; rotation vectors are axis * angle [rad].
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]

_EPS = 1e-12


def skew(v: ArrayLike) -> F64:
    """(3,) -> (3, 3) cross-product matrix, skew(a) @ b == cross(a, b)."""
    x, y, z = np.asarray(v, dtype=float)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


# ---------------------------------------------------------------- quaternions (w, x, y, z)


def quat_normalize(q: ArrayLike) -> F64:
    """Unit quaternion with a non-negative w (a canonical sign)."""
    q = np.asarray(q, dtype=float)
    n = float(np.linalg.norm(q))
    if not math.isfinite(n) or n < _EPS:
        raise ValueError(f"cannot normalise quaternion {q!r}")
    q = q / n
    return -q if q[0] < 0 else q


def quat_mul(a: ArrayLike, b: ArrayLike) -> F64:
    """Hamilton product a * b (rotation b first, then a)."""
    aw, ax, ay, az = np.asarray(a, dtype=float)
    bw, bx, by, bz = np.asarray(b, dtype=float)
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_conj(q: ArrayLike) -> F64:
    q = np.asarray(q, dtype=float)
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_to_matrix(q: ArrayLike) -> F64:
    """(4,) unit quaternion -> (3, 3) rotation matrix."""
    w, x, y, z = quat_normalize(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: ArrayLike) -> F64:
    """(3, 3) rotation matrix -> (4,) unit quaternion with w >= 0 (Shepperd's method)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    return quat_normalize(q)


def quat_from_axis_angle(axis: ArrayLike, angle: float) -> F64:
    """Rotation of `angle` [rad] about `axis` (any non-zero length)."""
    a = np.asarray(axis, dtype=float)
    n = float(np.linalg.norm(a))
    if n < _EPS:
        raise ValueError("rotation axis has zero length")
    h = 0.5 * angle
    return np.concatenate([[math.cos(h)], math.sin(h) * a / n])


def rotvec_to_quat(rv: ArrayLike) -> F64:
    rv = np.asarray(rv, dtype=float)
    angle = float(np.linalg.norm(rv))
    if angle < 1e-9:
        q = np.array([1.0, 0.5 * rv[0], 0.5 * rv[1], 0.5 * rv[2]])
        return q / np.linalg.norm(q)
    return quat_from_axis_angle(rv, angle)


def quat_to_rotvec(q: ArrayLike) -> F64:
    """Unit quaternion -> rotation vector with angle in [0, pi]."""
    w, x, y, z = quat_normalize(q)
    v = np.array([x, y, z])
    s = float(np.linalg.norm(v))
    if s < 1e-9:
        return 2.0 * v  # small-angle limit, w ~ 1
    angle = 2.0 * math.atan2(s, w)
    return v / s * angle


def rotvec_to_matrix(rv: ArrayLike) -> F64:
    """SO(3) exponential map (Rodrigues)."""
    rv = np.asarray(rv, dtype=float)
    theta = float(np.linalg.norm(rv))
    K = skew(rv)
    if theta < 1e-9:
        return np.eye(3) + K
    return np.eye(3) + math.sin(theta) / theta * K + (1 - math.cos(theta)) / theta**2 * (K @ K)


def matrix_to_rotvec(R: ArrayLike) -> F64:
    """SO(3) logarithm, angle in [0, pi]."""
    return quat_to_rotvec(matrix_to_quat(R))


def quat_slerp(a: ArrayLike, b: ArrayLike, s: float) -> F64:
    """Spherical interpolation from a (s=0) to b (s=1) along the shorter arc."""
    a = quat_normalize(a)
    b = quat_normalize(b)
    if float(np.dot(a, b)) < 0:
        b = -b
    d = quat_to_rotvec(quat_mul(quat_conj(a), b))
    return quat_normalize(quat_mul(a, rotvec_to_quat(s * d)))


def quat_angle(a: ArrayLike, b: ArrayLike) -> float:
    """Angle [rad] of the rotation between a and b: 2 acos(|a . b|), in [0, pi]."""
    d = abs(float(np.dot(quat_normalize(a), quat_normalize(b))))
    return 2.0 * math.acos(min(1.0, d))


def orientation_distance(a: ArrayLike, b: ArrayLike) -> float:
    """Orientation distance in [0, 1]: 0 for the same orientation, 1 for 180 deg apart.

    The quaternion inner product mapped linearly in angle (DESIGN §4.2).
    """
    return quat_angle(a, b) / math.pi


# ---------------------------------------------------------------- homogeneous transforms


def make_transform(R: ArrayLike | None = None, p: ArrayLike | None = None) -> F64:
    """(3, 3) rotation and (3,) translation -> (4, 4) transform."""
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = np.asarray(R, dtype=float)
    if p is not None:
        T[:3, 3] = np.asarray(p, dtype=float)
    return T


def pose_to_transform(position: ArrayLike, quat: ArrayLike) -> F64:
    return make_transform(quat_to_matrix(quat), position)


def transform_to_pose(T: ArrayLike) -> tuple[F64, F64]:
    """(4, 4) -> (position (3,), quaternion (4,))."""
    T = np.asarray(T, dtype=float)
    return T[:3, 3].copy(), matrix_to_quat(T[:3, :3])


def transform_inverse(T: ArrayLike) -> F64:
    T = np.asarray(T, dtype=float)
    R = T[:3, :3]
    out = np.eye(4)
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def transform_points(T: ArrayLike, points: ArrayLike) -> F64:
    """Apply T to (n, 3) or (3,) points."""
    T = np.asarray(T, dtype=float)
    pts = np.asarray(points, dtype=float)
    return pts @ T[:3, :3].T + T[:3, 3]


def transform_wrench(T_a_b: ArrayLike, wrench_b: ArrayLike) -> F64:
    """Express a wrench (force, torque about b's origin) given in frame b in frame a, about a's origin."""
    T = np.asarray(T_a_b, dtype=float)
    w = np.asarray(wrench_b, dtype=float)
    R, p = T[:3, :3], T[:3, 3]
    f = R @ w[:3]
    return np.concatenate([f, R @ w[3:] + np.cross(p, f)])


def rotate_wrench(R_a_b: ArrayLike, wrench_b: ArrayLike) -> F64:
    """Re-express a wrench in frame a without moving its reference point."""
    R = np.asarray(R_a_b, dtype=float)
    w = np.asarray(wrench_b, dtype=float)
    return np.concatenate([R @ w[:3], R @ w[3:]])


def pose_error(T_target: ArrayLike, T_current: ArrayLike) -> F64:
    """(6,) error [m, rad]: target position minus current, and the rotation vector taking the
    current orientation to the target, both in the world frame."""
    Tt = np.asarray(T_target, dtype=float)
    Tc = np.asarray(T_current, dtype=float)
    dp = Tt[:3, 3] - Tc[:3, 3]
    dr = matrix_to_rotvec(Tt[:3, :3] @ Tc[:3, :3].T)
    return np.concatenate([dp, dr])


def pose_deviation(p0: ArrayLike, q0: ArrayLike, p: ArrayLike, q: ArrayLike) -> float:
    """The paper's object pose deviation ||p - p0|| + 2 acos(|q . q0|) [m + rad]."""
    return float(np.linalg.norm(np.asarray(p, float) - np.asarray(p0, float))) + quat_angle(q, q0)
