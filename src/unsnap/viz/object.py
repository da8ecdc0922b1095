"""The appliance: its parts (the cover see-through so the snap-fits behind it show) and the
snap-fit hooks drawn on their parts.

Scene tree: `/object/<part>/<geom>`, `/object/<part>/hooks/<mate>`. A part's node is its
part frame, so hooks (given in the part frame) ride along as it moves. Parts come from a
MuJoCo model (`shapes_from_model`; posed each tick from the body poses) or from an
assembly (`shapes_from_assembly`; posed at `T_world_part` unless a body id is given).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import matrix_to_quat
from unsnap.viz import style
from unsnap.viz.backend import SceneBackend
from unsnap.viz.bodies import BodySet, PoseCache
from unsnap.viz.frame import BodyPoses, HookView
from unsnap.viz.mjgeom import UNIT_CUBE, GeomMesh, body_geoms, node_name

ROOT = "/object"
PART_COLOR = (205, 208, 204)  # [0-255] parts whose source gives no colour


@dataclass(frozen=True)
class PartShape:
    """A part to draw: its geoms in the part frame; `body_id` of the MuJoCo body that moves
    it (None: static at `T_world_part` (4, 4))."""

    name: str
    geoms: tuple[GeomMesh, ...]
    body_id: int | None = None
    T_world_part: np.ndarray | None = None


def part_names(model: Any) -> tuple[str, ...]:
    """Free bodies not belonging to an arm (no "/" in the name): the appliance's parts."""
    out = []
    for b in range(1, int(model.nbody)):
        name = str(model.body(b).name)
        jnt = int(model.body_jntadr[b])
        free = jnt >= 0 and int(model.jnt_type[jnt]) == 0  # mjJNT_FREE
        if free and "/" not in name:
            out.append(name)
    return tuple(out)


def shapes_from_model(model: Any, names: Sequence[str]) -> list[PartShape]:
    """The bodies `names` of a compiled `mujoco.MjModel` as parts."""
    shapes = []
    for name in names:
        try:
            bid = int(model.body(name).id)
        except KeyError:
            raise ConfigError(
                f"the model has no body {name!r}; parts are {part_names(model)}", field="parts"
            ) from None
        shapes.append(PartShape(name, tuple(body_geoms(model, [bid])), body_id=bid))
    return shapes


def shapes_from_assembly(
    assembly: Any, *, body_ids: Mapping[str, int] | None = None
) -> list[PartShape]:
    """The parts of an `unsnap.assembly.Assembly` (read by attribute: parts -> name, mesh,
    T_world_part), each one mesh; `body_ids` maps part names to MuJoCo bodies that move them."""
    ids = dict(body_ids or {})
    shapes = []
    for k, (name, part) in enumerate(assembly.parts.items()):
        bid = ids.get(name)
        g = GeomMesh(
            name=str(name),
            body=bid if bid is not None else -1 - k,
            vertices=np.asarray(part.mesh.vertices, float),
            faces=np.asarray(part.mesh.faces, np.int64),
            position=np.zeros(3),
            wxyz=np.array([1.0, 0.0, 0.0, 0.0]),
            rgb=PART_COLOR,
            alpha=1.0,
        )
        shapes.append(PartShape(str(name), (g,), bid, np.asarray(part.T_world_part, float)))
    return shapes


def _box_vertices(center: np.ndarray, R: np.ndarray, dims: np.ndarray) -> np.ndarray:
    return (UNIT_CUBE[0] * dims) @ R.T + center


def hook_mesh(hook: HookView) -> tuple[np.ndarray, np.ndarray]:
    """Beam plus catch of a cantilever hook as one mesh in the part frame.

    The beam runs `length` from the root along `beam_axis` (thickness along the deflection
    axis, width across); at its tip a lip of height `undercut` sticks out along the
    deflection axis. Returns vertices (16, 3) [m] and faces (24, 3).
    """
    a, d = hook.beam_axis, hook.deflection_axis
    d = d - a * float(a @ d)
    nd = float(np.linalg.norm(d))
    if nd < 1e-9:
        raise ConfigError("deflection axis is parallel to the beam axis", field=hook.mate)
    d = d / nd
    R = np.column_stack([a, d, np.cross(a, d)])
    L, h, b = hook.length, hook.thickness, hook.width
    y = max(hook.undercut, 0.2 * h)
    beam = _box_vertices(hook.root + a * L / 2, R, np.array([L, h, b]))
    lip_len = min(0.3 * L, 2.0 * y + h)
    lip_c = hook.root + a * (L - lip_len / 2) + d * (h / 2 + y / 2)
    lip = _box_vertices(lip_c, R, np.array([lip_len, y, b]))
    faces = UNIT_CUBE[1]
    return np.vstack([beam, lip]), np.vstack([faces, faces + 8])


