"""Stepping the MuJoCo work cell, and the sim backends of the Robot/Gripper contract.

`SimCell` owns the model and data, advances physics in fixed steps, and exposes ground
truth (body poses, exact mount wrenches) for metrics. `SimArm` and `SimGripper` implement
`robots.base` exactly as hardware does: the session cannot tell them apart.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from unsnap.errors import ConfigError, NotConnectedError
from unsnap.geometry.se3 import F64, matrix_to_quat
from unsnap.models.hande import HANDE
from unsnap.models.iiwa import JOINT_NAMES
from unsnap.robots.base import (
    ArmLimits,
    ArmState,
    Gripper,
    GripperCommandResult,
    GripperState,
    JointCommandResult,
    Robot,
    clip_gripper_command,
)
from unsnap.robots.sim.cell import CellConfig, build_model, disarm_exclusions
from unsnap.robots.sim.hande import FINGER_KP
from unsnap.robots.sim.kernels import advance_setpoints

StepHook = Callable[["SimCell"], None]

# The setpoint generator runs the joints at most this fraction of the rated speed, so the
# servo's tracking lag never pushes the measured speed over the limit.
SPEED_MARGIN = 0.88
SQUEEZE_MARGIN = 1.5  # the closing setpoint runs 1.5 x (force / kp) past the target
# [rad/s^2] setpoint acceleration limit. 6 rad/s^2 made the setpoint a slow rate limiter
# that destabilised the admittance loop against the snap-fitted cover; 30 does not.
JOINT_ACCEL = 30.0
# [s] successive goals closer in time than this are a stream: their velocity is fed forward
GOAL_STREAM_GAP = 0.02


def _ids(model: mujoco.MjModel, kind: mujoco.mjtObj, names: list[str]) -> np.ndarray:
    out = []
    for n in names:
        i = mujoco.mj_name2id(model, kind, n)
        if i < 0:
            raise ConfigError(f"the cell model has no {kind.name} named {n!r}")
        out.append(i)
    return np.array(out, dtype=int)


def _transform(xmat: F64, xpos: F64) -> F64:
    """(4, 4) from MuJoCo's (9,) row-major rotation and (3,) position (copies)."""
    T = np.zeros((4, 4))
    T[:3, :3] = xmat.reshape(3, 3)
    T[:3, 3] = xpos
    T[3, 3] = 1.0
    return T


class _SimConnection:
    """connect/disconnect of a simulated device: a flag; calls while disconnected raise."""

    _connected: bool = True

    def connect(self) -> None:
        self._connected = True

    def disconnect(self) -> None:
        self._connected = False

    @property
    def is_connected(self) -> bool:
        return self._connected


