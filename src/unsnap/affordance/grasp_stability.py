"""Squeeze stability of a flat-pad grasp: whether the part, squeezed between two parallel
pads, can turn to a narrower orientation between them.

Why: two flat pads pushing with force F do work F * (loss of pad separation) when the part
turns between them, so a part rolls toward a local minimum of its width (its breadth
across the pads). An ellipsoid squeezed along its long or middle axis turns toward the
short one however well the normals are aligned; MuJoCo's soft friction lets it creep there
under the couple. The measure, per pair: the pads' separation w(d') for closing axes d'
turned by a few angles about several axes perpendicular to the planned axis d, each pad
resting on the points of its own footprint that stand out most along d' (the local hull);
`drop` = w(d) - min over the turned axes of w(d') [m]. drop <= 0: the planned axis is a local
minimum of the width at that angle (a flat face: any turn lifts the pad on its rim); drop > 0:
the part can turn by that angle and close the pads by `drop`.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from unsnap.affordance.grasp_poses import perpendicular_basis
from unsnap.affordance.grasp_surface import SurfaceCloud

F64 = NDArray[np.float64]

TURN_AXES = 8  # axes perpendicular to the closing axis, evenly over 180 deg each way
TURN_ANGLES_DEG = (5.0, 10.0)


def width_drop(
    cloud: SurfaceCloud,
    p1: F64,
    p2: F64,
    *,
    axis: F64 | None = None,
    radius: float,
    reach: float,
    angles_deg: tuple[float, ...] = TURN_ANGLES_DEG,
    n_axes: int = TURN_AXES,
) -> F64:
    """(n, len(angles_deg)) drop of the pads' separation [m] when the closing axis of each
    pair (n, 3) p1, p2 turns by each angle [deg] toward the worst of `n_axes` directions.

    axis: (n, 3) unit closing axes, the direction the pad at p1 pushes; None = p1 -> p2.
    radius: pad footprint radius [m]; reach: how far beyond the pad plane a point still
    counts [m] (as `SurfaceCloud.patch`)."""
    n = len(p1)
    k = len(angles_deg)
    if n == 0:
        return np.zeros((0, k))
    if axis is None:
        d = p2 - p1
        d = d / np.maximum(np.linalg.norm(d, axis=1), 1e-15)[:, None]
    else:
        d = np.asarray(axis, dtype=float)
    u, v = perpendicular_basis(d)
    phi = 2.0 * math.pi * np.arange(n_axes) / n_axes
    a = np.cos(phi)[None, :, None] * u[:, None] + np.sin(phi)[None, :, None] * v[:, None]
    t = np.radians(np.asarray(angles_deg, float))
    # (n, k, n_axes, 3): turned axes, then the unturned one last
    turned = (
        np.cos(t)[None, :, None, None] * d[:, None, None]
        + np.sin(t)[None, :, None, None] * a[:, None]
    )
    dirs = np.concatenate([turned.reshape(n, -1, 3), d[:, None]], axis=1)  # (n, J, 3)

    # pad 1 at p1 pushes along +d, pad 2 at p2 along -d
    contacts = np.concatenate([p1, p2])
    squeeze = np.concatenate([d, -d])
    # a point at height s < 0 below the pad plane, within `radius` of the contact, stands
    # at most s cos t + radius sin t above the plane turned by t through the contact: below
    # -radius tan t it cannot stand out beyond the contact, which stays in the set
    below = radius * math.tan(float(t.max())) + 1e-6
    owner, idx, _, _ = cloud.footprint(contacts, squeeze, radius=radius, reach=reach, min_s=-below)
    # every contact keeps itself, so no footprint is empty
    owner = np.concatenate([owner, np.arange(2 * n)])
    pts = np.concatenate([cloud.points[idx], contacts])
    order = np.argsort(owner, kind="stable")
    owner, pts = owner[order], pts[order]
    pair = owner % n
    sign = np.where(owner < n, -1.0, 1.0)  # pad 1 touches the min of x.d', pad 2 the max
    proj = sign[:, None] * np.einsum("mi,mji->mj", pts, dirs[pair])
    start = np.flatnonzero(np.r_[True, owner[1:] != owner[:-1]])
    ext = np.maximum.reduceat(proj, start, axis=0)  # (2n, J): support of each pad
    width = ext[:n] + ext[n:]  # max over N2 of x.d' - min over N1 of x.d'
    w_planned = width[:, -1]
    turned_w = width[:, :-1].reshape(n, k, n_axes)
    return w_planned[:, None] - turned_w.min(axis=2)
