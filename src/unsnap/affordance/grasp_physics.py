"""Physics check of grasp candidates in MuJoCo: close a free-floating simulated Hand-E on
the part, lift it and shake it, and see whether the part stays put in the gripper.

The rig (built with MjSpec from `HandEGeometry`): the gripper housing is a mocap body (its
pose is commanded kinematically); two fingers slide along its x axis, each driven by a stiff
position servo whose force is capped at the grip force, so closing squeezes the part with
that force from both sides (a joint-equality coupling would be too soft at finger masses). The part is a free body whose collision shape is
the convex hull of its mesh (MuJoCo's rule for meshes). Gravity is off while the fingers
close, so no table is needed. Elliptic friction cones, impratio 10, 1 ms, implicitfast.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.affordance.grasp_set import GraspSet
from unsnap.errors import MeshError, check_range
from unsnap.geometry.se3 import (
    matrix_to_quat,
    quat_angle,
    quat_conj,
    quat_from_axis_angle,
    quat_mul,
    quat_to_matrix,
)
from unsnap.robots.hande_geometry import HANDE, HandEGeometry

F64 = NDArray[np.float64]

GRAVITY = np.array([0.0, 0.0, -9.81])
PART_START = np.array([0.0, 0.0, 0.5])  # [m] where the part floats at the start of a trial
CENTRE_KP = 50000.0  # [N/m] stiffness of the finger linkage's centring
WELD_TIMECONST = 0.005
PAD_TIMECONST = 0.002  # [s] pad contact: as stiff as a 1 ms step allows, ~0.5 mm at 60 N  # [s] mocap-to-gripper weld: stiff, but over 2 time steps


@dataclass(frozen=True)
class PhysicsCheckConfig:
    """Settings of a lift-and-shake trial (SI units).

    grip_force [N]; finger_kp [N/m]; pad_friction: (sliding, torsional [m], rolling [m]);
    density of the part [kg/m^3]; times [s]; lift_height [m]; shake_amplitude [m];
    shake_angle_deg [deg]; shake_frequency [Hz]; max_slip [m] and max_slip_angle_deg [deg]:
    a part that moved more than this relative to the gripper between the end of closing
    and the end of the trial has not held.
    """

    timestep: float = 1e-3
    grip_force: float = 60.0
    finger_kp: float = 20000.0
    pad_friction: tuple[float, float, float] = (0.8, 0.005, 0.0001)
    density: float = 1000.0
    close_time: float = 0.4
    settle_time: float = 0.3
    lift_height: float = 0.10
    lift_time: float = 0.5
    shake_amplitude: float = 0.02
    shake_angle_deg: float = 15.0
    shake_frequency: float = 2.0
    shake_time: float = 1.0
    hold_time: float = 0.2
    max_slip: float = 0.01
    max_slip_angle_deg: float = 10.0

    def __post_init__(self) -> None:
        check_range(self.timestep, field="timestep", low=1e-5, high=0.01, unit="s")
        check_range(self.grip_force, field="grip_force", low=1.0, high=1000.0, unit="N")
        check_range(self.density, field="density", low=1.0, high=30000.0, unit="kg/m^3")
        check_range(
            self.max_slip, field="max_slip", low=0.0, high=1.0, low_inclusive=False, unit="m"
        )


@dataclass(frozen=True)
class GraspTrial:
    """Outcome of one trial: held; slip_position [m] and slip_angle [rad] of the part in the
    gripper frame from the end of closing to the end; closed_opening [m] after closing."""

    held: bool
    slip_position: float
    slip_angle: float
    closed_opening: float
    reason: str = ""


def _min_jerk(s: float) -> float:
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


CONVEX_VOLUME_TOLERANCE = 0.01
"""A part counts as convex when its volume is within this fraction of its hull's."""


def is_convex_enough(part: trimesh.Trimesh) -> bool:
    """Whether MuJoCo, which collides a mesh as its convex hull, collides `part` as it is
    (its volume within `CONVEX_VOLUME_TOLERANCE` of its hull's)."""
    hull = part.convex_hull
    return abs(hull.volume - abs(part.volume)) <= CONVEX_VOLUME_TOLERANCE * hull.volume


