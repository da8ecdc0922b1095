"""Contacts from the surface itself, for curved and finely tessellated parts: area-weighted
samples on the faces that no planar facet covers, and the pad-patch test that keeps a contact
only where a flat finger pad closing along the squeeze axis would really touch it.

The patch test (per contact, rotation-free): in the disc of radius `radius` about the contact,
perpendicular to the squeeze direction (the pad's footprint, sized to the narrower half of
the Hand-E pad), no surface point may stand out beyond the pad's plane by more than
`tolerance` (the pad's compliance); otherwise the pad would meet the surface elsewhere
first, on a rim or a bump, and the planned contact is not the real one. The contact patch's
radius (how far from the contact the surface stays within `tolerance` of the pad plane)
measures local flatness: ~sqrt(2 R tolerance) on a surface of curvature radius R.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from unsnap.affordance.grasp_antipodal import (
    RAY_START_INSET,
    ContactPairs,
    antipodal_mask,
    dedupe_pairs,
)
from unsnap.affordance.grasp_facets import Facets
from unsnap.affordance.grasp_rays import RayScene
from unsnap.affordance.grasp_sampling import ContactSamples, thin_points

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
B = NDArray[np.bool_]

PLANAR_DEG = 1.0  # a facet whose faces' normals all lie within this of its normal is planar
CLOUD_SPACING = 0.001  # [m] target spacing of the dense cloud the patch test reads
MAX_CLOUD = 60_000  # cap on the cloud's points; on large parts the spacing grows
LAST_EXIT_GAP = 0.001  # [m] a last exit nearer than this to the first is the same one
PATCH_DEPTH = 0.0003  # [m] how far a pad presses into the surface, for the patch's centroid


def planar_faces(mesh: trimesh.Trimesh, facets: Facets, *, angle_deg: float = PLANAR_DEG) -> B:
    """(F,) True for faces of a facet that is planar (every member normal within
    `angle_deg` of the facet normal): the facet sampler already covers those well."""
    normals = np.asarray(mesh.face_normals, dtype=float)
    out = np.zeros(len(normals), dtype=bool)
    cos_t = math.cos(math.radians(angle_deg))
    for g, n in zip(facets.faces, facets.normals, strict=True):
        if (normals[g] @ n >= cos_t).all():
            out[g] = True
    return out


def sample_surface(
    mesh: trimesh.Trimesh,
    *,
    faces: I64,
    spacing: float,
    max_samples: int,
    avoid: F64,
    avoid_radius: float,
    rng: np.random.Generator,
    oversample: float = 4.0,
) -> ContactSamples:
    """Area-weighted random contacts on `faces` of `mesh`, thinned to `spacing` [m] and kept
    at least `avoid_radius` [m] from the (k, 3) points in `avoid` (samples already taken:
    this fills the gaps the facet sampler leaves).

    Normals are the faces' own (the friction-cone test stays exact); `facets` is -1."""
    empty = ContactSamples(
        np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros(0, np.int64), spacing
    )
    if len(faces) == 0:
        return empty
    areas = np.asarray(mesh.area_faces, dtype=float)[faces]
    total = float(areas.sum())
    if total <= 0.0:
        return empty
    r = max(spacing, math.sqrt(total / max(1, max_samples)))
    n = int(min(max(1, math.ceil(oversample * total / (r * r))), 20 * max_samples))
    csum = np.cumsum(areas)
    pick = np.searchsorted(csum, rng.random(n) * total, side="right")
    face = faces[np.minimum(pick, len(faces) - 1)]
    tri = np.asarray(mesh.triangles, dtype=float)[face]
    a, b = rng.random(n), rng.random(n)
    flip = a + b > 1.0
    a[flip], b[flip] = 1.0 - a[flip], 1.0 - b[flip]
    pts = tri[:, 0] + a[:, None] * (tri[:, 1] - tri[:, 0]) + b[:, None] * (tri[:, 2] - tri[:, 0])
    if len(avoid):
        d, _ = cKDTree(avoid).query(pts, k=1, distance_upper_bound=avoid_radius)
        keep0 = d >= avoid_radius
        pts, face = pts[keep0], face[keep0]
    keep = thin_points(pts, r, rng)
    if len(keep) > max_samples:
        keep = np.sort(rng.choice(keep, size=max_samples, replace=False))
    normals = np.asarray(mesh.face_normals, dtype=float)[face[keep]]
    return ContactSamples(pts[keep], normals, face[keep], np.full(len(keep), -1, np.int64), r)


