"""The data the viewer draws: one `ViewerFrame` per session tick, plus the static scene content
(grasp candidates, disassembly directions, snap-fit hooks) it refers to.

The session fills these plain values; the viewer never reads the simulator or the session
itself, so it can run in another thread (or process) and be tested with hand-made frames.
All poses are in the world frame unless a field says otherwise; quaternions are w, x, y, z.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.errors import ConfigError

F64 = NDArray[np.float64]

DirectionKind = Literal["horizontal", "diagonal"]


def _array(value: ArrayLike, shape: tuple[int | None, ...], name: str) -> F64:
    a = np.asarray(value, dtype=float)
    if a.ndim != len(shape) or any(
        s is not None and s != d for s, d in zip(shape, a.shape, strict=False)
    ):
        want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
        raise ConfigError(f"expected an array of shape {want}, got {a.shape}", field=name)
    return a


@dataclass(frozen=True)
class BodyPoses:
    """World poses of every MuJoCo body, copied out of `MjData` in the control thread.

    xpos: (nbody, 3) [m]; xquat: (nbody, 4) wxyz. Copying costs about a microsecond, and the
    viewer thread then never touches the live `MjData`.
    """

    xpos: F64
    xquat: F64

    @classmethod
    def capture(cls, data: Any) -> BodyPoses:
        """Snapshot `data.xpos` and `data.xquat` of a `mujoco.MjData`."""
        return cls(np.array(data.xpos, dtype=float), np.array(data.xquat, dtype=float))


@dataclass(frozen=True)
class ArmStatus:
    """What the HUD shows for one arm.

    wrench: (6,) force [N] and torque [N m] at the gripper mount (any frame: the gauges use
    the norms). force_limit [N] and torque_limit [N m] are the overload limits of the mount.
    mode: the controller mode ("POSITION", "HYBRID", "LOCKED", ...); free text.
    tcp_position: (3,) the measured TCP in the world [m], None when unknown.
    stiffness: (3,) the admittance's translational K in use [N/m] (along the release
    direction and across it when the impedance tuner sets them), None when no admittance
    acts; force_budget: the tuner's force budget [N], None without a tuner.
    """

    name: str
    wrench: F64 = field(default_factory=lambda: np.zeros(6))
    force_limit: float = 150.0
    torque_limit: float = 15.0
    mode: str = ""
    gripper_width: float | None = None  # [m]
    tcp_position: F64 | None = None
    stiffness: F64 | None = None  # [N/m]
    force_budget: float | None = None  # [N]

    @property
    def force(self) -> float:
        """|F| [N]."""
        return float(np.linalg.norm(np.asarray(self.wrench, float)[:3]))

    @property
    def torque(self) -> float:
        """|tau| [N m]."""
        return float(np.linalg.norm(np.asarray(self.wrench, float)[3:6]))


@dataclass(frozen=True)
class HandView:
    """The operator's hand in the world frame.

    T_world_hand: (4, 4) hand frame (origin at the wrist), None when the hand is lost.
    landmarks_world: (21, 3) [m] keypoints in the world, None when unavailable.
    grip: grip command in [0, 1] (1 = closed), None when unknown.
    target: (4, 4) operator target x_hat after the teleop mapping, None when clutched out.
    """

    T_world_hand: F64 | None = None
    landmarks_world: F64 | None = None
    grip: float | None = None
    target: F64 | None = None

    @property
    def tracked(self) -> bool:
        return self.T_world_hand is not None


@dataclass(frozen=True)
class CameraView:
    """One camera image with the detected hand drawn on it.

    image: (h, w, 3) uint8 RGB. landmarks_uv: (21, 2) [px] in that image, None if no hand.
    The viewer sends a new image only when this object changes (identity), at its own rate.
    """

    image: NDArray[np.uint8]
    landmarks_uv: F64 | None = None


@dataclass(frozen=True)
class GraspCandidates:
    """Ranked grasp candidates on one part, in the part frame, best first.

    T_part_gripper: (n, 4, 4) gripper (flange) poses; opening: (n,) jaw opening drawn [m];
    quality: (n,) in [0, 1]; contacts: (n, 2, 3) contact pair [m] or None.
    in_reach: index of the candidate inside the hand's vicinity (highlighted), or None;
    chosen: index of the candidate the gripper is aligning to or holding (marked), or None.
    The viewer re-sends the ghosts only when `T_part_gripper` is a different array, so make
    per-tick changes with `dataclasses.replace(c, in_reach=i)`.
    """

    part: str
    T_part_gripper: F64
    opening: F64
    quality: F64
    contacts: F64 | None = None
    arm: str | None = None
    in_reach: int | None = None
    chosen: int | None = None

    def __post_init__(self) -> None:
        T = _array(self.T_part_gripper, (None, 4, 4), "T_part_gripper")
        n = T.shape[0]
        object.__setattr__(self, "T_part_gripper", T)
        object.__setattr__(self, "opening", _array(self.opening, (n,), "opening"))
        object.__setattr__(self, "quality", _array(self.quality, (n,), "quality"))
        if self.contacts is not None:
            object.__setattr__(self, "contacts", _array(self.contacts, (n, 2, 3), "contacts"))
        for name in ("in_reach", "chosen"):
            i = getattr(self, name)
            if i is not None and not 0 <= i < n:
                raise ConfigError(f"index {i} outside the {n} candidates", field=name)

    def __len__(self) -> int:
        return int(self.T_part_gripper.shape[0])

    @classmethod
    def from_grasp_set(cls, grasps: Any, *, arm: str | None = None) -> GraspCandidates:
        """From an `unsnap.affordance.GraspSet` (read by attribute: part, T_part_gripper,
        opening, quality, contacts)."""
        return cls(
            part=str(grasps.part),
            T_part_gripper=np.asarray(grasps.T_part_gripper, float),
            opening=np.asarray(grasps.opening, float),
            quality=np.asarray(grasps.quality, float),
            contacts=np.asarray(grasps.contacts, float),
            arm=arm,
        )


@dataclass(frozen=True)
class DirectionView:
    """The disassembly direction of one mate, drawn as arrows from the mate, in the part frame.

    origin: (3,) start of the first arrow [m]. steps: (k, 3) arrow vectors [m] (direction
    times drawn length): k = 1 for a horizontal release, k = 2 for a diagonal one, the second
    arrow starting at the first's tip. peak_force: the release's peak force [N]. mates: the
    snap-fit mates whose release it shows (empty: its own `mate`); once every one of them is
    released (the frame's `hooks_engaged`) it is drawn released (`released`), in every view.
    """

    mate: str
    part: str
    origin: F64
    steps: F64
    kind: DirectionKind
    peak_force: float = float("nan")
    mates: tuple[str, ...] = ()

    def released(self, hooks_engaged: Mapping[str, bool]) -> bool:
        """Whether every mate it shows is released in `hooks_engaged` (a mate it does not
        name counts as engaged)."""
        return all(hooks_engaged.get(m, True) is False for m in self.mates or (self.mate,))

    def __post_init__(self) -> None:
        object.__setattr__(self, "origin", _array(self.origin, (3,), "origin"))
        steps = _array(self.steps, (None, 3), "steps")
        want = 1 if self.kind == "horizontal" else 2 if self.kind == "diagonal" else None
        if want is None:
            raise ConfigError(f"kind must be horizontal or diagonal, got {self.kind!r}")
        if steps.shape[0] != want:
            raise ConfigError(
                f"a {self.kind} direction has {want} arrow(s), got {steps.shape[0]}", field="steps"
            )
        object.__setattr__(self, "steps", steps)

    def segments(self) -> F64:
        """(k, 2, 3) arrow start and end points in the part frame [m], chained tip to tail."""
        ends = self.origin + np.cumsum(self.steps, axis=0)
        starts = np.vstack([self.origin, ends[:-1]])
        return np.stack([starts, ends], axis=1)


@dataclass(frozen=True)
class HookView:
    """A snap-fit cantilever hook on a part, in the part frame, for drawing.

    root: (3,) beam root [m]; beam_axis: (3,) unit vector from root to tip; deflection_axis:
    (3,) unit vector the hook's undercut points along; length L, thickness h (along the
    deflection axis), width b and undercut y [m]. engaged: False once released.
    """

    mate: str
    part: str
    root: F64
    beam_axis: F64
    deflection_axis: F64
    length: float
    thickness: float
    width: float
    undercut: float
    engaged: bool = True

    def __post_init__(self) -> None:
        object.__setattr__(self, "root", _array(self.root, (3,), "root"))
        for name in ("beam_axis", "deflection_axis"):
            v = _array(getattr(self, name), (3,), name)
            n = float(np.linalg.norm(v))
            if n < 1e-9:
                raise ConfigError("axis has zero length", field=name)
            object.__setattr__(self, name, v / n)
        for name in ("length", "thickness", "width"):
            if not float(getattr(self, name)) > 0:
                raise ConfigError(f"must be > 0 m, got {getattr(self, name)}", field=name)


@dataclass(frozen=True)
class ViewerFrame:
    """Everything that changes from tick to tick.

    t: session time [s]; phase: the session phase name; bodies: MuJoCo body poses (robots and
    parts are drawn from them), None keeps the last ones; joints: arm -> (7,) joint angles
    [rad] and part_poses: part -> (4, 4) world pose: given instead of `bodies` (a frame made
    from a session's Tick), the viewer poses its model from them and the arms' gripper
    widths (`viz.poser`), never reading a simulator; arms: one status per arm;
    active_arm: the arm the operator drives; hand, camera: operator input (None = none);
    grasps: candidate sets (one per part/arm); directions: disassembly arrows;
    hooks_engaged: mate name -> still engaged (released hooks are drawn faded);
    warnings: messages shown in the HUD (monitors, stale input, limits); notes: information
    the HUD shows without a warning sign (how many candidates are in reach, gain changes);
    paused: the session is paused; result: the outcome once the session has ended
    ("SUCCESS ..." or "FAILED: <reason>"), None while it runs (the HUD's banner and the
    end-of-session overlay show it).
    """

    t: float = 0.0
    phase: str = "idle"
    bodies: BodyPoses | None = None
    joints: Mapping[str, F64] = field(default_factory=dict)
    part_poses: Mapping[str, F64] = field(default_factory=dict)
    arms: tuple[ArmStatus, ...] = ()
    active_arm: str | None = None
    hand: HandView | None = None
    camera: CameraView | None = None
    grasps: tuple[GraspCandidates, ...] = ()
    directions: tuple[DirectionView, ...] = ()
    hooks_engaged: dict[str, bool] = field(default_factory=dict)
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    paused: bool = False
    result: str | None = None
