"""Exact box decomposition of (mostly) axis-aligned meshes, for MuJoCo collision.

MuJoCo collides a mesh as its convex hull, which turns a thin-walled housing into a solid
block. Our parts are built from axis-aligned plates with booleans, so they decompose into
boxes: the distinct vertex coordinates along each axis cut space into a grid, each grid
cell is inside or outside the mesh (tested at its centre), and runs of inside cells are
merged greedily into boxes. Axis-aligned geometry comes out exact; curved or slanted
faces become staircases no coarser than the mesh's own vertex spacing.
"""

from __future__ import annotations

import numpy as np
import trimesh

from unsnap.errors import MeshError
from unsnap.geometry.se3 import F64


def _axis_cuts(values: F64, min_gap: float) -> F64:
    v = np.unique(np.round(values, 7))
    keep = [v[0]]
    for x in v[1:]:
        if x - keep[-1] >= min_gap:
            keep.append(x)
    if keep[-1] != v[-1]:
        keep[-1] = v[-1]
    return np.array(keep)


def box_decomposition(
    mesh: trimesh.Trimesh, *, min_gap: float = 5e-4, max_cells: int = 3_000_000
) -> tuple[F64, F64]:
    """Boxes covering the inside of `mesh`: centres (k, 3) and half sizes (k, 3) [m].

    min_gap [m]: grid lines closer than this are merged (the staircase resolution).
    """
    if not mesh.is_watertight:
        raise MeshError(f"box decomposition needs a watertight mesh ({len(mesh.faces)} faces)")
    cuts = [_axis_cuts(mesh.vertices[:, k], min_gap) for k in range(3)]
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
