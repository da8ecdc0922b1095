"""Physics check of grasp candidates in MuJoCo: close the session's simulated Hand-E on the
part with the session's grip force, lift it, shake it along and about each axis at the
teleoperation limits' accelerations, and see whether the part stays put in the gripper.

The rig (MjSpec): the gripper is `models.hande_spec.add_hande` with the sim's actuators
(`robots.sim.hande.add_gripper_actuators`; servo damping moved into the joints as the cell
does), the very model the session drives: per-finger position servos whose force is
capped at the grip force, closing at the session's speed with the setpoint run past the
target (`robots.sim.sim.SQUEEZE_MARGIN`), the session's pad friction, priority and softness.
It hangs from a free body welded to a mocap target, so it has a real velocity and drags the
part by friction. The part is a free body collided as its convex pieces
(`affordance.grasp_decomposition`: its hull when convex, else CoACD's pieces), so a grasp
in a hollow is shaken on the shape itself. Gravity is off while the fingers close, so no table is
needed. The cell's solver settings: 1 ms, implicit, Newton, elliptic cones, impratio 10.

The shake: after a 0.1 m lift, two cycles at `shake_frequency` along world x, y, z, then
about x, y, z through the grasp centre, each a (1 - cos) profile whose peak acceleration is
the teleoperation limit (`control.cartesian_limiter.CartesianLimits`: 2 m/s^2 and
8 rad/s^2, the most an operator's pull can command; peak speeds 0.16 m/s and 0.64 rad/s stay
under its 0.25 m/s and 1 rad/s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.affordance.grasp_decomposition import convex_pieces, is_convex_enough, volume_excess
from unsnap.affordance.grasp_set import GraspSet
from unsnap.errors import check_range
from unsnap.geometry.se3 import (
    matrix_to_quat,
    quat_angle,
    quat_conj,
    quat_from_axis_angle,
    quat_mul,
    quat_to_matrix,
)
from unsnap.models.hande import HANDE, HandEGeometry

F64 = NDArray[np.float64]

__all__ = [
    "GraspRig",
    "GraspTrial",
    "PhysicsCheckConfig",
    "hold_fraction",
    "is_convex_enough",
]

GRAVITY = np.array([0.0, 0.0, -9.81])
PART_START = np.array([0.0, 0.0, 0.5])  # [m] where the part floats at the start of a trial
WELD_TIMECONST = 0.005  # [s] mocap-to-gripper weld: stiff, but over several time steps
PART_BITS = (1, 2)  # (contype, conaffinity): the world's bit; touches arm 0's gripper
AXES = np.eye(3)


@dataclass(frozen=True)
class PhysicsCheckConfig:
    """Settings of a lift-and-shake trial (SI units).

    grip_force [N] and grip_speed [m/s]: the session's (`SessionConfig`); pad_friction:
    None = the session's pads, else (sliding, torsional [m], rolling [m]); density of the
    part [kg/m^3]; times [s]; lift_height [m]; shake_acceleration [m/s^2] and
    shake_angular_acceleration [rad/s^2]: peak of each shake (the teleoperation limits);
    shake_frequency [Hz]; shake_cycles per axis; max_slip [m] and max_slip_angle_deg [deg]:
    a part that moved more than this relative to the gripper between the end of closing
    and the end of the trial has not held.
    """

    timestep: float = 1e-3
    grip_force: float = 100.0
    grip_speed: float = 0.08
    pad_friction: tuple[float, float, float] | None = None
    density: float = 1000.0
    settle_time: float = 0.3
    lift_height: float = 0.10
    lift_time: float = 0.5
    shake_acceleration: float = 2.0
    shake_angular_acceleration: float = 8.0
    shake_frequency: float = 2.0
    shake_cycles: int = 2
    hold_time: float = 0.2
    max_slip: float = 0.01
    max_slip_angle_deg: float = 10.0

    def __post_init__(self) -> None:
        check_range(self.timestep, field="timestep", low=1e-5, high=0.01, unit="s")
        check_range(self.grip_force, field="grip_force", low=1.0, high=1000.0, unit="N")
        check_range(self.grip_speed, field="grip_speed", low=1e-3, high=1.0, unit="m/s")
        check_range(self.density, field="density", low=1.0, high=30000.0, unit="kg/m^3")
        check_range(self.shake_acceleration, field="shake_acceleration", low=0.0, high=100.0)
        check_range(
            self.shake_angular_acceleration, field="shake_angular_acceleration", low=0.0, high=500.0
        )
        check_range(
            self.shake_frequency, field="shake_frequency", low=0.1, high=50.0, low_inclusive=False
        )
        check_range(self.shake_cycles, field="shake_cycles", low=0, high=100)
        check_range(
            self.max_slip, field="max_slip", low=0.0, high=1.0, low_inclusive=False, unit="m"
        )


@dataclass(frozen=True)
class GraspTrial:
    """Outcome of one trial: held; slip_position [m] and slip_angle [rad] of the part on the
    pads (in the gripper frame moved to the fingers' midpoint) from the end of closing to
    the end; closed_opening [m] after closing; finger_drift [m]: how far the fingers'
    midpoint moved along the closing axis meanwhile (the session's model drives each finger
    by its own force-capped servo, so a squeezing pair has no stiffness along that axis and
    floats under inertial loads, part and all)."""

    held: bool
    slip_position: float
    slip_angle: float
    closed_opening: float
    reason: str = ""
    finger_drift: float = 0.0


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


class GraspRig:
    """A MuJoCo model of the session's Hand-E, free-floating, and one part (mesh in its own
    frame [m]) collided as convex pieces: `pieces` if given, its hull with
    `allow_convex_hull`, else `grasp_decomposition.convex_pieces` (cached in `cache_dir`)."""

    def __init__(
        self,
        part: trimesh.Trimesh,
        *,
        config: PhysicsCheckConfig | None = None,
        gripper: HandEGeometry = HANDE,
        allow_convex_hull: bool = False,
        pieces: Sequence[trimesh.Trimesh] | None = None,
        cache_dir: str | Path | None = None,
    ) -> None:
        import mujoco

        from unsnap.models.hande_spec import add_hande
        from unsnap.robots.sim.hande import add_gripper_actuators, finger_servo_damping_into_joints

        if pieces is None:
            pieces = (
                [part.convex_hull]
                if allow_convex_hull
                else convex_pieces(part, cache_dir=cache_dir)
            )
        self.pieces = list(pieces)
        self.volume_excess = volume_excess(part, self.pieces)
        """How much the collided pieces' volume exceeds the part's (fraction)."""
        self._mj = mujoco
        self.config = cfg = config or PhysicsCheckConfig()
        self.gripper = g = gripper
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        spec.option.timestep = cfg.timestep
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICIT
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = 10.0
        spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
        spec.option.gravity = [0.0, 0.0, 0.0]

        body = spec.worldbody.add_body(name="part", pos=PART_START.tolist())
        body.add_freejoint(name="part")
        for i, piece in enumerate(self.pieces):
            spec.add_mesh(
                name=f"part_{i}",
                uservert=np.asarray(piece.vertices, float).ravel().tolist(),
                userface=np.asarray(piece.faces, np.int32).ravel().tolist(),
            )
            body.add_geom(
                name=f"part_{i}",
                type=mujoco.mjtGeom.mjGEOM_MESH,
                meshname=f"part_{i}",
                density=cfg.density,
                contype=PART_BITS[0],
                conaffinity=PART_BITS[1],
                condim=4,
                rgba=[0.8, 0.5, 0.2, 1],
            )

        # the mocap target moves kinematically; the gripper hangs from a free body welded to
        # it (a mocap body's own velocity is zero to the solver, so pads on it would not
        # drag the part)
        spec.worldbody.add_body(name="target", mocap=True)
        hand = spec.worldbody.add_body(name="hand")
        hand.add_freejoint(name="hand")
        hand.gravcomp = 1.0
        hand.add_geom(name="hand_core", size=[0.005, 0, 0], mass=0.01, contype=0, conaffinity=0)
        add_hande(hand, prefix="", arm_index=0, n_arms=1, geometry=g)
        add_gripper_actuators(spec, prefix="", geometry=g)
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_WELD,
            name1="hand",
            name2="target",
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            solref=[WELD_TIMECONST, 1.0],
            data=[0.0] * 6 + [1.0, 0.0, 0.0, 0.0] + [1.0, 0.0],
        )

        self.model = spec.compile()
        finger_servo_damping_into_joints(self.model, prefix="")
        self.data = mujoco.MjData(self.model)
        m = self.model

        def ident(kind: object, name: str) -> int:
            return int(mujoco.mj_name2id(m, kind, name))

        J, B, G = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_GEOM
        self._part_qadr = m.jnt_qposadr[ident(J, "part")]
        self._hand_qadr = m.jnt_qposadr[ident(J, "hand")]
        self._fingers = [m.jnt_qposadr[ident(J, f"finger_{s}")] for s in ("left", "right")]
        self._acts = [ident(mujoco.mjtObj.mjOBJ_ACTUATOR, f"finger_{s}") for s in ("left", "right")]
        self._part_body = ident(B, "part")
        self._hand_body = ident(B, "hand")
        self._part_geoms = {ident(G, f"part_{i}") for i in range(len(self.pieces))}
        self._pads = [ident(G, f"finger_{s}_col") for s in ("left", "right")]
        if cfg.pad_friction is not None:
            for p in self._pads:
                m.geom_friction[p] = cfg.pad_friction
        f = cfg.grip_force
        for a in self._acts:
            m.actuator_forcerange[a] = [-f, f]

    # ---------------------------------------------------------------- helpers
    @property
    def part_position(self) -> F64:
        """(3,) [m] the part's position in the world now."""
        return np.asarray(self.data.xpos[self._part_body], float).copy()

    def _part_pose(self) -> tuple[F64, F64]:
        d = self.data
        return d.xpos[self._part_body].copy(), d.xquat[self._part_body].copy()

    def _both_pads_touch(self) -> bool:
        d = self.data
        touching = set()
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            if g1 in self._part_geoms or g2 in self._part_geoms:
                touching |= {g1, g2} & set(self._pads)
        return len(touching) == 2

    def _set_hand(self, p: F64, q: F64) -> None:
        self.data.mocap_pos[0] = p
        self.data.mocap_quat[0] = q

    def _fingers_ctrl(self, half: float) -> None:
        for a in self._acts:
            self.data.ctrl[a] = half

    def trial(self, T_part_gripper: F64, opening: float) -> GraspTrial:
        """Close on the part with the gripper at `T_part_gripper` (4, 4), jaw opened to
        `opening` [m]; lift, shake, and report whether it held."""
        from unsnap.robots.sim.hande import FINGER_KP
        from unsnap.robots.sim.sim import SQUEEZE_MARGIN

        mj, m, d, cfg = self._mj, self.model, self.data, self.config
        mj.mj_resetData(m, d)
        m.opt.gravity[:] = 0.0
        d.qpos[self._part_qadr : self._part_qadr + 3] = PART_START
        d.qpos[self._part_qadr + 3 : self._part_qadr + 7] = [1, 0, 0, 0]
        width = min(max(opening, 0.0), self.gripper.stroke)
        for a in self._fingers:
            d.qpos[a] = width / 2
        T_world_hand = np.eye(4)
        T_world_hand[:3, 3] = PART_START
        T_world_hand = T_world_hand @ np.asarray(T_part_gripper, float)
        p0 = T_world_hand[:3, 3].copy()
        q0 = matrix_to_quat(T_world_hand[:3, :3])
        self._set_hand(p0, q0)
        d.qpos[self._hand_qadr : self._hand_qadr + 3] = p0
        d.qpos[self._hand_qadr + 3 : self._hand_qadr + 7] = q0
        self._fingers_ctrl(width / 2)
        mj.mj_forward(m, d)

        def steps(seconds: float) -> int:
            return max(1, round(seconds / cfg.timestep))

        # close as the session's SimGripper does: the setpoint runs to 0 at the grip speed,
        # SQUEEZE_MARGIN x force / kp past it, so the servo saturates at the grip force
        squeeze = SQUEEZE_MARGIN * cfg.grip_force / FINGER_KP
        setpoint = width
        for _ in range(steps(width / cfg.grip_speed + 0.15)):
            setpoint = max(0.0, setpoint - cfg.grip_speed * cfg.timestep)
            self._fingers_ctrl(0.5 * setpoint - squeeze)
            mj.mj_step(m, d)
        m.opt.gravity[:] = GRAVITY
        for _ in range(steps(cfg.settle_time)):
            mj.mj_step(m, d)
        closed = float(d.qpos[self._fingers[0]] + d.qpos[self._fingers[1]])
        if not self._both_pads_touch():
            return GraspTrial(False, math.inf, math.inf, closed, "pads not both on the part")

        def rel() -> tuple[F64, F64, float]:
            """The part's pose in the pads' frame (the gripper frame moved along x to the
            fingers' midpoint), and that midpoint's x [m]."""
            p, q = self._part_pose()
            ph, qh = d.xpos[self._hand_body], d.xquat[self._hand_body]
            mid = 0.5 * float(d.qpos[self._fingers[1]] - d.qpos[self._fingers[0]])
            r = quat_to_matrix(qh).T @ (p - ph) - np.array([mid, 0.0, 0.0])
            return r, quat_mul(quat_conj(qh), q), mid

        rp0, rq0, mid0 = rel()
        n = steps(cfg.lift_time)
        for i in range(n):
            self._set_hand(p0 + _min_jerk((i + 1) / n) * np.array([0, 0, cfg.lift_height]), q0)
            mj.mj_step(m, d)
        top = p0 + np.array([0, 0, cfg.lift_height])
        R0 = quat_to_matrix(q0)
        centre = top + self.gripper.tcp_offset * R0[:, 2]  # the grasp centre (TCP)
        w = 2.0 * math.pi * cfg.shake_frequency
        n = steps(cfg.shake_cycles / cfg.shake_frequency)
        lin = cfg.shake_acceleration / (w * w)  # [m] amplitude of a (1 - cos) of that peak
        ang = cfg.shake_angular_acceleration / (w * w)  # [rad]
        for k in range(6):
            axis = AXES[k % 3]
            for i in range(n):
                s = 1.0 - math.cos(w * (i + 1) * cfg.timestep)
                if k < 3:
                    self._set_hand(top + lin * s * axis, q0)
                else:
                    qs = quat_from_axis_angle(axis, ang * s)
                    Rs = quat_to_matrix(qs)
                    self._set_hand(centre + Rs @ (top - centre), quat_mul(qs, q0))
                mj.mj_step(m, d)
        self._set_hand(top, q0)
        for _ in range(steps(cfg.hold_time)):
            mj.mj_step(m, d)
        rp1, rq1, mid1 = rel()
        slip = float(np.linalg.norm(rp1 - rp0))
        angle = quat_angle(rq0, rq1)
        drift = abs(mid1 - mid0)
        held = slip <= cfg.max_slip and angle <= math.radians(cfg.max_slip_angle_deg)
        if not np.isfinite(d.qpos).all():
            return GraspTrial(False, math.inf, math.inf, closed, "simulation diverged")
        if not self._both_pads_touch():
            return GraspTrial(False, slip, angle, closed, "dropped", drift)
        reason = "" if held else f"slipped {slip * 1e3:.1f} mm / {math.degrees(angle):.1f} deg"
        return GraspTrial(held, slip, angle, closed, reason, drift)


def hold_fraction(
    part: trimesh.Trimesh,
    grasps: GraspSet,
    *,
    top: int = 20,
    config: PhysicsCheckConfig | None = None,
    gripper: HandEGeometry = HANDE,
    allow_convex_hull: bool = False,
    cache_dir: str | Path | None = None,
) -> tuple[float, list[GraspTrial]]:
    """Run the trial on the `top` best distinct grasps; (fraction that held, trials).
    A non-convex part is shaken as its convex decomposition (cached in `cache_dir`), or as
    its hull with `allow_convex_hull`."""
    best = grasps.top(top)
    if len(best) == 0:
        return 0.0, []
    rig = GraspRig(
        part,
        config=config,
        gripper=gripper,
        allow_convex_hull=allow_convex_hull,
        cache_dir=cache_dir,
    )
    trials = [rig.trial(best.T_part_gripper[i], float(best.opening[i])) for i in range(len(best))]
    return sum(t.held for t in trials) / len(trials), trials