def merge_samples(a: ContactSamples, b: ContactSamples) -> ContactSamples:
    """`a` then `b` in one set; the spacing is `a`'s."""
    return ContactSamples(
        np.concatenate([a.points, b.points]),
        np.concatenate([a.normals, b.normals]),
        np.concatenate([a.faces, b.faces]),
        np.concatenate([a.facets, b.facets]),
        a.spacing,
    )


@dataclass(frozen=True)
class PatchResult:
    """Per contact: ok (the pad meets the surface at the contact), patch_radius [m] (how far
    from the contact the surface stays within the tolerance of the pad plane, capped at the
    footprint radius), protrusion [m] (the most any footprint point stands out) and
    centroid (n, 3) [m]: the mean of the footprint points within `PATCH_DEPTH` of the most
    outstanding one, where a pad pressing in by that much touches."""

    ok: B
    patch_radius: F64
    protrusion: F64
    centroid: F64


class SurfaceCloud:
    """A dense point cloud of a mesh's surface (vertices plus area-weighted samples about
    `CLOUD_SPACING` apart) with a k-d tree, for the pad-patch test and the support points.

    points: (c, 3) [m]; faces: (c,) the face each sample lies inside, -1 for a vertex."""

    def __init__(self, mesh: trimesh.Trimesh, *, seed: int = 0) -> None:
        area = float(mesh.area)
        spacing = max(CLOUD_SPACING, math.sqrt(area / MAX_CLOUD))
        n = int(min(MAX_CLOUD, math.ceil(area / (spacing * spacing))))
        pts, fid = trimesh.sample.sample_surface(mesh, n, seed=seed)
        verts = np.asarray(mesh.vertices, float)
        self.points: F64 = np.concatenate([verts, np.asarray(pts, float)])
        self.faces: I64 = np.concatenate(
            [np.full(len(verts), -1, np.int64), np.asarray(fid, np.int64)]
        )
        self.spacing = spacing
        self.tree = cKDTree(self.points)
        self._samples: I64 = np.flatnonzero(self.faces >= 0)
        self._sample_tree = cKDTree(self.points[self._samples])

    def footprint(
        self,
        contacts: F64,
        squeeze: F64,
        *,
        radius: float,
        reach: float,
        min_s: float = -math.inf,
        samples_only: bool = False,
    ) -> tuple[I64, I64, F64, F64]:
        """Cloud points in the footprint cylinders about (n, 3) `contacts` for unit (n, 3)
        `squeeze`: (owner contact, point index, s [m], radial distance [m]), s > 0 beyond
        the pad plane toward the pad, s in [min_s, reach]; radius and reach as `patch`;
        with `samples_only`, the surface samples alone (no vertices)."""
        tree = self._sample_tree if samples_only else self.tree
        near = cKDTree(contacts).sparse_distance_matrix(
            tree, math.hypot(radius, reach), output_type="ndarray"
        )
        owner = np.asarray(near["i"], dtype=np.int64)
        idx = np.asarray(near["j"], dtype=np.int64)
        if samples_only:
            idx = self._samples[idx]
        d = squeeze[owner]
        rel = self.points[idx] - contacts[owner]
        s = -np.einsum("ij,ij->i", rel, d)
        # the height first: most points lie well below the pad plane and need no radius
        band = np.flatnonzero((s >= min_s) & (s <= reach))
        owner, idx, s, rel, d = owner[band], idx[band], s[band], rel[band], d[band]
        rad = np.linalg.norm(rel + s[:, None] * d, axis=1)
        inside = rad <= radius
        return owner[inside], idx[inside], s[inside], rad[inside]

    def support(
        self, contacts: F64, squeeze: F64, *, radius: float, tolerance: float, reach: float
    ) -> tuple[F64, I64, B]:
        """Where a flat pad pushing along unit (n, 3) `squeeze` first meets the surface
        near (n, 3) `contacts`: the footprint's cloud sample standing out the most, when it
        stands out by more than `tolerance` [m]. Returns (points (n, 3), faces (n,), moved
        (n,)); unmoved rows keep their contact and get face -1."""
        n = len(contacts)
        # the support is a surface sample (it needs a face), never a vertex
        owner, idx, s, _ = self.footprint(
            contacts, squeeze, radius=radius, reach=reach, min_s=tolerance, samples_only=True
        )
        best = np.full(n, tolerance)
        np.maximum.at(best, owner, s)
        moved = best > tolerance
        pick = np.full(n, -1, np.int64)
        top = moved[owner] & (s >= best[owner])
        pick[owner[top]] = idx[top]
        out = contacts.copy()
        out[moved] = self.points[pick[moved]]
        face = np.where(moved, self.faces[np.maximum(pick, 0)], -1)
        return out, face, moved

    def patch(
        self, contacts: F64, squeeze: F64, *, radius: float, tolerance: float, reach: float
    ) -> PatchResult:
        """The pad-patch test at (n, 3) `contacts` for unit (n, 3) `squeeze` directions (the
        way the pad pushes, into the part). radius: the pad footprint's radius [m];
        tolerance: allowed protrusion beyond the pad plane [m]; reach: how far beyond the
        plane a point still counts (points farther out are the collision check's) [m]."""
        n = len(contacts)
        if n == 0:
            z = np.zeros(0)
            return PatchResult(np.zeros(0, dtype=bool), z, z.copy(), np.zeros((0, 3)))
        # points farther below the pad plane than the patch's edge band do not count
        owner, idx, s, rad = self.footprint(
            contacts, squeeze, radius=radius, reach=reach, min_s=-3.0 * tolerance - PATCH_DEPTH
        )
        prot = np.zeros(n)
        np.maximum.at(prot, owner, s)
        top = np.full(n, -np.inf)
        np.maximum.at(top, owner, s)
        touch = s >= top[owner] - PATCH_DEPTH
        total = np.zeros((n, 3))
        np.add.at(total, owner[touch], self.points[idx[touch]])
        count = np.bincount(owner[touch], minlength=n)
        centroid = np.where(
            count[:, None] > 0, total / np.maximum(count, 1)[:, None], np.asarray(contacts, float)
        )
        # the patch ends at the nearest footprint point that falls away beyond the tolerance
        # (within a band below it, so the far side of a thin wall does not count)
        away = (s < -tolerance) & (s >= -3.0 * tolerance)
        edge = np.full(n, radius)
        np.minimum.at(edge, owner[away], rad[away])
        return PatchResult(prot <= tolerance, edge, prot, centroid)


