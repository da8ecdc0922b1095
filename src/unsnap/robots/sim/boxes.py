"""Exact box decomposition of (mostly) axis-aligned meshes, for MuJoCo collision.

MuJoCo collides a mesh as its convex hull, which turns a thin-walled housing into a solid
block. Our parts are built from axis-aligned plates with booleans, so they decompose into
boxes: planes cut space into a grid, each grid cell is inside or outside the mesh (tested
at its centre), and runs of inside cells are merged greedily into boxes.

The grid comes from the solid, not from its triangulation, so two boolean libraries (or
two releases of one) that triangulate the same shape differently give the same boxes:
along each axis the cuts are the planes of the faces square to that axis (where a flat
wall is, whatever its triangles), plus, where faces are slanted or curved with respect to
that axis, a lattice of cuts at fixed multiples of `stair_step` (a staircase anchored to
the coordinate origin, not to the vertices a triangulation happened to put there).
Axis-aligned geometry comes out exact; curved or slanted faces become staircases of
`stair_step`.
"""

from __future__ import annotations

import numpy as np
import trimesh

from unsnap.errors import MeshError
from unsnap.geometry.se3 import F64

SQUARE = 1.0 - 1e-6  # a face is square to an axis when |n . axis| exceeds this
COORD_DECIMALS = 6  # plane coordinates are compared at 1 um


def _merge(values: F64, min_gap: float) -> F64:
    v = np.unique(values)
    keep = [v[0]]
    for x in v[1:]:
        if x - keep[-1] >= min_gap:
            keep.append(x)
    if keep[-1] != v[-1]:
        keep[-1] = v[-1]
    return np.array(keep)


def axis_cuts(mesh: trimesh.Trimesh, axis: int, *, stair_step: float, min_gap: float) -> F64:
    """The grid's cut coordinates along `axis` [m] (see the module docstring)."""
    n = mesh.face_normals[:, axis]
    tri = mesh.vertices[mesh.faces][:, :, axis]  # (m, 3) the faces' vertex coordinates
    square = np.abs(n) > SQUARE
    planes = np.round(tri[square].mean(axis=1), COORD_DECIMALS)
    lo, hi = float(mesh.bounds[0, axis]), float(mesh.bounds[1, axis])
    planes = np.concatenate([planes, np.round([lo, hi], COORD_DECIMALS)])
    slanted = ~square & (np.abs(n) > 1.0 - SQUARE)
    if slanted.any():
        s_lo, s_hi = float(tri[slanted].min()), float(tri[slanted].max())
        lattice = stair_step * np.arange(
            np.ceil(s_lo / stair_step), np.floor(s_hi / stair_step) + 1
        )
        # a lattice cut next to a wall's plane would only make a sliver: the plane wins
        near = np.abs(lattice[:, None] - planes[None, :]).min(axis=1) < min_gap
        planes = np.concatenate([planes, np.round(lattice[~near], COORD_DECIMALS)])
    return _merge(planes, min_gap)


def box_decomposition(
    mesh: trimesh.Trimesh,
    *,
    stair_step: float = 0.01,
    min_gap: float = 5e-4,
    max_cells: int = 3_000_000,
) -> tuple[F64, F64]:
    """Boxes covering the inside of `mesh`: centres (k, 3) and half sizes (k, 3) [m].

    stair_step [m]: the staircase of slanted and curved faces; min_gap [m]: cuts closer
    than this are merged (no box is thinner, except where the part itself is).
    """
    if not mesh.is_watertight:
        raise MeshError(f"box decomposition needs a watertight mesh ({len(mesh.faces)} faces)")
    cuts = [axis_cuts(mesh, k, stair_step=stair_step, min_gap=min_gap) for k in range(3)]
    shape = tuple(len(c) - 1 for c in cuts)
    n = int(np.prod(shape))
    if n > max_cells:
        raise MeshError(f"box decomposition grid of {shape} cells exceeds {max_cells}")
    mids = [0.5 * (c[1:] + c[:-1]) for c in cuts]
    gx, gy, gz = np.meshgrid(*mids, indexing="ij")
    pts = np.column_stack([gx.ravel(), gy.ravel(), gz.ravel()])
    occ = mesh.contains(pts).reshape(shape)
    used = np.zeros_like(occ)
    free = occ.copy()
    centres, halves = [], []
    nx, ny, nz = shape
    for k in range(nz):
        for j in range(ny):
            row = free[:, j, k]
            i = 0
            while i < nx:
                if not row[i]:
                    i += 1
                    continue
                i1 = i
                while i1 + 1 < nx and free[i1 + 1, j, k]:
                    i1 += 1
                j1 = j
                while j1 + 1 < ny and free[i : i1 + 1, j1 + 1, k].all():
                    j1 += 1
                k1 = k
                while k1 + 1 < nz and free[i : i1 + 1, j : j1 + 1, k1 + 1].all():
                    k1 += 1
                free[i : i1 + 1, j : j1 + 1, k : k1 + 1] = False
                used[i : i1 + 1, j : j1 + 1, k : k1 + 1] = True
                lo = np.array([cuts[0][i], cuts[1][j], cuts[2][k]])
                hi = np.array([cuts[0][i1 + 1], cuts[1][j1 + 1], cuts[2][k1 + 1]])
                centres.append(0.5 * (lo + hi))
                halves.append(0.5 * (hi - lo))
                i = i1 + 1
    return np.array(centres).reshape(-1, 3), np.array(halves).reshape(-1, 3)
