"""Even contact sampling on facets: area-weighted random points, minus those near a facet's
boundary, thinned so that no two samples are closer than the spacing."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from unsnap.affordance.grasp_facets import Facets, clear_of_segments

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

OVERSAMPLE = 4.0  # random draws per spacing^2 of area before thinning


@dataclass(frozen=True)
class ContactSamples:
    """Candidate first contacts.

    points: (n, 3) positions on the surface [m]; normals: (n, 3) outward face normals;
    faces: (n,) face index; facets: (n,) facet index; spacing: the spacing used [m].
    """

    points: F64
    normals: F64
    faces: I64
    facets: I64
    spacing: float

    def __len__(self) -> int:
        return len(self.points)


def effective_spacing(covered_area: float, spacing: float, max_samples: int) -> float:
    """[m] the spacing, widened so that `covered_area` [m^2] yields about `max_samples`."""
    return max(spacing, math.sqrt(max(covered_area, 0.0) / max(1, max_samples)))


def thin_points(points: F64, radius: float, rng: np.random.Generator) -> I64:
    """Indices of a subset of (n, 3) points in which no two are closer than `radius` [m].

    Random priority; one point per grid cell of side radius/sqrt(3) first, then of every
    remaining pair closer than `radius` the later one goes.
    """
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    order = rng.permutation(n)
    cell = np.floor(points[order] / (radius / math.sqrt(3.0))).astype(np.int64)
    cell -= cell.min(axis=0)
    span = cell.max(axis=0) + 1
    key = cell[:, 0] + span[0] * (cell[:, 1] + span[1] * cell[:, 2])  # one int per cell
    _, first = np.unique(key, return_index=True)
    cand = order[np.sort(first)]
    pairs = cKDTree(points[cand]).query_pairs(radius * (1 - 1e-9), output_type="ndarray")
    keep = np.ones(len(cand), dtype=bool)
    if len(pairs):
        keep[pairs.max(axis=1)] = False
    return np.sort(cand[keep])


def sample_contacts(
    mesh: trimesh.Trimesh,
    facets: Facets,
    *,
    spacing: float,
    max_samples: int,
    boundary_margin: float,
    rng: np.random.Generator,
) -> ContactSamples:
    """Sample contacts evenly on `facets` of `mesh` (all lengths [m])."""
    if len(facets) == 0:
        z = np.zeros((0, 3))
        e = np.zeros(0, dtype=np.int64)
        return ContactSamples(z, z, e, e, spacing)
    areas = np.asarray(mesh.area_faces, dtype=float)
    covered = np.unique(np.concatenate(facets.faces))
    r = effective_spacing(float(areas[covered].sum()), spacing, max_samples)

    # area-weighted draw of faces inside each facet, all facets in one searchsorted
    flat = np.concatenate(facets.faces)
    offsets = np.concatenate([[0], np.cumsum([len(f) for f in facets.faces])])
    csum = np.cumsum(areas[flat])
    start = np.concatenate([[0.0], csum])[offsets[:-1]]
    counts = np.maximum(1, np.ceil(OVERSAMPLE * facets.areas / (r * r))).astype(np.int64)
    fid = np.repeat(np.arange(len(facets)), counts)
    u = rng.random(len(fid))
    pos = np.searchsorted(csum, start[fid] + u * facets.areas[fid], side="right")
    pos = np.clip(pos, offsets[fid], offsets[fid + 1] - 1)
    face = flat[pos]

    tri = np.asarray(mesh.triangles, dtype=float)[face]
    a, b = rng.random(len(face)), rng.random(len(face))
    flip = a + b > 1.0
    a[flip], b[flip] = 1.0 - a[flip], 1.0 - b[flip]
    pts = tri[:, 0] + a[:, None] * (tri[:, 1] - tri[:, 0]) + b[:, None] * (tri[:, 2] - tri[:, 0])

    # drop samples near their facet's boundary
    ok = np.zeros(len(face), dtype=bool)
    if boundary_margin > 0:
        bounds = np.concatenate([[0], np.cumsum(counts)])
        for k in range(len(facets)):
            sl = slice(int(bounds[k]), int(bounds[k + 1]))
            ok[sl] = clear_of_segments(pts[sl], facets.boundaries[k], boundary_margin)
    else:
        ok[:] = True
    pts, face, fid = pts[ok], face[ok], fid[ok]

    keep = thin_points(pts, r, rng)
    if len(keep) > max_samples:
        keep = np.sort(rng.choice(keep, size=max_samples, replace=False))
    normals = np.asarray(mesh.face_normals, dtype=float)[face[keep]]
    return ContactSamples(pts[keep], normals, face[keep], fid[keep], r)