def find_pad_pairs(
    scene: RayScene,
    cloud: SurfaceCloud,
    points: F64,
    normals: F64,
    faces: I64,
    *,
    mu: float,
    min_width: float,
    max_width: float,
    radius: float,
    tolerance: float,
    reach: float,
) -> ContactPairs:
    """Antipodal pairs for flat pads closing along each (n, 3) sample's inward normal (the
    near pad lies tangent at the sample): the far pad meets the surface where the axis from
    the sample first leaves the material (a finger pinching the nearest wall) and, where the
    material is not convex, also where the axis last leaves it within the jaw (the far pad
    coming from outside: a ring grasped across its hole). Where the surface near that point
    stands out toward the far pad (a curved or bumpy far side), the far contact moves to
    where that pad first touches (its support point in the footprint). Then the pad
    separation [m] and the exact friction-cone test on both faces' normals against the line
    through the two contacts (two point contacts in equilibrium push along it), as
    `grasp_antipodal.find_pairs`. The pairs' `axis` is the closing axis."""
    d = -normals
    org = points + RAY_START_INSET * d
    span = max_width + reach + RAY_START_INSET
    face_first, dist_first = scene.first_hit(org, d, max_distance=span)
    hit = np.flatnonzero(face_first >= 0)
    far = np.asarray(org[hit] + dist_first[hit, None] * d[hit], dtype=float)
    face = face_first[hit]
    # the last exit within the jaw: cast back from the jaw's far end to just beyond the first
    # exit; the cone test below drops hits on faces that do not face the far pad
    back = span - dist_first[hit] - LAST_EXIT_GAP
    beyond = np.flatnonzero(back > 0)
    src = hit[beyond]
    start = org[src] + span * d[src]
    face_last, dist_last = scene.first_hit(start, -d[src], max_distance=back[beyond])
    got = np.flatnonzero(face_last >= 0)
    owner = np.concatenate([hit, src[got]])
    far = np.concatenate([far, start[got] - dist_last[got, None] * d[src[got]]])
    face = np.concatenate([face, face_last[got]])

    p1, n1, f1, d = points[owner], normals[owner], faces[owner], d[owner]
    # the far pad pushes along -d: a point standing out there has a larger d-coordinate
    sp, sf, moved = cloud.support(far, -d, radius=radius, tolerance=tolerance, reach=reach)
    p2 = np.where(moved[:, None], sp, far)
    f2 = np.where(moved, sf, face)
    n2 = scene.normals[f2]
    width = ((p2 - p1) * d).sum(axis=1)
    ok = (width >= min_width) & (width <= max_width) & antipodal_mask(p1, n1, p2, n2, mu)
    k = np.flatnonzero(ok)
    return ContactPairs(p1[k], n1[k], p2[k], n2[k], f1[k], f2[k], owner[k], d[k])


