"""One arm's controller: mode reference (POSITION / HYBRID / LOCKED), safety, IK.

Per tick (`tick`), with the operator target T_world_target (4, 4) or None, the measured
`ArmState` and the compensated external wrench (world frame, about the gripper mount, as
`ToolLoadCompensation.external_wrench_world` gives it):

1. Reject a non-finite or stale robot state: hold the last joint command.
2. Accept or refuse the target (non-finite, not rigid, stale -> hold where the command
   can stop; a NaN wrench likewise holds).
3. Mode reference: x_hat, x_hat (+) admittance(F at the TCP), or the locked pose; a mode
   switch is faded in (bumpless).
4. Safety: wrench guard at the mount, then Cartesian speed/acceleration limits.
5. IK from the last joint command; if the IK cannot reach the command (a limit), the
   command is held within `windup_*` of what is reached, and a persistent shortfall at a
   joint limit or singularity raises "range of motion exceeded".

Output: `ArmCommand` with the joint position command and the status flags the monitors
read. The IK integrates its own joint command (the servo tracks it), so nothing here
depends on which backend runs the arm.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.admittance import AdmittanceConfig, AdmittanceFilter, apply_correction
from unsnap.control.config_source import with_source
from unsnap.control.defaults import default_admittance
from unsnap.control.fast_so3 import exp_rotvec, rotvec_between
from unsnap.control.ik import DifferentialIK, IKConfig
from unsnap.control.impedance_tuner import ImpedanceTuner, TunerConfig, TunerOutput
from unsnap.control.input_check import finite_vector
from unsnap.control.kinematics import ArmKinematics
from unsnap.control.modes import ArmMode, BumplessBlend
from unsnap.control.range_of_motion import RangeOfMotionConfig, RangeOfMotionMonitor
from unsnap.control.safety import SafetyConfig, SafetyLayer
from unsnap.control.watchdog import Watchdog
from unsnap.control.wrench_guard import GuardLevel
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import F64
from unsnap.robots.base import ArmState


@dataclass(frozen=True)
class ArmControllerConfig:
    """Everything one arm's controller needs.

    blend_time [s]: fade of a mode switch. windup_position [m] / windup_orientation [rad]:
    how far the command may run ahead of the pose the IK reaches. posture: (7,) null-space
    posture [rad], or None for the joints at `reset`. tuner: the impedance tuner of a
    pulling arm (`tune_pull`), or None (the admittance's fixed gains).
    """

    admittance: AdmittanceConfig = field(default_factory=default_admittance)
    ik: IKConfig = field(default_factory=IKConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    range_of_motion: RangeOfMotionConfig = field(default_factory=RangeOfMotionConfig)
    blend_time: float = 0.3
    windup_position: float = 2e-3
    windup_orientation: float = math.radians(1.5)
    posture: tuple[float, ...] | None = None
    tuner: TunerConfig | None = None

    def __post_init__(self) -> None:
        check_range(self.blend_time, field="blend_time", low=0.0, high=10.0, unit="s")
        check_range(
            self.windup_position,
            field="windup_position",
            low=0.0,
            low_inclusive=False,
            high=0.1,
            unit="m",
        )
        check_range(
            self.windup_orientation,
            field="windup_orientation",
            low=0.0,
            low_inclusive=False,
            high=1.0,
            unit="rad",
        )
        if self.posture is not None and len(self.posture) != 7:
            raise ConfigError(f"needs 7 joint angles, got {len(self.posture)}", field="posture")

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], *, source: str | None = None
    ) -> ArmControllerConfig:
        """From a mapping (a YAML section) with optional sections `admittance`, `ik`,
        `safety`, `range_of_motion` and the scalar fields; errors name source and field."""
        allowed = {f.name for f in fields(cls)}
        unknown = set(data) - allowed
        if unknown:
            raise ConfigError(
                f"unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}",
                source=source,
                field="controller",
            )
        kw: dict[str, Any] = dict(data)
        try:
            if "admittance" in kw:
                kw["admittance"] = AdmittanceConfig.from_dict(kw["admittance"], source=source)
            if "safety" in kw:
                kw["safety"] = SafetyConfig.from_dict(kw["safety"], source=source)
            if "ik" in kw:
                kw["ik"] = IKConfig(**kw["ik"])
            if "range_of_motion" in kw:
                kw["range_of_motion"] = RangeOfMotionConfig(**kw["range_of_motion"])
            if kw.get("tuner") is not None and not isinstance(kw["tuner"], TunerConfig):
                kw["tuner"] = TunerConfig(**kw["tuner"])
            if kw.get("posture") is not None:
                kw["posture"] = tuple(float(v) for v in kw["posture"])
            return cls(**kw)
        except ConfigError as e:
            raise with_source(e, source) from None
        except TypeError as e:
            raise ConfigError(str(e), source=source, field="controller") from None


@dataclass(slots=True)
class ArmStatus:
    """Flags and numbers of one tick, for the monitors, the HUD and the recorder."""

    mode: ArmMode = ArmMode.POSITION
    holding: bool = False  # the operator target is not being followed this tick
    target_stale: bool = False
    target_rejected: bool = False
    state_rejected: bool = False  # non-finite or stale robot state: joint command held
    wrench_rejected: bool = False
    speed_limited: bool = False
    accel_limited: bool = False
    guard_level: GuardLevel = GuardLevel.OK
    mount_overloaded: bool = False  # at or over the mount limit (the failure)
    force_ratio: float = 0.0  # |F| / force limit at the mount
    torque_ratio: float = 0.0
    joint_limited: bool = False
    damped: bool = False
    range_of_motion_exceeded: bool = False
    ik_position_error: float = 0.0  # [m] IK shortfall to the command after the step
    ik_orientation_error: float = 0.0  # [rad]


@dataclass(slots=True)
class ArmCommand:
    """q: (7,) joint position command [rad]; T_world_cmd (4, 4): the safe TCP command the
    IK tracked; T_world_ref (4, 4): the mode's reference before safety; correction (6,):
    the admittance correction [m, rad]; tuning: the impedance tuner's output of this tick
    (gains, task frame, force budget), None when no tuner is running."""

    q: F64
    T_world_cmd: F64
    T_world_ref: F64
    correction: F64
    status: ArmStatus
    tuning: TunerOutput | None = None


class ArmController:
    """Controller of one arm, stepped every `dt` [s]. Call `reset(state)` before ticking."""

    def __init__(
        self,
        kinematics: ArmKinematics,
        config: ArmControllerConfig | None = None,
        *,
        dt: float = 0.001,
        name: str = "",
    ):
        self.name = name
        self.config = config or ArmControllerConfig()
        c = self.config
        self.dt = check_range(dt, field="dt", low=0.0, low_inclusive=False, high=0.1, unit="s")
        self.kin = kinematics
        self.ik = DifferentialIK(kinematics, c.ik)
        self.admittance = AdmittanceFilter(c.admittance, dt)
        self.tuner = ImpedanceTuner(c.tuner, c.admittance, dt) if c.tuner is not None else None
        self.safety = SafetyLayer(c.safety, dt)
        self.blend = BumplessBlend(c.blend_time)
        self.rom = RangeOfMotionMonitor(c.range_of_motion)
        self.state_watchdog = Watchdog(c.safety.state_timeout, name="state")
        m = kinematics.model
        tcp, ft = kinematics._tcp, kinematics._ft
        # Mount -> TCP offset in the gripper frame (both sites sit on the gripper body).
        self._r_ft_tcp = m.site_pos[tcp] - m.site_pos[ft]
        self.mode = ArmMode.POSITION
        self._pending: ArmMode | None = None
        self.q_cmd = np.zeros(kinematics.n)
        self._posture: F64 | None = None
        self._T_ref = np.eye(4)
        self._T_lock = np.eye(4)
        self._T_hat_hold = np.eye(4)
        self._holding = False
        self._state_t = -math.inf
        self._state_t_seen = -math.inf
        self._ready = False
        self.last: ArmCommand | None = None

    # ------------------------------------------------------------------ set-up

    def reset(self, state: ArmState) -> None:
        """Synchronise with the arm: command = measured joints, reference = their TCP pose,
        admittance at rest, mode unchanged (applied without a blend)."""
        q = np.asarray(state.q, dtype=float)
        if not finite_vector(q, self.kin.n):
            raise ConfigError("cannot reset on a non-finite joint state", field="state.q")
        self.q_cmd = q.copy()
        T = self.kin.fk(q)
        self.safety.reset(T)
        self.admittance.reset()
        self.rom.reset()
        self._posture = q.copy() if self.config.posture is None else np.array(self.config.posture)
        self._T_ref = T.copy()
        self._T_lock = T.copy()
        self._T_hat_hold = T.copy()
        self._holding = False
        self._state_t = state.t
        self._state_t_seen = state.t
        if self._pending is not None:
            self.mode, self._pending = self._pending, None
        self._ready = True

    def set_mode(self, mode: ArmMode | str) -> None:
        """Switch mode at the next tick (bumpless). LOCKED holds the reference of that tick."""
        try:
            m = ArmMode(mode)
        except ValueError:
            allowed = ", ".join(x.value for x in ArmMode)
            raise ConfigError(f"{mode!r} is not one of {allowed}", field="mode") from None
        if m is not self.mode:
            self._pending = m

    def tune_pull(self, *, direction: ArrayLike, release_force: float, mount_rating: float) -> None:
        """Start the impedance tuner for a pull along `direction` (3,) (world, the release
        direction) against the predicted `release_force` [N] (nan: unknown) with a mount
        rated `mount_rating` [N]: the admittance's translational axes run in the release
        frame from the base gains on (`control.impedance_tuner`)."""
        if self.tuner is None:
            raise ConfigError("this controller has no tuner (config.tuner is None)", field="tuner")
        self.tuner.start(
            direction=direction, release_force=release_force, mount_rating=mount_rating
        )
        self.admittance.set_frame(self.tuner.frame)
        g = self.tuner.gains
        self.admittance.set_gains(g.mass, g.damping, g.stiffness)

    @property
    def T_world_cmd(self) -> F64:
        return self.safety.T_world_cmd

    # ------------------------------------------------------------------ the tick

    def tick(
        self,
        t: float,
        T_world_target: ArrayLike | None,
        state: ArmState,
        wrench_world: ArrayLike | None,
        *,
        target_time: float | None = None,
    ) -> ArmCommand:
        """One control cycle at time t [s]. `target_time` [s] is when the target was
        produced (None: now); `wrench_world` (6,) [N, N m] None means no sensor (HYBRID
        then behaves like POSITION and the guard is off)."""
        if not self._ready:
            raise ConfigError("call reset(state) before the first tick", field="state")
        st = ArmStatus(mode=self.mode)

        # 1. robot state
        if not (finite_vector(state.q, self.kin.n) and math.isfinite(state.t)):
            st.state_rejected = True
            return self._held(st)
        if state.t != self._state_t_seen:
            self._state_t_seen = state.t
            self._state_t = t
        if not self.state_watchdog.fresh(t, self._state_t):
            st.state_rejected = True
            return self._held(st)

        # 2. inputs
        wrench: F64 | None = None
        if wrench_world is not None:
            if finite_vector(wrench_world, 6):
                wrench = np.asarray(wrench_world, dtype=float)
            else:
                st.wrench_rejected = True
        safety = self.safety
        accepted = safety.accept_target(
            t, T_world_target, t if target_time is None else target_time
        )
        st.target_rejected = safety.status.target_rejected
        st.target_stale = safety.status.target_stale
        hold = not accepted or st.wrench_rejected
        if hold != self._holding:
            if hold:
                self._T_hat_hold = self._hold_target()
            # The target changes meaning (operator <-> hold): no velocity estimate across.
            safety.limiter.forget_target_motion()
        self._holding = hold
        st.holding = hold and self.mode is not ArmMode.LOCKED
        T_hat = self._T_hat_hold if hold else np.asarray(T_world_target, dtype=float)

        # 3. mode reference
        if self._pending is not None:
            self._switch(self._pending, T_hat, t)
            st.mode = self.mode
        tuning: TunerOutput | None = None
        if self.mode is ArmMode.HYBRID:
            if wrench is not None:
                w_tcp = self._wrench_at_tcp(wrench)
                tuner = self.tuner
                if tuner is not None and tuner.active:
                    tuning = self._retune(tuner, w_tcp)
                x = self.admittance.step(w_tcp)
            else:
                x = self.admittance.x
            T_raw = apply_correction(T_hat, x)
        elif self.mode is ArmMode.LOCKED:
            T_raw = self._T_lock
        else:
            T_raw = T_hat
        T_ref = self.blend.apply(T_raw, t)
        self._T_ref = T_ref

        # 4. safety
        T_cmd = safety.command(T_ref, wrench if not st.wrench_rejected else wrench_world)
        ss = safety.status
        st.speed_limited = ss.speed_limited
        st.accel_limited = ss.accel_limited
        if ss.guard is not None:
            st.guard_level = ss.guard.level
            st.force_ratio = ss.guard.force_ratio
            st.torque_ratio = ss.guard.torque_ratio
            st.mount_overloaded = ss.guard.level is GuardLevel.OVERLOAD

        # 5. IK
        r = self.ik.step(self.q_cmd, T_cmd, self.dt, self._posture)
        st.joint_limited = r.joint_limited
        st.damped = r.damped
        if r.limited:
            ep, er = self._shortfall(r.q, T_cmd)
        else:
            ep = er = 0.0
        st.ik_position_error, st.ik_orientation_error = ep, er
        st.range_of_motion_exceeded = self.rom.update(r.joint_limited or r.damped, ep, er)
        self.q_cmd = r.q
        out = ArmCommand(
            q=r.q.copy(),
            T_world_cmd=T_cmd,
            T_world_ref=T_ref,
            correction=self.admittance.x if self.mode is ArmMode.HYBRID else np.zeros(6),
            status=st,
            tuning=tuning,
        )
        self.last = out
        return out

    # ------------------------------------------------------------------ pieces

    def _held(self, st: ArmStatus) -> ArmCommand:
        """Nothing moves: the last joint command again."""
        T = self.safety.T_world_cmd
        return ArmCommand(self.q_cmd.copy(), T, self._T_ref.copy(), self.admittance.x, st)

    def _hold_target(self) -> F64:
        """The operator target that brings the command to rest where it can stop."""
        T_stop = self.safety.hold_pose()
        if self.mode is not ArmMode.HYBRID:
            return T_stop
        x = self.admittance.x
        T = T_stop.copy()
        T[:3, 3] -= x[:3]
        T[:3, :3] = exp_rotvec(-float(x[3]), -float(x[4]), -float(x[5])).dot(T_stop[:3, :3])
        return T

    def _retune(self, tuner: ImpedanceTuner, w_tcp: F64) -> TunerOutput:
        """The tuner's gains for this step, given to the filter when they changed."""
        before = tuner.gains
        xt, vt = self.admittance.state_task
        out = tuner.update(w_tcp[:3], self.safety.T_world_cmd[:3, 3], xt, vt)
        if out.gains is not before:
            g = out.gains
            self.admittance.set_gains(g.mass, g.damping, g.stiffness)
        return out

    def _switch(self, mode: ArmMode, T_hat: F64, t: float) -> None:
        self._pending = None
        if self.mode is ArmMode.HYBRID and mode is not ArmMode.HYBRID and self.tuner is not None:
            self.tuner.stop()
        if mode is ArmMode.HYBRID:
            self.admittance.reset()
            T_new = T_hat
        elif mode is ArmMode.LOCKED:
            self._T_lock = self._T_ref.copy()
            T_new = self._T_lock
        else:
            T_new = T_hat
        self.blend.start(self._T_ref, T_new, t)
        self.mode = mode
        self.safety.limiter.forget_target_motion()

    def _wrench_at_tcp(self, w: F64) -> F64:
        """Move the torque's reference point from the mount to the TCP (world frame)."""
        rx, ry, rz = self.safety.limiter.rotate(self._r_ft_tcp).tolist()  # mount -> TCP
        fx, fy, fz, tx, ty, tz = w.tolist()
        # tau_tcp = tau_mount + (p_mount - p_tcp) x f = tau_mount - r x f
        return np.array(
            (
                fx,
                fy,
                fz,
                tx - (ry * fz - rz * fy),
                ty - (rz * fx - rx * fz),
                tz - (rx * fy - ry * fx),
            )
        )

    def _shortfall(self, q: F64, T_cmd: F64) -> tuple[float, float]:
        """IK error to the command after the step [m], [rad]; pulls the command back within
        the windup bounds of the reached pose when it ran ahead."""
        kin = self.kin
        kin.update(q)
        p = kin.data.site_xpos[kin._tcp]
        R = kin.data.site_xmat[kin._tcp].reshape(3, 3)
        dp = T_cmd[:3, 3] - p
        dr = rotvec_between(T_cmd[:3, :3], R)
        ep = float(math.sqrt(float(dp @ dp)))
        er = math.sqrt(dr[0] ** 2 + dr[1] ** 2 + dr[2] ** 2)
        c = self.config
        if ep > c.windup_position or er > c.windup_orientation:
            lim = self.safety.limiter
            sp = min(1.0, c.windup_position / ep) if ep > 0 else 1.0
            sr = min(1.0, c.windup_orientation / er) if er > 0 else 1.0
            lim.p = p + sp * dp
            lim.R = exp_rotvec(sr * dr[0], sr * dr[1], sr * dr[2]).dot(R)
            lim.v = (0.0, 0.0, 0.0)
            lim.w = (0.0, 0.0, 0.0)
            lim.forget_target_motion()
        return ep, er
