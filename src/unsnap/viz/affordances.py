"""Grasp candidates as gripper ghosts and disassembly directions as arrows, on their parts.

Scene tree (each group frame follows its part's pose; children are in the part frame):
  /affordances/grasps/<part>[_<arm>]/ghosts     all shown candidates (one batched mesh)
  /affordances/grasps/<part>[_<arm>]/in_reach   the candidate in the hand's vicinity
  /affordances/grasps/<part>[_<arm>]/chosen     the candidate being grasped (+ /tcp axes)
  /affordances/grasps/<part>[_<arm>]/contacts   contact pair of the chosen / in-reach one
  /affordances/directions/<part>/arrows         one arrow per horizontal mate, two chained
                                                per diagonal mate
  /affordances/directions/<part>/<mate>         label with the class and the peak force
Ghosts are built from the Hand-E's collision boxes at each candidate's jaw opening.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from unsnap.geometry.se3 import matrix_to_quat
from unsnap.models.hande import HANDE, HandEGeometry
from unsnap.viz import style
from unsnap.viz.backend import SceneBackend
from unsnap.viz.bodies import PoseCache
from unsnap.viz.frame import DirectionView, GraspCandidates
from unsnap.viz.mjgeom import UNIT_CUBE, node_name

ROOT = "/affordances"
GRASPS = f"{ROOT}/grasps"
DIRECTIONS = f"{ROOT}/directions"

PosePair = tuple[np.ndarray, np.ndarray]
PartPose = Callable[[str], PosePair | None]

_IDENTITY: PosePair = (np.zeros(3), np.array([1.0, 0.0, 0.0, 0.0]))


def ghost_boxes(
    T_part_gripper: np.ndarray, opening: np.ndarray, *, gripper: HandEGeometry = HANDE
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Instances of the unit cube that draw gripper ghosts.

    T_part_gripper: (n, 4, 4); opening: (n,) [m], clipped to the stroke. Returns positions
    (4n, 3) [m], wxyzs (4n, 4), scales (4n, 3) [m] (full box sizes), four boxes per
    candidate in `collision_boxes` order (mount, housing, finger -x, finger +x).
    """
    n = len(T_part_gripper)
    pos = np.zeros((4 * n, 3))
    quat = np.zeros((4 * n, 4))
    scale = np.zeros((4 * n, 3))
    for i in range(n):
        w = float(np.clip(opening[i], 0.0, gripper.stroke))
        for k, (T_g_box, half) in enumerate(gripper.collision_boxes(w)):
            T = T_part_gripper[i] @ T_g_box
            pos[4 * i + k] = T[:3, 3]
            quat[4 * i + k] = matrix_to_quat(T[:3, :3])
            scale[4 * i + k] = 2.0 * half
    return pos, quat, scale


def quality_colors(quality: np.ndarray) -> np.ndarray:
    """(n, 3) uint8-range colours from grey (quality 0) to the ghost blue (quality 1)."""
    q = np.clip(np.asarray(quality, float), 0.0, 1.0)[:, None]
    lo, hi = np.array(style.GHOST_LOW, float), np.array(style.GHOST, float)
    return np.round(lo + q * (hi - lo)).astype(int)