class ObjectLayer:
    """Parts `shapes`; those named in `translucent` see-through; `hooks` on their parts."""

    def __init__(
        self,
        scene: SceneBackend,
        shapes: Sequence[PartShape],
        *,
        translucent: Iterable[str] = ("cover",),
        hooks: Sequence[HookView] = (),
    ) -> None:
        self.scene = scene
        self.parts = tuple(s.name for s in shapes)
        see_through = set(translucent)
        self._static: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        moving = [s for s in shapes if s.body_id is not None]
        self.body_of = {s.name: int(s.body_id) for s in moving if s.body_id is not None}
        see_bodies: set[int] = set()
        for s in shapes:
            if s.name in see_through:
                see_bodies.update(g.body for g in s.geoms)

        def opacity(body: int, alpha: float) -> float | None:
            if body in see_bodies:
                return style.TRANSLUCENT_OPACITY
            return alpha if alpha < 1.0 else None

        scene.add_frame(ROOT)
        geoms = [g for s in shapes for g in s.geoms]
        ids = [g.body for s in shapes for g in s.geoms[:1]]
        if len(ids) != len(shapes):
            raise ConfigError("every part needs at least one geom", field="parts")
        self.bodies = BodySet(
            scene, ids, [self.path(s.name) for s in shapes], geoms, opacity=opacity
        )
        for s in shapes:
            if s.body_id is None:
                T = np.eye(4) if s.T_world_part is None else np.asarray(s.T_world_part, float)
                pose = (T[:3, 3].copy(), matrix_to_quat(T[:3, :3]))
                scene.set_pose(self.path(s.name), *pose)
                self._static[s.name] = pose
        self._moving_ids = np.array([self.body_of[s.name] for s in moving], dtype=int)
        self._moving_paths = [self.path(s.name) for s in moving]
        self._poses = PoseCache(scene)
        self._last: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.hooks = tuple(hooks)
        self._engaged: dict[str, bool] = {}
        hook_frames: set[str] = set()
        for hk in self.hooks:
            if hk.part not in self.parts:
                raise ConfigError(
                    f"hook {hk.mate!r} is on part {hk.part!r}, not one of {self.parts}",
                    field="hooks",
                )
            if hk.part not in hook_frames:
                scene.add_frame(f"{self.path(hk.part)}/hooks")
                hook_frames.add(hk.part)
            v, f = hook_mesh(hk)
            color = style.HOOK_ENGAGED if hk.engaged else style.HOOK_RELEASED
            scene.add_mesh(self.hook_path(hk), v, f, color=color)
            self._engaged[hk.mate] = hk.engaged

    @staticmethod
    def path(part: str) -> str:
        return f"{ROOT}/{node_name(part)}"

    def hook_path(self, hook: HookView) -> str:
        return f"{self.path(hook.part)}/hooks/{node_name(hook.mate)}"

    def update(self, bodies: BodyPoses | None, engaged: Mapping[str, bool]) -> int:
        """Move the parts that moved, recolour hooks whose state changed; returns parts sent."""
        for hk in self.hooks:
            state = engaged.get(hk.mate)
            if state is not None and state != self._engaged[hk.mate]:
                color = style.HOOK_ENGAGED if state else style.HOOK_RELEASED
                self.scene.set_props(self.hook_path(hk), color=color)
                self._engaged[hk.mate] = state
        if bodies is None:
            return 0
        sent = 0
        for name, path, bid in zip(self.body_of, self._moving_paths, self._moving_ids, strict=True):
            pose = (bodies.xpos[bid], bodies.xquat[bid])
            if self._poses.send(path, *pose):
                sent += 1
            self._last[name] = (pose[0].copy(), pose[1].copy())
        return sent

    def part_pose(self, part: str) -> tuple[np.ndarray, np.ndarray] | None:
        """World position (3,) and wxyz (4,) of a part as last drawn; None if unknown."""
        return self._last.get(part) or self._static.get(part)
