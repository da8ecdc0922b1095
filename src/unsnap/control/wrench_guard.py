"""Wrench limit at the gripper mount, acting before the limit is reached (no MuJoCo).

Exceeding the mount limit is the paper's "gripper mount broken" failure. The guard grades
the measured external wrench (world frame, about the mount) against the limit, for force
and torque separately, and says what to do with the next command:

- OK     below `block_fraction` of the limit: nothing.
- BLOCK  from `block_fraction`: no further command motion into the load (the component of
         the commanded displacement against the external force / torque is removed, and the
         command's velocity that way is stopped at once).
- RETREAT from `retreat_fraction`: as BLOCK, and the command backs away along the load at
         `retreat_speed` / `retreat_angular_speed` (yielding to it) until it falls under.
         With `action = STOP` the command instead holds still in every direction.
- OVERLOAD at or over the limit: reported (the failure); the RETREAT/STOP action continues.

`action = MONITOR` only grades (the POSITION-mode demonstration of why HYBRID is needed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum, StrEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.compiled import as_c64, compiled
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import F64


class GuardLevel(IntEnum):
    OK = 0
    BLOCK = 1
    RETREAT = 2
    OVERLOAD = 3


class GuardAction(StrEnum):
    RETREAT = "retreat"
    STOP = "stop"
    MONITOR = "monitor"


@dataclass(frozen=True)
class WrenchGuardConfig:
    """force_limit [N] and torque_limit [N m] at the mount; block_fraction <
    retreat_fraction < 1 of them; retreat_speed [m/s], retreat_angular_speed [rad/s]."""

    force_limit: float = 100.0
    torque_limit: float = 10.0
    block_fraction: float = 0.6
    retreat_fraction: float = 0.8
    retreat_speed: float = 0.02
    retreat_angular_speed: float = 0.1
    action: GuardAction = GuardAction.RETREAT

    def __post_init__(self) -> None:
        check_range(self.force_limit, field="force_limit", low=0.0, low_inclusive=False, unit="N")
        check_range(
            self.torque_limit, field="torque_limit", low=0.0, low_inclusive=False, unit="N m"
        )
        check_range(
            self.block_fraction,
            field="block_fraction",
            low=0.0,
            low_inclusive=False,
            high=1.0,
            high_inclusive=False,
        )
        check_range(
            self.retreat_fraction,
            field="retreat_fraction",
            low=self.block_fraction,
            high=1.0,
            high_inclusive=False,
        )
        check_range(self.retreat_speed, field="retreat_speed", low=0.0, high=1.0, unit="m/s")
        check_range(
            self.retreat_angular_speed,
            field="retreat_angular_speed",
            low=0.0,
            high=5.0,
            unit="rad/s",
        )
        try:
            object.__setattr__(self, "action", GuardAction(self.action))
        except ValueError:
            allowed = ", ".join(a.value for a in GuardAction)
            raise ConfigError(f"{self.action!r} is not one of {allowed}", field="action") from None


class GuardState(NamedTuple):
    """The grading of one wrench: overall `level` (the worse of force and torque), each
    part's ratio to its limit, and the unit directions of the external force and torque
    (zero vectors where the part is zero). A named tuple: immutable, and made every tick
    at a fraction of a frozen dataclass's cost."""

    level: GuardLevel
    force_level: GuardLevel
    torque_level: GuardLevel
    force_ratio: float
    torque_ratio: float
    force_dir: tuple[float, float, float]
    torque_dir: tuple[float, float, float]


_LEVELS = tuple(GuardLevel)  # by value: _LEVELS[i] is GuardLevel(i)


@compiled
def _grade(ratio: float, block: float, retreat: float) -> int:
    if ratio >= 1.0:
        return 3  # OVERLOAD
    if ratio >= retreat:
        return 2  # RETREAT
    if ratio >= block:
        return 1  # BLOCK
    return 0


@compiled
def _assess(
    w: F64, numbers: tuple[float, float, float, float]
) -> tuple[
    int, int, float, float, float, float, tuple[float, float, float], tuple[float, float, float]
]:
    """`WrenchGuard.assess`'s numbers for w (6,): the force and torque levels, |F| and
    |tau|, their ratios to the limits, and their unit directions. numbers: force limit,
    torque limit, block fraction, retreat fraction."""
    force_limit, torque_limit, block, retreat = numbers
    fx, fy, fz, tx, ty, tz = w[0], w[1], w[2], w[3], w[4], w[5]
    fn = math.sqrt(fx * fx + fy * fy + fz * fz)
    tn = math.sqrt(tx * tx + ty * ty + tz * tz)
    fr, tr = fn / force_limit, tn / torque_limit
    fd = (fx / fn, fy / fn, fz / fn) if fn > 0 else (0.0, 0.0, 0.0)
    td = (tx / tn, ty / tn, tz / tn) if tn > 0 else (0.0, 0.0, 0.0)
    return _grade(fr, block, retreat), _grade(tr, block, retreat), fn, tn, fr, tr, fd, td


class WrenchGuard:
    """Grades wrenches and constrains command displacements accordingly (the grading is
    compiled, `_assess`, and compiled or loaded from numba's cache here)."""

    def __init__(self, config: WrenchGuardConfig | None = None):
        self.config = config or WrenchGuardConfig()
        c = self.config
        self._numbers = (
            float(c.force_limit),
            float(c.torque_limit),
            float(c.block_fraction),
            float(c.retreat_fraction),
        )
        self.peak_force = 0.0
        self.peak_torque = 0.0
        _assess(np.zeros(6), self._numbers)

    def assess(self, wrench_world: ArrayLike) -> GuardState:
        """Grade the external wrench (6,) [N, N m] at the mount (world frame)."""
        w = as_c64(wrench_world)
        if w.shape != (6,):
            raise ValueError(f"wrench_world must be (6,), got {w.shape}")
        fl, tl, fn, tn, fr, tr, fd, td = _assess(w, self._numbers)
        self.peak_force = max(self.peak_force, fn)
        self.peak_torque = max(self.peak_torque, tn)
        return GuardState(_LEVELS[fl if fl >= tl else tl], _LEVELS[fl], _LEVELS[tl], fr, tr, fd, td)

    def constrain(
        self, linear: ArrayLike, angular: ArrayLike, state: GuardState, dt: float
    ) -> tuple[F64, F64]:
        """The commanded displacement this step (linear (3,) [m], angular (3,) [rad], world)
        after the guard's action: components against the load removed (BLOCK and above),
        plus a retreat along it (RETREAT and above), or all zero (STOP action)."""
        c = self.config
        lin = np.asarray(linear, dtype=float)
        ang = np.asarray(angular, dtype=float)
        if c.action is GuardAction.MONITOR or state.level is GuardLevel.OK:
            return lin, ang
        if c.action is GuardAction.STOP and state.level >= GuardLevel.RETREAT:
            return np.zeros(3), np.zeros(3)
        lin = _constrain_part(lin, state.force_level, state.force_dir, c.retreat_speed * dt)
        ang = _constrain_part(
            ang, state.torque_level, state.torque_dir, c.retreat_angular_speed * dt
        )
        return lin, ang


def _constrain_part(
    d: F64, level: GuardLevel, direction: tuple[float, float, float], retreat: float
) -> F64:
    if level < GuardLevel.BLOCK:
        return d
    n = np.array(direction)
    along = float(d @ n)
    if along < 0.0:  # moving into the load
        d = d - along * n
    if level >= GuardLevel.RETREAT:
        d = d + max(0.0, retreat - max(along, 0.0)) * n
    return d