class GraspRig:
    """A MuJoCo model of the free-floating Hand-E and one convex part (mesh in its own
    frame [m]); a non-convex part raises `MeshError` unless `allow_convex_hull`."""

    def __init__(
        self,
        part: trimesh.Trimesh,
        *,
        config: PhysicsCheckConfig | None = None,
        gripper: HandEGeometry = HANDE,
        allow_convex_hull: bool = False,
    ) -> None:
        import mujoco

        if not allow_convex_hull and not is_convex_enough(part):
            raise MeshError(
                "MuJoCo collides a mesh as its convex hull and this part is not convex "
                f"(volume {abs(part.volume):.3g} m^3 vs hull {part.convex_hull.volume:.3g} m^3); "
                "decompose it or pass allow_convex_hull=True"
            )

        self._mj = mujoco
        self.config = cfg = config or PhysicsCheckConfig()
        self.gripper = g = gripper
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        spec.option.timestep = cfg.timestep
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
        spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = 10.0
        spec.option.solver = mujoco.mjtSolver.mjSOL_NEWTON
        spec.option.gravity = [0.0, 0.0, 0.0]

        spec.add_mesh(
            name="part",
            uservert=np.asarray(part.vertices, float).ravel().tolist(),
            userface=np.asarray(part.faces, np.int32).ravel().tolist(),
        )
        body = spec.worldbody.add_body(name="part", pos=PART_START.tolist())
        body.add_freejoint(name="part")
        body.add_geom(
            name="part",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname="part",
            density=cfg.density,
            contype=2,
            conaffinity=1,
            condim=4,
            friction=list(cfg.pad_friction),
            rgba=[0.8, 0.5, 0.2, 1],
        )

        # the mocap target moves kinematically; the gripper is a free body welded to it, so
        # it has a real velocity and drags the part by friction (a mocap body's own velocity
        # is zero to the solver, so pads on it would not)
        spec.worldbody.add_body(name="target", mocap=True)
        hand = spec.worldbody.add_body(name="hand")
        hand.add_freejoint(name="hand")
        hand.gravcomp = 1.0
        hand.add_geom(
            name="mount",
            type=mujoco.mjtGeom.mjGEOM_CYLINDER,
            pos=[0, 0, g.mount_length / 2],
            size=[g.mount_radius, g.mount_length / 2, 0],
            mass=g.mount_mass,
            contype=1,
            conaffinity=2,
            rgba=[0.3, 0.3, 0.3, 1],
        )
        hand.add_geom(
            name="housing",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            pos=[0, 0, g.body_center_z],
            size=list(g.body_half),
            mass=g.body_mass,
            contype=1,
            conaffinity=2,
            rgba=[0.15, 0.15, 0.17, 1],
        )
        for side, sign in (("left", -1.0), ("right", 1.0)):
            f = hand.add_body(
                name=f"finger_{side}", pos=[sign * g.finger_half[0], 0, g.finger_center_z]
            )
            f.gravcomp = 1.0
            f.add_joint(
                name=f"finger_{side}",
                type=mujoco.mjtJoint.mjJNT_SLIDE,
                axis=[sign, 0, 0],
                range=[0.0, g.stroke / 2],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                damping=5.0,
                armature=0.05,
            )
            f.add_geom(
                name=f"pad_{side}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=list(g.finger_half),
                mass=g.finger_mass,
                friction=list(cfg.pad_friction),
                condim=4,
                contype=1,
                conaffinity=2,
                solref=[PAD_TIMECONST, 1.0],
                solimp=[0.95, 0.99, 0.001, 0.5, 2.0],
                rgba=[0.6, 0.6, 0.62, 1],
            )
        spec.add_equality(
            type=mujoco.mjtEq.mjEQ_WELD,
            name1="hand",
            name2="target",
            objtype=mujoco.mjtObj.mjOBJ_BODY,
            solref=[WELD_TIMECONST, 1.0],
            data=[0.0] * 6 + [1.0, 0.0, 0.0, 0.0] + [1.0, 0.0],
        )
        # the Hand-E's linkage: one force-capped servo on the sum of the finger positions
        # (the squeeze) and a stiff one holding their difference at zero (the centring)
        for name, coef in (("squeeze", (1.0, 1.0)), ("centre", (1.0, -1.0))):
            t = spec.add_tendon(name=name)
            t.wrap_joint("finger_left", coef[0])
            t.wrap_joint("finger_right", coef[1])
        act = spec.add_actuator(name="squeeze", target="squeeze")
        act.trntype = mujoco.mjtTrn.mjTRN_TENDON
        act.set_to_position(kp=cfg.finger_kp, dampratio=1.0)
        act.ctrlrange = [-0.02, g.stroke]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-cfg.grip_force, cfg.grip_force]
        act = spec.add_actuator(name="centre", target="centre")
        act.trntype = mujoco.mjtTrn.mjTRN_TENDON
        act.set_to_position(kp=CENTRE_KP, dampratio=1.0)

        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        m = self.model
        self._part_qadr = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "part")]
        self._fingers = [
            m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"finger_{s}")]
            for s in ("left", "right")
        ]
        self._part_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "part")
        self._hand_body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "hand")
        self._part_geom = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "part")
        self._pads = [
            mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"pad_{s}") for s in ("left", "right")
        ]
        self._hand_qadr = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "hand")]

    # ---------------------------------------------------------------- helpers
    def _part_pose(self) -> tuple[F64, F64]:
        d = self.data
        return d.xpos[self._part_body].copy(), d.xquat[self._part_body].copy()

    def _both_pads_touch(self) -> bool:
        d = self.data
        touching = set()
        for i in range(d.ncon):
            g1, g2 = int(d.contact.geom1[i]), int(d.contact.geom2[i])
            if self._part_geom in (g1, g2):
                touching |= {g1, g2} & set(self._pads)
        return len(touching) == 2

    def _set_hand(self, p: F64, q: F64) -> None:
        self.data.mocap_pos[0] = p
        self.data.mocap_quat[0] = q

    def trial(self, T_part_gripper: F64, opening: float) -> GraspTrial:
        """Close on the part with the gripper at `T_part_gripper` (4, 4), jaw opened to
        `opening` [m]; lift, shake, and report whether it held."""
        mj, m, d, cfg = self._mj, self.model, self.data, self.config
        mj.mj_resetData(m, d)
        m.opt.gravity[:] = 0.0
        d.qpos[self._part_qadr : self._part_qadr + 3] = PART_START
        d.qpos[self._part_qadr + 3 : self._part_qadr + 7] = [1, 0, 0, 0]
        half = min(max(opening, 0.0), self.gripper.stroke) / 2
        for a in self._fingers:
            d.qpos[a] = half
        T_world_hand = np.eye(4)
        T_world_hand[:3, 3] = PART_START
        T_world_hand = T_world_hand @ np.asarray(T_part_gripper, float)
        p0 = T_world_hand[:3, 3].copy()
        q0 = matrix_to_quat(T_world_hand[:3, :3])
        self._set_hand(p0, q0)
        d.qpos[self._hand_qadr : self._hand_qadr + 3] = p0
        d.qpos[self._hand_qadr + 3 : self._hand_qadr + 7] = q0
        d.ctrl[:] = (2 * half, 0.0)
        mj.mj_forward(m, d)

        def steps(seconds: float) -> int:
            return max(1, round(seconds / cfg.timestep))

        d.ctrl[0] = -0.01  # past closed: the servo saturates at the grip force on contact
        for _ in range(steps(cfg.close_time)):
            mj.mj_step(m, d)
        m.opt.gravity[:] = GRAVITY
        for _ in range(steps(cfg.settle_time)):
            mj.mj_step(m, d)
        closed = float(d.qpos[self._fingers[0]] + d.qpos[self._fingers[1]])
        if not self._both_pads_touch():
            return GraspTrial(False, math.inf, math.inf, closed, "pads not both on the part")

        def rel() -> tuple[F64, F64]:
            p, q = self._part_pose()
            ph, qh = d.xpos[self._hand_body], d.xquat[self._hand_body]
            return quat_to_matrix(qh).T @ (p - ph), quat_mul(quat_conj(qh), q)

        rp0, rq0 = rel()
        n = steps(cfg.lift_time)
        for i in range(n):
            self._set_hand(p0 + _min_jerk((i + 1) / n) * np.array([0, 0, cfg.lift_height]), q0)
            mj.mj_step(m, d)
        top = p0 + np.array([0, 0, cfg.lift_height])
        n = steps(cfg.shake_time)
        w = 2.0 * math.pi * cfg.shake_frequency
        amp = math.radians(cfg.shake_angle_deg)
        for i in range(n):
            t = (i + 1) * cfg.timestep
            ramp = min(1.0, t / 0.2, (cfg.shake_time - t) / 0.2 + 1e-9)
            off = (
                cfg.shake_amplitude
                * ramp
                * np.array([math.sin(w * t), math.sin(w * t + 2.1), 0.6 * math.sin(1.5 * w * t)])
            )
            qs = quat_from_axis_angle([1.0, 0.6, 0.3], amp * ramp * math.sin(w * t + 0.7))
            self._set_hand(top + off, quat_mul(qs, q0))
            mj.mj_step(m, d)
        self._set_hand(top, q0)
        for _ in range(steps(cfg.hold_time)):
            mj.mj_step(m, d)
        rp1, rq1 = rel()
        slip = float(np.linalg.norm(rp1 - rp0))
        ang = quat_angle(rq0, rq1)
        held = slip <= cfg.max_slip and ang <= math.radians(cfg.max_slip_angle_deg)
        if not np.isfinite(d.qpos).all():
            return GraspTrial(False, math.inf, math.inf, closed, "simulation diverged")
        if not self._both_pads_touch():
            return GraspTrial(False, slip, ang, closed, "dropped")
        reason = "" if held else f"slipped {slip * 1e3:.1f} mm / {math.degrees(ang):.1f} deg"
        return GraspTrial(held, slip, ang, closed, reason)


def hold_fraction(
    part: trimesh.Trimesh,
    grasps: GraspSet,
    *,
    top: int = 20,
    config: PhysicsCheckConfig | None = None,
    gripper: HandEGeometry = HANDE,
    allow_convex_hull: bool = False,
) -> tuple[float, list[GraspTrial]]:
    """Run the trial on the `top` best distinct grasps; (fraction that held, trials).
    allow_convex_hull: shake a non-convex part as its convex hull (see `GraspRig`)."""
    best = grasps.top(top)
    if len(best) == 0:
        return 0.0, []
    rig = GraspRig(part, config=config, gripper=gripper, allow_convex_hull=allow_convex_hull)
    trials = [rig.trial(best.T_part_gripper[i], float(best.opening[i])) for i in range(len(best))]
    return sum(t.held for t in trials) / len(trials), trials