class SimArm(_SimConnection, Robot):
    """One simulated iiwa in joint position mode with a wrist F/T sensor.

    A goal is clipped to the joint limits and then approached by a setpoint that respects
    the joint speed limits (like the real controller's command guard) and an acceleration
    limit, so a far goal becomes a bounded, smooth motion rather than a jump.
    """

    def __init__(self, cell: SimCell, name: str):
        self.name = name
        self._cell = cell
        m = cell.model
        prefix = f"{name}/"
        jids = _ids(m, mujoco.mjtObj.mjOBJ_JOINT, [prefix + j for j in JOINT_NAMES])
        self._qadr = m.jnt_qposadr[jids]
        self._vadr = m.jnt_dofadr[jids]
        self._act = _ids(m, mujoco.mjtObj.mjOBJ_ACTUATOR, [prefix + j for j in JOINT_NAMES])
        self._fadr = m.sensor_adr[_ids(m, mujoco.mjtObj.mjOBJ_SENSOR, [prefix + "ft_force"])[0]]
        self._tadr = m.sensor_adr[_ids(m, mujoco.mjtObj.mjOBJ_SENSOR, [prefix + "ft_torque"])[0]]
        self._ft_idx = np.r_[self._fadr : self._fadr + 3, self._tadr : self._tadr + 3]
        self.ft_site = prefix + "ft"
        self.tcp_site = prefix + "tcp"
        self._limits = cell.config.arm_params.limits()
        # Velocity feed-forward through the setpoint: kp (ctrl - q) - b dq with
        # ctrl = q_sp + (b / kp) v_sp is a PD on the tracking error (see cell.py).
        self._ff = m.dof_damping[self._vadr] / m.actuator_gainprm[self._act, 0]
        self._vmax = SPEED_MARGIN * self._limits.velocity
        # the same as python floats, for the per-tick command
        self._lower, self._upper = self._limits.lower.tolist(), self._limits.upper.tolist()
        self._vmax_l = self._vmax.tolist()
        self._step_l = (self._vmax * m.opt.timestep).tolist()
        self._connected = True
        self._block: _SetpointBlock | None = None
        self._sl = slice(0, 7)
        self._t_goal = -1.0

    # The setpoint state lives in the cell's shared block (one vectorised update per step).
    @property
    def goal(self) -> F64:
        assert self._block is not None
        return self._block.goal[self._sl]

    @goal.setter
    def goal(self, value: F64) -> None:
        assert self._block is not None
        self._block.goal[self._sl] = value
        self._block.moving = True

    @property
    def setpoint(self) -> F64:
        assert self._block is not None
        return self._block.sp[self._sl]

    @property
    def setpoint_vel(self) -> F64:
        assert self._block is not None
        return self._block.v[self._sl]

    # -- contract

    @property
    def limits(self) -> ArmLimits:
        return self._limits

    def _check(self) -> None:
        if not self._connected:
            raise NotConnectedError(f"sim arm {self.name!r} is disconnected")

    def read_state(self) -> ArmState:
        self._check()
        d = self._cell.data
        return ArmState(
            t=float(d.time),
            q=d.qpos[self._qadr],  # fancy indexing copies
            dq=d.qvel[self._vadr],
            q_cmd=self.setpoint.copy(),
            wrench_mount=self._cell.noisy(self.exact_mount_wrench()),
        )

    def send_joint_command(self, q: ArrayLike) -> JointCommandResult:
        self._check()
        req = np.asarray(q, dtype=float).reshape(-1)
        if req.shape != (7,) or not np.all(np.isfinite(req)):
            reason = (
                "expected 7 joint positions" if req.shape != (7,) else "non-finite joint command"
            )
            held = self.setpoint.copy()
            assert self._block is not None
            self._block.vgoal[self._sl] = 0.0
            self.goal = held
            return JointCommandResult(
                requested=req,
                sent=held,
                clipped=np.zeros(7, dtype=bool),
                rejected=True,
                reason=reason + "; holding position",
            )
        # On python floats from here: 7 values, and numpy's per-call cost would exceed the
        # arithmetic (this runs for every arm every control tick).
        b, sl = self._block, self._sl
        assert b is not None
        want = req.tolist()
        sent = [
            min(max(x, lo), hi) for x, lo, hi in zip(want, self._lower, self._upper, strict=True)
        ]
        clipped = [s != x for s, x in zip(sent, want, strict=True)]
        now = float(self._cell.data.time)
        dtg = now - self._t_goal
        if 0.0 < dtg <= GOAL_STREAM_GAP:
            b.vgoal[sl] = [
                min(max((s - g) / dtg, -vm), vm)
                for s, g, vm in zip(sent, b.goal[sl].tolist(), self._vmax_l, strict=True)
            ]
        else:
            b.vgoal[sl] = 0.0
        self._t_goal = now
        b.goal[sl] = sent
        b.moving = True
        rate_limited = any(
            abs(s - p) > st for s, p, st in zip(sent, b.sp[sl].tolist(), self._step_l, strict=True)
        )
        return JointCommandResult(
            requested=req,
            sent=np.array(sent),
            clipped=np.array(clipped),
            rate_limited=rate_limited,
            reason="clipped to the joint limits" if any(clipped) else "",
        )

    # -- sim side
    def exact_mount_wrench(self) -> F64:
        """(6,) the wrench the gripper applies to the flange, sensor frame, no noise.

        MuJoCo's force/torque sensors report what the parent (the flange) applies to the
        child (the gripper); the tool-on-flange wrench is its negative.
        """
        return -self._cell.data.sensordata[self._ft_idx]

    def joint_positions(self) -> F64:
        return self._cell.data.qpos[self._qadr]  # a copy (fancy indexing)

    def hold(self) -> JointCommandResult:
        """Stop now: setpoint and goal at the measured joints, setpoint velocity zero."""
        self._check()
        self.hold_current()
        q = self.joint_positions()
        return JointCommandResult(
            requested=q, sent=q.copy(), clipped=np.zeros(7, dtype=bool), reason="hold"
        )

    def hold_current(self) -> None:
        """Reset the setpoint to the measured joints, at rest (after a reset or teleport)."""
        q = self.joint_positions()
        assert self._block is not None
        b, sl = self._block, self._sl
        b.goal[sl], b.sp[sl], b.v[sl], b.vgoal[sl] = q, q, 0.0, 0.0
        self._t_goal = -1.0
        self._cell.data.ctrl[self._act] = q


