"""Batch ray queries on triangle meshes with Embree (embreex, the engine behind
`trimesh.ray.ray_pyembree`), with the per-ray length limits that trimesh's wrapper does
not expose: first hit, segment occlusion, and inside/outside by ray parity.

Embree works in float32; like trimesh we shift the scene to its lower corner and scale it
to a unit box so that precision does not depend on where the part sits.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.errors import MeshError, MissingDependencyError

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

_F32 = np.float32
# a direction no mesh edge is likely to be parallel to, for parity tests
_PARITY_DIR = np.array([0.5773, 0.5774, 0.5774]) / np.linalg.norm([0.5773, 0.5774, 0.5774])


class RayScene:
    """A static Embree scene of one or more meshes (coordinates [m]).

    `face_offsets[i]` is the index of mesh i's first face in the scene's face numbering.
    """

    def __init__(self, meshes: Sequence[trimesh.Trimesh]) -> None:
        try:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh
        except ImportError:  # pragma: no cover - embreex is a core dependency
            raise MissingDependencyError("embreex", "core", "Batch ray casting") from None
        verts = [np.asarray(m.vertices, dtype=float) for m in meshes]
        faces = [np.asarray(m.faces, dtype=np.int64) for m in meshes]
        if not verts or sum(len(f) for f in faces) == 0:
            raise MeshError("a ray scene needs at least one non-empty mesh")
        allv = np.concatenate(verts)
        self.origin = allv.min(axis=0)
        extent = float(np.ptp(allv, axis=0).max())
        self.scale = 1.0 / max(extent, 1e-9)
        self.face_offsets = np.concatenate([[0], np.cumsum([len(f) for f in faces])])
        vo = np.concatenate([[0], np.cumsum([len(v) for v in verts])])
        tri = np.concatenate([f + vo[i] for i, f in enumerate(faces)])
        self._scene = rtcore_scene.EmbreeScene()
        TriangleMesh(
            scene=self._scene,
            vertices=((allv - self.origin) * self.scale).astype(_F32),
            indices=tri.astype(np.int32),
        )
        self.normals = np.concatenate([np.asarray(m.face_normals, dtype=float) for m in meshes])

    def _o(self, origins: F64) -> NDArray[np.float32]:
        return np.ascontiguousarray(((np.asarray(origins, float) - self.origin) * self.scale), _F32)

    @staticmethod
    def _d(directions: F64) -> NDArray[np.float32]:
        return np.ascontiguousarray(directions, _F32)

    def first_hit(
        self, origins: F64, directions: F64, max_distance: F64 | float | None = None
    ) -> tuple[I64, F64]:
        """First face hit by each ray.

        origins, directions: (n, 3), directions of unit length.
        max_distance: (n,) or scalar ray length [m]; None = unbounded.
        Returns (face (n,), -1 for a miss; distance (n,) [m], inf for a miss).
        """
        n = len(origins)
        if n == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        kw = {}
        if max_distance is not None:
            kw["dists"] = np.ascontiguousarray(
                np.broadcast_to(np.asarray(max_distance, float) * self.scale, (n,)), _F32
            )
        out = self._scene.run(self._o(origins), self._d(directions), output=1, **kw)
        face = np.asarray(out["primID"], dtype=np.int64)
        dist = np.where(face >= 0, np.asarray(out["tfar"], dtype=float) / self.scale, np.inf)
        return face, dist

    def occluded(self, origins: F64, directions: F64, lengths: F64 | float) -> NDArray[np.bool_]:
        """(n,) True where the segment origin + t * direction, 0 <= t <= length [m], crosses a
        face (Embree's any-hit query)."""
        n = len(origins)
        if n == 0:
            return np.zeros(0, dtype=bool)
        d = np.ascontiguousarray(
            np.broadcast_to(np.asarray(lengths, float) * self.scale, (n,)), _F32
        )
        res = self._scene.run(self._o(origins), self._d(directions), dists=d, query="OCCLUDED")
        return np.asarray(res) != -1

    def inside(self, points: F64, *, max_layers: int = 64) -> NDArray[np.bool_]:
        """(n,) True where a point lies inside the (closed) scene: an odd number of surface
        crossings along a fixed ray."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        n = len(pts)
        count = np.zeros(n, dtype=np.int64)
        live = np.arange(n)
        org = pts.copy()
        d = np.broadcast_to(_PARITY_DIR, (n, 3))
        step = 1e-5 / self.scale  # past the hit face, well above float32 resolution
        for _ in range(max_layers):
            if live.size == 0:
                break
            face, dist = self.first_hit(org[live], d[: live.size])
            hit = face >= 0
            count[live[hit]] += 1
            live = live[hit]
            org[live] = org[live] + (dist[hit] + step)[:, None] * _PARITY_DIR
        return (count % 2) == 1
