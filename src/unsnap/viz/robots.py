"""Both arms and their grippers, drawn from the MuJoCo model's geoms and moved from the
body poses of each frame; plus the cell's static world geoms (the table).

Scene tree: `/cell/<geom>` (static), `/robots/<arm>/<body>/<geom>` (one frame per body).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from unsnap.errors import ConfigError
from unsnap.viz.backend import SceneBackend
from unsnap.viz.bodies import BodySet
from unsnap.viz.frame import BodyPoses
from unsnap.viz.mjgeom import body_geoms, node_name

ROOT = "/robots"
CELL = "/cell"


def arm_names(model: Any) -> tuple[str, ...]:
    """Arms of a cell model: the prefixes "<arm>/" of its body names, in model order."""
    seen: list[str] = []
    for b in range(1, int(model.nbody)):
        name = str(model.body(b).name)
        if "/" in name and name.split("/")[0] not in seen:
            seen.append(name.split("/")[0])
    return tuple(seen)


def draw_world(scene: SceneBackend, model: Any) -> list[str]:
    """Draw the geoms fixed to the world body (table; planes are skipped). Returns paths."""
    scene.add_frame(CELL)
    paths = []
    for g in body_geoms(model, [0]):
        path = f"{CELL}/{node_name(g.name)}"
        scene.add_mesh(path, g.vertices, g.faces, color=g.rgb, position=g.position, wxyz=g.wxyz)
        paths.append(path)
    return paths


class RobotLayer:
    """The arms named `arms` (all bodies whose name starts with "<arm>/")."""

    def __init__(self, scene: SceneBackend, model: Any, *, arms: Sequence[str]) -> None:
        self.arms = tuple(arms)
        scene.add_frame(ROOT)
        ids: list[int] = []
        paths: list[str] = []
        for arm in self.arms:
            scene.add_frame(f"{ROOT}/{node_name(arm)}")
            found = 0
            for b in range(1, int(model.nbody)):
                name = str(model.body(b).name)
                if name.startswith(arm + "/") and int(model.body_geomnum[b]) > 0:
                    ids.append(b)
                    paths.append(f"{ROOT}/{node_name(arm)}/{node_name(name[len(arm) + 1 :])}")
                    found += 1
            if not found:
                raise ConfigError(
                    f"the model has no bodies of arm {arm!r}; arms are {arm_names(model)}",
                    field="arms",
                )
        self.bodies = BodySet(scene, ids, paths, body_geoms(model, ids))

    def update(self, bodies: BodyPoses) -> int:
        """Move the links that moved; returns the number of bodies sent."""
        return self.bodies.update(bodies)
