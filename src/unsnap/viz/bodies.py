"""A set of MuJoCo bodies drawn as scene frames with their geoms as children, moved each
tick from `BodyPoses` (only the bodies that moved are re-sent)."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from unsnap.viz.backend import SceneBackend
from unsnap.viz.frame import BodyPoses
from unsnap.viz.mjgeom import GeomMesh, node_name

POS_TOL = 1e-5  # [m] a body that moved less is not re-sent
QUAT_TOL = 1e-6  # 1 - |q . q_last| below this: not re-sent (about 0.16 deg)


class BodySet:
    """Bodies `body_ids` under scene paths `paths` (one per body), drawn with `geoms`
    (each naming its body id; from `mjgeom.body_geoms` or built by hand).

    opacity(body_id, geom alpha) -> the opacity to draw with (None = opaque).
    """

    def __init__(
        self,
        scene: SceneBackend,
        body_ids: Sequence[int],
        paths: Sequence[str],
        geoms: Sequence[GeomMesh],
        *,
        opacity: Callable[[int, float], float | None] | None = None,
    ) -> None:
        self.scene = scene
        self.ids = np.asarray(body_ids, dtype=int)
        self.paths = list(paths)
        self.path_of = dict(zip((int(b) for b in self.ids), self.paths, strict=True))
        self._last_pos = np.full((len(self.ids), 3), np.nan)
        self._last_quat = np.full((len(self.ids), 4), np.nan)
        for path in self.paths:
            scene.add_frame(path)
        used: set[str] = set()
        for g in geoms:
            base = self.path_of[g.body]
            leaf = node_name(g.name.split("/")[-1])
            while f"{base}/{leaf}" in used:
                leaf += "_"
            used.add(f"{base}/{leaf}")
            op = opacity(g.body, g.alpha) if opacity else (g.alpha if g.alpha < 1.0 else None)
            scene.add_mesh(
                f"{base}/{leaf}",
                g.vertices,
                g.faces,
                color=g.rgb,
                opacity=op,
                position=g.position,
                wxyz=g.wxyz,
            )

    def update(self, bodies: BodyPoses) -> int:
        """Send the poses of the bodies that moved; returns how many were sent."""
        pos = bodies.xpos[self.ids]
        quat = bodies.xquat[self.ids]
        dp = np.abs(pos - self._last_pos).max(axis=1)
        dq = 1.0 - np.abs(np.einsum("ij,ij->i", quat, self._last_quat))
        moved = ~((dp < POS_TOL) & (dq < QUAT_TOL))  # NaN (never sent) counts as moved
        idx = np.flatnonzero(moved)
        for i in idx:
            self.scene.set_pose(self.paths[i], pos[i], quat[i])
        self._last_pos[idx] = pos[idx]
        self._last_quat[idx] = quat[idx]
        return int(idx.size)

    def pose(self, body_id: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Last sent world position (3,) and wxyz (4,) of a body, None before the first tick."""
        i = int(np.flatnonzero(self.ids == body_id)[0]) if body_id in self.path_of else -1
        if i < 0 or np.isnan(self._last_pos[i, 0]):
            return None
        return self._last_pos[i].copy(), self._last_quat[i].copy()


class PoseCache:
    """Sends a node's pose only when it changed since the last one sent."""

    def __init__(self, scene: SceneBackend) -> None:
        self.scene = scene
        self._last: dict[str, tuple[np.ndarray, np.ndarray]] = {}

    def send(self, name: str, position: np.ndarray, wxyz: np.ndarray) -> bool:
        p, q = np.asarray(position, float), np.asarray(wxyz, float)
        last = self._last.get(name)
        if last is not None:
            dp = float(np.abs(p - last[0]).max())
            dq = 1.0 - abs(float(q @ last[1]))
            if dp < POS_TOL and dq < QUAT_TOL:
                return False
        self.scene.set_pose(name, p, q)
        self._last[name] = (p.copy(), q.copy())
        return True

    def forget(self, name: str) -> None:
        self._last.pop(name, None)
