"""Overlapping facet segmentation of a triangle mesh by normal (after Wan et al. 2020).

A facet grows from a seed face over edge-connected faces whose normal stays within a set
angle of the seed's normal. Seeds are taken largest face first among the faces no facet
covers yet, and a face may belong to several facets: near a facet's boundary it is usually
well inside its neighbour, so dropping samples near boundaries loses no surface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]


@dataclass(frozen=True)
class Facets:
    """Facets of one mesh.

    faces: per facet, the (m_k,) indices of its faces.
    normals: (k, 3) area-weighted unit normal of each facet.
    areas: (k,) area of each facet [m^2].
    boundaries: per facet, (b_k, 2, 3) boundary edge segments [m].
    face_area_max: (F,) largest area of any facet that contains each face, 0 where none [m^2].
    """

    faces: list[I64]
    normals: F64
    areas: F64
    boundaries: list[F64]
    face_area_max: F64

    def __len__(self) -> int:
        return len(self.faces)


def face_neighbors(mesh: trimesh.Trimesh) -> I64:
    """(F, K) indices of the faces sharing an edge with each face, padded with -1."""
    n = len(mesh.faces)
    adj = np.asarray(mesh.face_adjacency, dtype=np.int64).reshape(-1, 2)
    if len(adj) == 0:
        return np.full((n, 1), -1, dtype=np.int64)
    src = np.concatenate([adj[:, 0], adj[:, 1]])
    dst = np.concatenate([adj[:, 1], adj[:, 0]])
    order = np.argsort(src, kind="stable")
    src, dst = src[order], dst[order]
    counts = np.bincount(src, minlength=n)
    k = int(counts.max())
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    slot = np.arange(len(src)) - starts[src]
    out = np.full((n, k), -1, dtype=np.int64)
    out[src, slot] = dst
    return out


def cluster_facets(mesh: trimesh.Trimesh, *, angle_deg: float, min_area: float = 0.0) -> Facets:
    """Segment `mesh` into overlapping facets of similar normal.

    angle_deg: largest angle between a member face's normal and the seed's normal [deg].
    min_area: facets smaller than this [m^2] are dropped (their faces still count as covered).
    Cost: O(sum of facet sizes), i.e. linear in the faces for a fixed angle.
    """
    normals = np.asarray(mesh.face_normals, dtype=float)
    areas = np.asarray(mesh.area_faces, dtype=float)
    n = len(areas)
    nbr = face_neighbors(mesh)
    cos_t = math.cos(math.radians(angle_deg))
    covered = np.zeros(n, dtype=bool)
    stamp = np.full(n, -1, dtype=np.int64)
    order = np.argsort(-areas, kind="stable")
    groups: list[I64] = []
    ptr = 0
    seed_id = 0
    while True:
        # next seed: the largest face that no facet covers yet
        rest = np.flatnonzero(~covered[order[ptr:]])
        if rest.size == 0:
            break
        ptr += int(rest[0])
        seed = int(order[ptr])
        n0 = normals[seed]
        stamp[seed] = seed_id
        frontier = np.array([seed], dtype=np.int64)
        members = [frontier]
        while frontier.size:
            cand = nbr[frontier].ravel()
            cand = cand[cand >= 0]
            cand = cand[stamp[cand] != seed_id]
            if cand.size == 0:
                break
            cand = np.unique(cand)
            stamp[cand] = seed_id
            frontier = cand[normals[cand] @ n0 >= cos_t]
            members.append(frontier)
        group = np.concatenate(members)
        covered[group] = True
        groups.append(group)
        seed_id += 1

    edges_unique = np.asarray(mesh.edges_unique, dtype=np.int64)
    face_edges = np.asarray(mesh.faces_unique_edges, dtype=np.int64)
    vertices = np.asarray(mesh.vertices, dtype=float)
    kept: list[I64] = []
    fnormals: list[F64] = []
    fareas: list[float] = []
    bounds: list[F64] = []
    face_area_max = np.zeros(n)
    for g in groups:
        a = float(areas[g].sum())
        if a < min_area or a <= 0.0:
            continue
        nv = (normals[g] * areas[g, None]).sum(axis=0)
        nn = float(np.linalg.norm(nv))
        if nn < 1e-12:
            continue
        e = face_edges[g].ravel()
        uniq, cnt = np.unique(e, return_counts=True)
        boundary = uniq[cnt == 1]
        kept.append(g)
        fnormals.append(nv / nn)
        fareas.append(a)
        bounds.append(vertices[edges_unique[boundary]])
        np.maximum.at(face_area_max, g, a)
    return Facets(
        faces=kept,
        normals=np.array(fnormals).reshape(-1, 3),
        areas=np.array(fareas),
        boundaries=bounds,
        face_area_max=face_area_max,
    )


def point_segment_distance(points: F64, segments: F64, *, chunk: int = 2_000_000) -> F64:
    """(n,) distance [m] from each of (n, 3) points to the nearest of (b, 2, 3) segments;
    inf when there are no segments."""
    n = len(points)
    if len(segments) == 0:
        return np.full(n, np.inf)
    a = segments[:, 0]
    ab = segments[:, 1] - a
    ab2 = np.maximum((ab * ab).sum(axis=1), 1e-30)
    out = np.empty(n)
    step = max(1, chunk // max(1, len(segments)))
    for s in range(0, n, step):
        p = points[s : s + step]
        ap = p[:, None, :] - a[None, :, :]
        t = np.clip((ap * ab[None]).sum(axis=2) / ab2[None], 0.0, 1.0)
        d = ap - t[..., None] * ab[None]
        out[s : s + step] = np.sqrt((d * d).sum(axis=2).min(axis=1))
    return out


def clear_of_segments(points: F64, segments: F64, margin: float) -> NDArray[np.bool_]:
    """(n,) True where a point is at least `margin` [m] from every one of (b, 2, 3) segments.

    Conservative and O((n + L / margin) log): the segments are densified to points at most
    margin / 4 apart, so a point is kept only if its distance to them, less half that
    spacing, still clears the margin (a kept point is always truly clear; a point within
    margin / 8 beyond the margin may be dropped).
    """
    from scipy.spatial import cKDTree

    n = len(points)
    if len(segments) == 0 or margin <= 0 or n == 0:
        return np.ones(n, dtype=bool)
    step = margin / 4.0
    a, b = segments[:, 0], segments[:, 1]
    length = np.linalg.norm(b - a, axis=1)
    k = np.maximum(1, np.ceil(length / step).astype(np.int64))
    seg = np.repeat(np.arange(len(segments)), k + 1)
    t = _ramps(k)
    dense = a[seg] + t[:, None] * (b - a)[seg]
    d, _ = cKDTree(dense).query(points, k=1, distance_upper_bound=margin + step)
    return d - 0.5 * step >= margin


def _ramps(k: I64) -> F64:
    """Concatenated linspace(0, 1, k_i + 1) for every k_i, without a Python loop."""
    total = int((k + 1).sum())
    start = np.concatenate([[0], np.cumsum(k + 1)[:-1]])
    idx = np.arange(total) - np.repeat(start, k + 1)
    return idx / np.repeat(k, k + 1).astype(float)