class _SetpointBlock:
    """Rate- and acceleration-limited joint setpoints of all arms, advanced in one go.

    Per joint: the setpoint velocity moves toward the goal's own velocity (estimated from
    successive commands, so a streamed trajectory is followed without lag) plus the fastest
    speed from which it can still stop at the goal (sqrt(2 a |e|)), capped at the speed
    limit, changing by at most a dt per step.
    """

    def __init__(self, arms: list[SimArm], data: mujoco.MjData):
        n = 7 * len(arms)
        self.goal, self.sp, self.v = np.zeros(n), np.zeros(n), np.zeros(n)
        self.vgoal = np.zeros(n)
        self.vmax = np.concatenate([a._vmax for a in arms]).astype(np.float64)
        self.ff = np.concatenate([a._ff for a in arms]).astype(np.float64)
        self.act = np.concatenate([a._act for a in arms]).astype(np.int64)
        self.data = data
        self._ctrl = data.ctrl  # a view of MjData's memory, for its life (see __setstate__)
        self.moving = False
        for i, a in enumerate(arms):
            a._block, a._sl = self, slice(7 * i, 7 * i + 7)
        # numba compiles (or loads from its disk cache) the step now, not in the first one
        advance_setpoints(
            self.goal.copy(), self.sp.copy(), self.v.copy(), self.vgoal.copy(), self.vmax,
            self.ff, self.act, self._ctrl.copy(), 1e-3, JOINT_ACCEL,
        )  # fmt: skip

    def __getstate__(self) -> dict[str, object]:
        state = self.__dict__.copy()
        del state["_ctrl"]  # a copy of it would not be the copied MjData's memory
        return state

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._ctrl = self.data.ctrl

    def advance(self, dt: float) -> None:
        if not self.moving:
            return
        # compiled: it runs every physics step
        self.moving = advance_setpoints(
            self.goal, self.sp, self.v, self.vgoal, self.vmax, self.ff, self.act, self._ctrl,
            dt, JOINT_ACCEL,
        )  # fmt: skip


class SimGripper(_SimConnection, Gripper):
    """A simulated Hand-E: position-controlled fingers whose force is capped at the setting."""

    def __init__(self, cell: SimCell, name: str):
        self.name = name
        self._cell = cell
        m = cell.model
        prefix = f"{name}/"
        fingers = [prefix + "finger_left", prefix + "finger_right"]
        jids = _ids(m, mujoco.mjtObj.mjOBJ_JOINT, fingers)
        self._qadr = m.jnt_qposadr[jids]
        self._vadr = m.jnt_dofadr[jids]
        self._act = _ids(m, mujoco.mjtObj.mjOBJ_ACTUATOR, fingers)
        self._act0, self._act1 = int(self._act[0]), int(self._act[1])
        self._q0, self._q1 = int(self._qadr[0]), int(self._qadr[1])
        self._v0, self._v1 = int(self._vadr[0]), int(self._vadr[1])
        self.max_width = HANDE.stroke
        self.min_force, self.max_force = HANDE.grip_force_range
        self.max_speed = HANDE.max_speed
        self._connected = True
        self.target_width = self.max_width
        self.speed = self.max_speed
        self.force = self.min_force
        # What the pads press with, as a factor on the force setting (1: exactly it; a
        # real Hand-E's force is a current limit and differs). The state reports the setting.
        self.force_scale = 1.0
        self.setpoint_width = self.max_width
        self._squeeze = 0.0

    def move(self, width: float, speed: float, force: float) -> GripperCommandResult:
        if not self._connected:
            raise NotConnectedError(f"sim gripper {self.name!r} is disconnected")
        r = clip_gripper_command(self, width, speed, force)
        if r.reason.startswith("non-finite"):
            return r
        self.target_width, self.speed, self.force = r.width, r.speed, r.force
        f = min(r.force * self.force_scale, self.max_force)
        self._cell.model.actuator_forcerange[self._act] = [-f, f]
        # Closing squeezes with the force setting whatever the object's size: the servo aims
        # past the target, so its force saturates at the limit once the fingers are stopped.
        closing = r.width < self.width() - 1e-4
        self._squeeze = SQUEEZE_MARGIN * f / FINGER_KP if closing else 0.0
        return r

    def width(self) -> float:
        q = self._cell.data.qpos
        return float(q[self._q0] + q[self._q1])

    def read_state(self) -> GripperState:
        if not self._connected:
            raise NotConnectedError(f"sim gripper {self.name!r} is disconnected")
        d = self._cell.data
        w = self.width()
        speed = max(abs(float(d.qvel[self._v0])), abs(float(d.qvel[self._v1])))
        travelling = self.setpoint_width != self.target_width
        moving = travelling or speed > 2e-3
        # Stopped short of the goal while squeezing: the fingers are on an object.
        blocked = abs(w - self.target_width) > 1.5e-3
        return GripperState(
            t=float(d.time),
            width=w,
            target_width=self.target_width,
            force_limit=self.force,
            object_detected=bool(blocked and not moving),
            moving=bool(moving),
        )

    def hold_current(self) -> None:
        self.setpoint_width = self.target_width = self.width()
        self._squeeze = 0.0
        self._cell.data.ctrl[self._act] = self.setpoint_width / 2

    def _advance(self, dt: float) -> None:
        e = self.target_width - self.setpoint_width
        if e != 0.0:
            step = self.speed * dt
            if abs(e) <= step:
                self.setpoint_width = self.target_width
            else:
                self.setpoint_width += step if e > 0 else -step
        half = 0.5 * self.setpoint_width - self._squeeze
        ctrl = self._cell.data.ctrl
        ctrl[self._act0] = half
        ctrl[self._act1] = half


