"""Triangle meshes of MuJoCo geoms, for drawing a compiled `MjModel` in the viewer.

Only the model (static shapes) is read here; the poses come each tick from `BodyPoses`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

F64 = NDArray[np.float64]

# mjtGeom values (stable across MuJoCo releases); kept numeric to avoid importing mujoco here.
PLANE, HFIELD, SPHERE, CAPSULE, ELLIPSOID, CYLINDER, BOX, MESH = 0, 1, 2, 3, 4, 5, 6, 7


@dataclass(frozen=True)
class GeomMesh:
    """One geom as a mesh in its body's frame.

    vertices: (v, 3) [m] in the geom frame; faces: (f, 3); position (3,) [m] and wxyz (4,)
    of the geom in its body frame; rgb (0-255) and alpha (0-1) from the model.
    """

    name: str
    body: int
    vertices: F64
    faces: NDArray[np.int64]
    position: F64
    wxyz: F64
    rgb: tuple[int, int, int]
    alpha: float


def box_mesh(half: F64) -> tuple[F64, NDArray[np.int64]]:
    """Vertices (8, 3) and faces (12, 3) of a box with half sizes `half` (3,) [m]."""
    m = trimesh.creation.box(extents=2.0 * np.asarray(half, float))
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


UNIT_CUBE = box_mesh(np.full(3, 0.5))
"""A 1 m cube centred at the origin: scaled per instance for batched boxes."""


def geom_shape(
    gtype: int, size: F64, *, mesh: tuple[F64, NDArray[np.int64]] | None = None
) -> tuple[F64, NDArray[np.int64]] | None:
    """Mesh of a geom of MuJoCo type `gtype` with MuJoCo `size` (3,); None if not drawable
    (planes and height fields are left to the viewer's own ground grid)."""
    s = np.asarray(size, float)
    m: trimesh.Trimesh
    if gtype == BOX:
        return box_mesh(s)
    if gtype == SPHERE:
        m = trimesh.creation.icosphere(subdivisions=2, radius=s[0])
    elif gtype == ELLIPSOID:
        m = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
        m.apply_scale(s)
    elif gtype == CAPSULE:
        m = trimesh.creation.capsule(height=2.0 * s[1], radius=s[0], count=[16, 12])
    elif gtype == CYLINDER:
        m = trimesh.creation.cylinder(radius=s[0], height=2.0 * s[1], sections=20)
    elif gtype == MESH and mesh is not None:
        return mesh
    else:
        return None
    return np.asarray(m.vertices, float), np.asarray(m.faces, np.int64)


def _model_mesh(model: Any, mesh_id: int) -> tuple[F64, NDArray[np.int64]]:
    m = model
    va, vn = int(m.mesh_vertadr[mesh_id]), int(m.mesh_vertnum[mesh_id])
    fa, fn = int(m.mesh_faceadr[mesh_id]), int(m.mesh_facenum[mesh_id])
    verts = np.asarray(m.mesh_vert[va : va + vn], float)
    faces = np.asarray(m.mesh_face[fa : fa + fn], np.int64)
    return verts, faces


def body_geoms(model: Any, body_ids: list[int]) -> list[GeomMesh]:
    """Drawable geoms of the given bodies of a compiled `mujoco.MjModel`, in body frames."""
    m = model
    wanted = set(body_ids)
    out: list[GeomMesh] = []
    for g in range(int(m.ngeom)):
        b = int(m.geom_bodyid[g])
        if b not in wanted:
            continue
        gtype = int(m.geom_type[g])
        mesh = _model_mesh(m, int(m.geom_dataid[g])) if gtype == MESH else None
        shape = geom_shape(gtype, m.geom_size[g], mesh=mesh)
        if shape is None:
            continue
        rgba = np.asarray(m.geom_rgba[g], float)
        name = m.geom(g).name or f"geom{g}"
        out.append(
            GeomMesh(
                name=name,
                body=b,
                vertices=shape[0],
                faces=shape[1],
                position=np.array(m.geom_pos[g], float),
                wxyz=np.array(m.geom_quat[g], float),
                rgb=(round(255 * rgba[0]), round(255 * rgba[1]), round(255 * rgba[2])),
                alpha=float(rgba[3]),
            )
        )
    return out


def body_name(model: Any, body_id: int) -> str:
    return str(model.body(body_id).name)


def node_name(text: str) -> str:
    """A MuJoCo name as one scene-tree path segment ("left/link3" -> "left_link3")."""
    out = "".join(c if c.isalnum() or c in "-_." else "_" for c in text)
    return out or "_"