def distinct_pad_pairs(
    cloud: SurfaceCloud,
    pairs: ContactPairs,
    *,
    radius: float,
    tolerance: float,
    reach: float,
    min_patch_radius: float,
    merge_radius: float,
    max_rounds: int = 4,
) -> tuple[I64, int]:
    """Indices (ascending) of distinct `pairs` whose pads meet the surface at both contacts
    (`SurfaceCloud.patch` with a patch at least `min_patch_radius` [m]), and how many failed
    that test. Repeats (`dedupe_pairs` within `merge_radius` [m]) are merged into one that
    passes: the test runs on one pair of each group of repeats and, where it fails, on the
    next repeat, for up to `max_rounds` rounds; so a repeat that fails does not stand in for
    one that passes, and the test runs about once per distinct pair, not once per pair."""
    passed = np.zeros(0, dtype=np.int64)
    pending = np.arange(len(pairs), dtype=np.int64)
    failed = 0
    for _ in range(max_rounds):
        if len(pending) == 0:
            break
        cand = np.concatenate([passed, pending])  # passed first: a repeat never displaces them
        keep = cand[dedupe_pairs(pairs.take(cand), radius=merge_radius, index=True)]
        reps = keep[~np.isin(keep, passed)]
        if len(reps) == 0:
            break
        r = pairs.take(reps)
        axis = r.closing_axis
        m = len(reps)
        patch = cloud.patch(
            np.concatenate([r.p1, r.p2]),
            np.concatenate([axis, -axis]),
            radius=radius,
            tolerance=tolerance,
            reach=reach,
        )
        ok = (
            patch.ok[:m]
            & patch.ok[m:]
            & (np.minimum(patch.patch_radius[:m], patch.patch_radius[m:]) >= min_patch_radius)
        )
        passed = np.concatenate([passed, reps[ok]])
        failed += int((~ok).sum())
        pending = pending[~np.isin(pending, reps)]
    return np.sort(passed), failed
