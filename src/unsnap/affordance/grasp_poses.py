"""Gripper poses for contact pairs: the gripper's x axis along the closing axis (the contact
axis, or the pairs' own axis where flat pads touch a curved part off that line), its approach
axis z swept about that axis, the grasp centre (TCP) at the contacts' midpoint.

Gripper frame as in `unsnap.models.hande`: origin at the flange, z = approach,
x = finger travel, TCP at (0, 0, tcp_offset). Poses are `T_part_gripper` (4, 4).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

FLIP_Z = np.diag([-1.0, -1.0, 1.0, 1.0])
"""T_gripper_twin: the same grasp with the fingers swapped (180 deg about the approach axis)."""


def perpendicular_basis(axis: F64) -> tuple[F64, F64]:
    """Two unit vectors (n, 3) u, v with (axis, u, v) right-handed and orthonormal.

    u is the part-frame axis least aligned with `axis`, orthogonalised, so that the basis
    (and the sweep's first angle) is a deterministic function of the axis.
    """
    a = np.abs(axis)
    ref = np.zeros_like(axis)
    ref[np.arange(len(axis)), np.argmin(a, axis=1)] = 1.0
    u = ref - (ref * axis).sum(axis=1, keepdims=True) * axis
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    v = np.cross(axis, u)
    return u, v


def sweep_poses(
    p1: F64,
    p2: F64,
    *,
    rotation_steps: int,
    depth_offsets: tuple[float, ...],
    tcp_offset: float,
    axis: F64 | None = None,
) -> tuple[F64, I64, F64]:
    """All gripper poses for (n, 3) contact pairs, finger -x on p1 and +x on p2.

    axis: (n, 3) unit closing axes (the gripper's x); None = along p1 -> p2.
    Returns (T_part_gripper (m, 4, 4), pair index (m,), depth offset (m,) [m]) with
    m = n * len(depth_offsets) * rotation_steps, ordered pair-major.
    """
    n = len(p1)
    if axis is None:
        x = p2 - p1
        x /= np.linalg.norm(x, axis=1, keepdims=True)
    else:
        x = np.asarray(axis, dtype=float)
    u, v = perpendicular_basis(x)
    mid = 0.5 * (p1 + p2)
    ang = 2.0 * math.pi * np.arange(rotation_steps) / rotation_steps
    dep = np.asarray(depth_offsets, dtype=float)
    k, r = len(dep), rotation_steps
    # (n, k, r, 3)
    z = (
        np.cos(ang)[None, None, :, None] * u[:, None, None, :]
        + np.sin(ang)[None, None, :, None] * v[:, None, None, :]
    )
    z = np.broadcast_to(z, (n, k, r, 3))
    xx = np.broadcast_to(x[:, None, None, :], (n, k, r, 3))
    y = np.cross(z, xx)
    T = np.zeros((n, k, r, 4, 4))
    T[..., :3, 0] = xx
    T[..., :3, 1] = y
    T[..., :3, 2] = z
    # TCP at the midpoint, shifted by the depth offset along the approach axis
    T[..., :3, 3] = mid[:, None, None, :] - (tcp_offset - dep[None, :, None, None]) * z
    T[..., 3, 3] = 1.0
    pair = np.broadcast_to(np.arange(n)[:, None, None], (n, k, r)).reshape(-1)
    depth = np.broadcast_to(dep[None, :, None], (n, k, r)).reshape(-1)
    return T.reshape(-1, 4, 4), pair.astype(np.int64), depth.astype(float)


def retreat(T_part_gripper: F64, distance: float) -> F64:
    """(m, 4, 4) poses backed off by `distance` [m] against their approach axis."""
    out = T_part_gripper.copy()
    out[:, :3, 3] -= distance * out[:, :3, 2]
    return out
