"""Antipodal contact pairs: the friction-cone test on both normals, and pair finding by
casting a ray from each sample against its normal."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, overload

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from unsnap.affordance.grasp_rays import RayScene

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

RAY_START_INSET = 1e-6  # [m] start just inside the surface so the ray never re-hits its face


def cone_cosines(p1: F64, n1: F64, p2: F64, n2: F64) -> tuple[F64, F64]:
    """Cosines of the angles between each finger's squeeze direction and the inward normal.

    p1, p2: (n, 3) contacts [m]; n1, n2: (n, 3) outward unit normals. The finger at p1
    pushes along d = (p2 - p1)/|p2 - p1|, the one at p2 along -d. Returns (c1, c2), each
    (n,): c1 = d . (-n1), c2 = (-d) . (-n2).
    """
    d = p2 - p1
    d = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-15)
    return -(d * n1).sum(axis=1), (d * n2).sum(axis=1)


def antipodal_mask(p1: F64, n1: F64, p2: F64, n2: F64, mu: float) -> NDArray[np.bool_]:
    """(n,) True where both squeeze directions lie inside the friction cone of half-angle
    atan(mu) about their contact's inward normal (a real test of each normal, not of the
    normals' mutual angle alone)."""
    c = math.cos(math.atan(mu))
    c1, c2 = cone_cosines(p1, n1, p2, n2)
    return (c1 >= c) & (c2 >= c)


@dataclass(frozen=True)
class ContactPairs:
    """Antipodal pairs. p1, n1, p2, n2: (n, 3) contacts [m] and outward normals; face1,
    face2: (n,) faces; sample: (n,) index of the sample that produced each pair; axis:
    (n, 3) unit closing axis, the direction finger 1 pushes (the pads lie perpendicular to
    it); None means along p1 -> p2. On a curved part the two pads touch where the surface
    stands out most along the axis, so the contacts need not lie on one line along it."""

    p1: F64
    n1: F64
    p2: F64
    n2: F64
    face1: I64
    face2: I64
    sample: I64
    axis: F64 | None = None

    def __len__(self) -> int:
        return len(self.p1)

    @property
    def closing_axis(self) -> F64:
        """(n, 3) unit closing axes."""
        if self.axis is not None:
            return self.axis
        d = self.p2 - self.p1
        return d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-15)

    @property
    def width(self) -> F64:
        """(n,) pad separation at the contacts along the closing axis [m]."""
        return ((self.p2 - self.p1) * self.closing_axis).sum(axis=1)

    def take(self, idx: NDArray[np.int64] | NDArray[np.bool_]) -> ContactPairs:
        return ContactPairs(
            self.p1[idx],
            self.n1[idx],
            self.p2[idx],
            self.n2[idx],
            self.face1[idx],
            self.face2[idx],
            self.sample[idx],
            None if self.axis is None else self.axis[idx],
        )


def find_pairs(
    scene: RayScene,
    points: F64,
    normals: F64,
    faces: I64,
    *,
    mu: float,
    min_width: float,
    max_width: float,
) -> ContactPairs:
    """Cast from each (n, 3) sample against its outward normal; keep the pairs whose width
    [m] lies in [min_width, max_width] and that pass `antipodal_mask`."""
    d = -normals
    org = points + RAY_START_INSET * d
    face2, dist = scene.first_hit(org, d, max_distance=max_width + RAY_START_INSET)
    hit = face2 >= 0
    p2 = org + np.where(hit, dist, 0.0)[:, None] * d
    n2 = scene.normals[np.maximum(face2, 0)]
    width = np.linalg.norm(p2 - points, axis=1)
    ok = hit & (width >= min_width) & (width <= max_width)
    ok &= antipodal_mask(points, normals, p2, n2, mu)
    idx = np.flatnonzero(ok)
    return ContactPairs(points[idx], normals[idx], p2[idx], n2[idx], faces[idx], face2[idx], idx)


@overload
def dedupe_pairs(
    pairs: ContactPairs, *, radius: float, angle_deg: float = ..., index: Literal[False] = ...
) -> ContactPairs: ...
@overload
def dedupe_pairs(
    pairs: ContactPairs, *, radius: float, angle_deg: float = ..., index: Literal[True]
) -> I64: ...
def dedupe_pairs(
    pairs: ContactPairs, *, radius: float, angle_deg: float = 10.0, index: bool = False
) -> ContactPairs | I64:
    """Drop pairs that repeat another (the same two contacts, possibly found from the other
    side): midpoints within `radius` [m] and closing axes within `angle_deg` up to sign.
    With `index`, the indices of the pairs kept instead."""
    if len(pairs) < 2:
        return np.arange(len(pairs), dtype=np.int64) if index else pairs
    mid = 0.5 * (pairs.p1 + pairs.p2)
    axis = pairs.closing_axis
    cand = cKDTree(mid).query_pairs(radius, output_type="ndarray")
    keep = np.ones(len(pairs), dtype=bool)
    if len(cand):
        same = np.abs((axis[cand[:, 0]] * axis[cand[:, 1]]).sum(axis=1)) >= math.cos(
            math.radians(angle_deg)
        )
        keep[cand[same].max(axis=1)] = False
    kept = np.flatnonzero(keep)
    return kept if index else pairs.take(kept)