class SimCell:
    """The whole simulated cell: model, data, one SimArm and SimGripper per arm, ground truth.

    Deterministic given `config.seed` (the only randomness is the F/T sensor noise).
    """

    def __init__(self, config: CellConfig | None = None):
        self.config = config or CellConfig()
        self.model = build_model(self.config)
        self.data = mujoco.MjData(self.model)
        self._ids: dict[tuple[mujoco.mjtObj, str], int] = {}
        self.arms: dict[str, SimArm] = {a.name: SimArm(self, a.name) for a in self.config.arms}
        self.grippers: dict[str, SimGripper] = {
            a.name: SimGripper(self, a.name) for a in self.config.arms
        }
        self._hooks: list[StepHook] = []
        self._setpoints = _SetpointBlock(list(self.arms.values()), self.data)
        self.rng = np.random.default_rng(self.config.seed)
        self.reset()

    @property
    def t(self) -> float:
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        return float(self.model.opt.timestep)

    def reset(self, seed: int | None = None) -> None:
        """Back to the home keyframe; grippers open; F/T noise re-seeded."""
        key = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_KEY, "home")
        mujoco.mj_resetDataKeyframe(self.model, self.data, key)
        disarm_exclusions(self.model)  # a contact gate decides again from the new state
        for h in self._hooks:
            on_reset = getattr(h, "on_reset", None)
            if on_reset is not None:
                on_reset()
        mujoco.mj_forward(self.model, self.data)
        self.rng = np.random.default_rng(self.config.seed if seed is None else seed)
        for arm in self.arms.values():
            arm.hold_current()
        for g in self.grippers.values():
            g.move(g.max_width, g.max_speed, g.min_force)
            g.hold_current()

    def add_step_hook(self, hook: StepHook) -> None:
        """Call `hook(cell)` before every physics step (after the servos' setpoints); a hook
        with an `on_reset()` method is also told when the cell is reset."""
        self._hooks.append(hook)

    def set_weld_active(self, name: str, active: bool) -> None:
        eid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_EQUALITY, name)
        if eid < 0:
            raise ConfigError(f"the cell has no weld named {name!r}")
        self.data.eq_active[eid] = 1 if active else 0

    def step(self, n: int = 1) -> None:
        dt = self.timestep
        m, d = self.model, self.data
        advance_arms = self._setpoints.advance
        grippers = tuple(self.grippers.values())
        for _ in range(n):
            advance_arms(dt)
            for g in grippers:
                g._advance(dt)
            for h in self._hooks:
                h(self)
            mujoco.mj_step(m, d)

    def run_for(self, seconds: float) -> None:
        self.step(round(seconds / self.timestep))

    def noisy(self, wrench: F64) -> F64:
        sf, st = self.config.ft_noise_std
        if sf == 0 and st == 0:
            return wrench
        return wrench + self.rng.normal(0.0, 1.0, 6) * np.array([sf, sf, sf, st, st, st])

    # -- ground truth
    def body_pose(self, name: str) -> tuple[F64, F64]:
        """World position (3,) [m] and quaternion (4,) wxyz of body `name`."""
        b = self.data.body(name)
        return b.xpos.copy(), b.xquat.copy()

    def _id(self, kind: mujoco.mjtObj, name: str) -> int:
        """The model's id of object `name` (looked up once: by-name access costs microseconds
        each tick)."""
        key = (kind, name)
        i = self._ids.get(key)
        if i is None:
            i = mujoco.mj_name2id(self.model, kind, name)
            if i < 0:
                raise KeyError(f"the cell has no {kind.name[6:].lower()} named {name!r}")
            self._ids[key] = i
        return i

    def T_world_body(self, name: str) -> F64:
        i = self._id(mujoco.mjtObj.mjOBJ_BODY, name)
        return _transform(self.data.xmat[i], self.data.xpos[i])

    def T_world_site(self, name: str) -> F64:
        i = self._id(mujoco.mjtObj.mjOBJ_SITE, name)
        return _transform(self.data.site_xmat[i], self.data.site_xpos[i])

    def R_world_site(self, name: str) -> F64:
        """(3, 3) orientation of site `name` in the world (a copy)."""
        return self.data.site_xmat[self._id(mujoco.mjtObj.mjOBJ_SITE, name)].reshape(3, 3).copy()

    def site_quat(self, name: str) -> F64:
        return matrix_to_quat(self.data.site(name).xmat.reshape(3, 3))