class GraspLayer:
    """Ghosts of at most `max_shown` best candidates per set, the in-reach one highlighted
    and the chosen one marked."""

    def __init__(
        self, scene: SceneBackend, *, max_shown: int = 40, gripper: HandEGeometry = HANDE
    ) -> None:
        self.scene = scene
        self.max_shown = int(max_shown)
        self.gripper = gripper
        scene.add_frame(ROOT)
        scene.add_frame(GRASPS)
        self._arrays: dict[str, np.ndarray] = {}  # group -> the drawn T_part_gripper array
        self._marks: dict[str, tuple[int | None, int | None]] = {}
        self._poses = PoseCache(scene)

    @staticmethod
    def group(c: GraspCandidates) -> str:
        key = c.part if c.arm is None else f"{c.part}_{c.arm}"
        return f"{GRASPS}/{node_name(key)}"

    def _single(
        self, path: str, c: GraspCandidates, i: int, color: tuple[int, int, int], opacity: float
    ) -> None:
        pos, quat, scale = ghost_boxes(
            c.T_part_gripper[i : i + 1], c.opening[i : i + 1], gripper=self.gripper
        )
        self.scene.add_batched_mesh(
            path,
            *UNIT_CUBE,
            positions=pos,
            wxyzs=quat,
            scales=scale,
            colors=np.tile(color, (4, 1)),
            opacity=opacity,
        )

    def _build(self, g: str, c: GraspCandidates) -> None:
        self.scene.remove(g)
        self.scene.add_frame(g)
        k = min(len(c), self.max_shown)
        pos, quat, scale = ghost_boxes(c.T_part_gripper[:k], c.opening[:k], gripper=self.gripper)
        self.scene.add_batched_mesh(
            f"{g}/ghosts",
            *UNIT_CUBE,
            positions=pos,
            wxyzs=quat,
            scales=scale,
            colors=np.repeat(quality_colors(c.quality[:k]), 4, axis=0),
            opacity=style.GHOST_OPACITY,
        )
        self._arrays[g] = c.T_part_gripper
        self._marks[g] = (None, None)
        self._poses.forget(g)

    def _mark(self, g: str, c: GraspCandidates) -> None:
        for name in ("in_reach", "chosen", "contacts"):
            self.scene.remove(f"{g}/{name}")
        if c.in_reach is not None:
            self._single(f"{g}/in_reach", c, c.in_reach, style.IN_REACH, style.IN_REACH_OPACITY)
        if c.chosen is not None:
            i = c.chosen
            self._single(f"{g}/chosen", c, i, style.CHOSEN, style.CHOSEN_OPACITY)
            T_tcp = c.T_part_gripper[i] @ self.gripper.T_flange_tcp()
            self.scene.add_frame(
                f"{g}/chosen/tcp",
                axes=True,
                axes_length=0.06,
                position=T_tcp[:3, 3],
                wxyz=matrix_to_quat(T_tcp[:3, :3]),
            )
        shown = c.chosen if c.chosen is not None else c.in_reach
        if shown is not None and c.contacts is not None:
            self.scene.add_points(
                f"{g}/contacts",
                c.contacts[shown],
                np.tile(style.CONTACT, (2, 1)),
                point_size=0.012,
            )
        self._marks[g] = (c.in_reach, c.chosen)

    def update(self, candidates: Sequence[GraspCandidates], part_pose: PartPose) -> None:
        """Draw / refresh the candidate sets; groups not in `candidates` are removed."""
        live = set()
        for c in candidates:
            g = self.group(c)
            live.add(g)
            if self._arrays.get(g) is not c.T_part_gripper:
                self._build(g, c)
            if self._marks[g] != (c.in_reach, c.chosen):
                self._mark(g, c)
            self._poses.send(g, *(part_pose(c.part) or _IDENTITY))
        for g in [g for g in self._arrays if g not in live]:
            self.scene.remove(g)
            del self._arrays[g], self._marks[g]
            self._poses.forget(g)


def label_text(d: DirectionView) -> str:
    """The peak force at the arrow's tip ("12 N"), "?" when unknown."""
    return f"{d.peak_force:.0f} N" if np.isfinite(d.peak_force) else "?"


RELEASED_LABEL = "released"


def direction_key(d: DirectionView, released: bool = False) -> tuple[object, ...]:
    return (d.mate, d.part, d.kind, d.origin.tobytes(), d.steps.tobytes(), d.peak_force, released)


class DirectionLayer:
    """Disassembly arrows at the mates, grouped by part and following the part's pose. The
    one rule for a released snap-fit, in every view: an arrow whose mates are all released
    (`DirectionView.released`) is drawn in the released hooks' grey, labelled "released"."""

    def __init__(self, scene: SceneBackend) -> None:
        self.scene = scene
        scene.add_frame(DIRECTIONS)
        self._keys: dict[str, tuple[tuple[object, ...], ...]] = {}
        self._poses = PoseCache(scene)

    @staticmethod
    def group(part: str) -> str:
        return f"{DIRECTIONS}/{node_name(part)}"

    def _build(self, part: str, dirs: list[DirectionView], released: list[bool]) -> None:
        g = self.group(part)
        self.scene.remove(g)
        self.scene.add_frame(g)
        segs, colors = [], []
        for d, off in zip(dirs, released, strict=True):
            color = style.HORIZONTAL if d.kind == "horizontal" else style.DIAGONAL
            s = d.segments()
            segs.append(s)
            colors.extend([style.HOOK_RELEASED if off else color] * len(s))
            text = RELEASED_LABEL if off else label_text(d)
            self.scene.add_label(f"{g}/{node_name(d.mate)}", text, position=s[-1, 1])
        self.scene.add_arrows(
            f"{g}/arrows",
            np.concatenate(segs, axis=0),
            np.array(colors),
            shaft_radius=style.ARROW_SHAFT,
            head_radius=style.ARROW_HEAD,
            head_length=style.ARROW_HEAD_LENGTH,
        )

    def update(
        self,
        directions: Sequence[DirectionView],
        part_pose: PartPose,
        hooks_engaged: Mapping[str, bool] | None = None,
    ) -> None:
        engaged = hooks_engaged or {}
        by_part: dict[str, list[DirectionView]] = {}
        for d in directions:
            by_part.setdefault(d.part, []).append(d)
        for part, dirs in by_part.items():
            released = [d.released(engaged) for d in dirs]
            key = tuple(direction_key(d, r) for d, r in zip(dirs, released, strict=True))
            if self._keys.get(part) != key:
                self._build(part, dirs, released)
                self._keys[part] = key
                self._poses.forget(self.group(part))
            self._poses.send(self.group(part), *(part_pose(part) or _IDENTITY))
        for part in [p for p in self._keys if p not in by_part]:
            self.scene.remove(self.group(part))
            del self._keys[part]
            self._poses.forget(self.group(part))
