"""The safety layer between the controller's reference and the IK, the same on the
simulator and on hardware (it imports neither MuJoCo nor a driver).

Per tick, in order:
1. `accept_target(now, T, stamp)`: a target that is missing, non-finite, not a rigid
   transform, or older than `target_timeout` is refused; the caller then holds.
2. `command(T_world_ref, wrench_mount_world)`: the wrench guard grades the mount wrench and
   constrains the step from the current command toward the reference (no motion into an
   excessive load; retreat or stop before the limit), then the Cartesian limiter bounds
   the speed and acceleration of the result. Returns the pose command for the IK.

`hold_pose()` is where the command can stop without exceeding the acceleration limit: the
reference to give while the input is stale.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.cartesian_limiter import CartesianLimiter, CartesianLimits
from unsnap.control.config_source import with_source
from unsnap.control.fast_so3 import exp_rotvec, rotvec_between
from unsnap.control.input_check import finite_vector, valid_transform, warm_input_check
from unsnap.control.watchdog import Watchdog
from unsnap.control.wrench_guard import GuardLevel, GuardState, WrenchGuard, WrenchGuardConfig
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import F64


@dataclass(frozen=True)
class SafetyConfig:
    """limits: Cartesian speed/acceleration of the command; wrench: the mount guard;
    target_timeout [s]: an operator target older than this is stale (hold); state_timeout
    [s]: a robot state whose time stops advancing for this long is stale (hold)."""

    limits: CartesianLimits = field(default_factory=CartesianLimits)
    wrench: WrenchGuardConfig = field(default_factory=WrenchGuardConfig)
    target_timeout: float = 0.15
    state_timeout: float = 0.02

    def __post_init__(self) -> None:
        check_range(
            self.target_timeout,
            field="target_timeout",
            low=0.0,
            low_inclusive=False,
            high=10.0,
            unit="s",
        )
        check_range(
            self.state_timeout,
            field="state_timeout",
            low=0.0,
            low_inclusive=False,
            high=10.0,
            unit="s",
        )

    @classmethod
    def from_dict(cls, data: dict[str, Any], *, source: str | None = None) -> SafetyConfig:
        """From a mapping with optional sections `limits`, `wrench` and the timeouts."""
        try:
            kw = dict(data)
            if "limits" in kw:
                kw["limits"] = CartesianLimits(**kw["limits"])
            if "wrench" in kw:
                kw["wrench"] = WrenchGuardConfig(**kw["wrench"])
            return cls(**kw)
        except ConfigError as e:
            raise with_source(e, source) from None
        except TypeError as e:
            raise ConfigError(str(e), source=source, field="safety") from None


@dataclass(slots=True)
class SafetyStatus:
    """What the layer did this tick."""

    target_rejected: bool = False  # non-finite or not a rigid transform
    target_stale: bool = False  # missing or older than the timeout
    wrench_rejected: bool = False  # non-finite wrench: guard blind, command held
    speed_limited: bool = False
    accel_limited: bool = False
    guard: GuardState | None = None

    @property
    def guard_level(self) -> GuardLevel:
        return GuardLevel.OK if self.guard is None else self.guard.level


class SafetyLayer:
    """Target acceptance, the mount wrench guard and the Cartesian limiter of one arm."""

    def __init__(self, config: SafetyConfig | None = None, dt: float = 0.001):
        self.config = config or SafetyConfig()
        self.dt = dt
        self.limiter = CartesianLimiter(self.config.limits, dt)
        self.guard = WrenchGuard(self.config.wrench)
        self.target_watchdog = Watchdog(self.config.target_timeout, name="target")
        self.status = SafetyStatus()
        self._guarding = False
        self._blind_hold: F64 | None = None
        warm_input_check()

    def reset(self, T_world_cmd: ArrayLike) -> None:
        """Start commanding from pose T (4, 4) at rest."""
        self.limiter.reset(T_world_cmd)
        self.status = SafetyStatus()
        self._guarding = False
        self._blind_hold = None

    @property
    def T_world_cmd(self) -> F64:
        return self.limiter.T_world_cmd

    def hold_pose(self) -> F64:
        return self.limiter.stopping_pose()

    def accept_target(
        self, now: float, T_world_target: ArrayLike | None, stamp: float | None
    ) -> bool:
        """True when the target may be followed; else the flags say why."""
        st = self.status
        st.target_rejected = T_world_target is not None and not valid_transform(T_world_target)
        fresh = self.target_watchdog.fresh(now, stamp) if T_world_target is not None else False
        st.target_stale = not fresh
        return fresh and not st.target_rejected

    def command(self, T_world_ref: ArrayLike, wrench_mount_world: ArrayLike | None) -> F64:
        """The next pose command (4, 4) toward T_world_ref (4, 4), given the external wrench
        at the mount (6,) [N, N m] in the world frame (None: no sensor, no guard)."""
        st = self.status
        lim = self.limiter
        T = np.asarray(T_world_ref, dtype=float)
        guard = None
        guarding = False
        if wrench_mount_world is not None:
            if not finite_vector(wrench_mount_world, 6):
                # Blind: stop where the command can, and stay; never act on garbage.
                if self._blind_hold is None:
                    self._blind_hold = lim.stopping_pose()
                    lim.forget_target_motion()
                st.wrench_rejected = True
                T = self._blind_hold
            else:
                if self._blind_hold is not None:
                    self._blind_hold = None
                    lim.forget_target_motion()
                st.wrench_rejected = False
                guard = self.guard.assess(wrench_mount_world)
                if guard.level >= GuardLevel.BLOCK and self.config.wrench.action.value != "monitor":
                    guarding = True
                    T = self._constrain(T, guard)
        if guarding != self._guarding:
            # The target's meaning changed (operator <-> guard): no velocity estimate across.
            lim.forget_target_motion()
            self._guarding = guarding
        st.guard = guard
        out = lim.step(T)
        st.speed_limited = lim.speed_limited
        st.accel_limited = lim.accel_limited
        return out

    def _constrain(self, T: F64, guard: GuardState) -> F64:
        lim = self.limiter
        d_lin = T[:3, 3] - lim.p
        d_ang = np.array(rotvec_between(T[:3, :3], lim.R))
        stop_all = self.config.wrench.action.value == "stop" and guard.level >= GuardLevel.RETREAT
        if stop_all:
            lim.v = (0.0, 0.0, 0.0)
            lim.w = (0.0, 0.0, 0.0)
        else:
            lim.stop_along(
                guard.force_dir if guard.force_level >= GuardLevel.BLOCK else None,
                guard.torque_dir if guard.torque_level >= GuardLevel.BLOCK else None,
            )
        d_lin, d_ang = self.guard.constrain(d_lin, d_ang, guard, self.dt)
        out = np.eye(4)
        out[:3, 3] = lim.p + d_lin
        out[:3, :3] = exp_rotvec(*(float(c) for c in d_ang)).dot(lim.R)
        return out
