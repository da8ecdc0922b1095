"""The command guard between our goals and the FRI joint position command: every cycle it
moves the commanded position one bounded step toward the goal, so what reaches the robot
respects the joint position limits, the joint speed limits and (except where a limit
forces harder braking) an acceleration limit. A far goal becomes a smooth ramp, never a
jump; no goal means brake to a stop.

Invariants, for every cycle and every joint (tested with hypothesis):
    |q[k+1] - q[k]| <= v_max * dt
    lower <= q[k+1] <= upper, or, if the seed was outside, no farther out than q[k].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import F64
from unsnap.robots.base import ArmLimits


@dataclass(frozen=True)
class GuardLimits:
    """(n,) joint position bounds [rad], speed limits [rad/s], acceleration limits [rad/s^2]."""

    lower: F64
    upper: F64
    velocity: F64
    acceleration: F64

    def __post_init__(self) -> None:
        n = self.lower.shape
        for name in ("upper", "velocity", "acceleration"):
            if getattr(self, name).shape != n:
                raise ConfigError(f"shape {getattr(self, name).shape} != {n}", field=name)
        if not np.all(self.lower < self.upper):
            raise ConfigError("every lower limit must be below its upper limit", field="lower")
        if not (np.all(self.velocity > 0) and np.all(self.acceleration > 0)):
            raise ConfigError("speed and acceleration limits must be > 0", field="velocity")

    @classmethod
    def from_arm(
        cls,
        limits: ArmLimits,
        *,
        margin: float = 0.0,
        velocity_scale: float = 1.0,
        acceleration: float | ArrayLike = 6.0,
    ) -> GuardLimits:
        """Shrink an arm's limits by `margin` [rad] each side and scale its speeds."""
        acc = np.broadcast_to(np.asarray(acceleration, dtype=float), limits.lower.shape).copy()
        return cls(
            lower=limits.lower + margin,
            upper=limits.upper - margin,
            velocity=limits.velocity * velocity_scale,
            acceleration=acc,
        )

    def as_arm_limits(self, torque: F64 | None = None) -> ArmLimits:
        return ArmLimits(
            lower=self.lower.copy(),
            upper=self.upper.copy(),
            velocity=self.velocity.copy(),
            torque=np.zeros(0) if torque is None else torque,
        )


class JointCommandGuard:
    """One bounded step per FRI cycle of `dt` [s]. Call `reset(q)` with the robot's current
    commanded position whenever commanding (re)starts; then `step(goal)` every cycle."""

    def __init__(self, limits: GuardLimits, dt: float):
        if not dt > 0:
            raise ConfigError(f"dt must be > 0 s, got {dt}", field="dt")
        self.limits = limits
        self.dt = float(dt)
        n = limits.lower.shape[0]
        self.q = np.zeros(n)
        self.v = np.zeros(n)
        self.seeded = False

    def reset(self, q: ArrayLike) -> None:
        """Start from position `q` (n,) [rad] at rest."""
        self.q = np.array(q, dtype=float).reshape(-1)
        self.v = np.zeros_like(self.q)
        self.seeded = True

    def clip_goal(self, goal: ArrayLike) -> F64:
        """The goal clipped to the position limits (what the arm will head for)."""
        return np.clip(np.asarray(goal, dtype=float), self.limits.lower, self.limits.upper)

    def step(self, goal: ArrayLike | None) -> F64:
        """Advance one cycle toward `goal` (n,) [rad], or brake to a stop when None.
        Returns the next joint position command (n,) [rad]."""
        if not self.seeded:
            raise RuntimeError("JointCommandGuard.step before reset(q)")
        lim, dt, q, v0 = self.limits, self.dt, self.q, self.v
        a, vmax = lim.acceleration, lim.velocity
        adt = a * dt
        if goal is None:
            v = np.clip(0.0, v0 - adt, v0 + adt)
        else:
            e = np.clip(np.asarray(goal, dtype=float), lim.lower, lim.upper) - q
            ae = np.abs(e)
            # fastest speed from which we can still stop at the goal, and no overshoot
            speed = np.minimum(np.minimum(vmax, self._stop_speed(ae)), ae / dt)
            v = np.clip(np.copysign(speed, e), v0 - adt, v0 + adt)
        # stay able to stop before each position limit, and within the speed limits
        v_hi = np.minimum(vmax, self._stop_speed(np.maximum(lim.upper - q, 0.0)))
        v_lo = np.minimum(vmax, self._stop_speed(np.maximum(q - lim.lower, 0.0)))
        v = np.clip(v, -v_lo, v_hi)
        q_new = q + v * dt
        # inside stays inside; a seed outside may only come back in
        q_new = np.clip(q_new, np.minimum(lim.lower, q), np.maximum(lim.upper, q))
        self.v = (q_new - q) / dt
        self.q = q_new
        return q_new.copy()

    def _stop_speed(self, distance: F64) -> F64:
        """Largest speed [rad/s] from which steps that shrink by a*dt each cycle come to rest
        within `distance` [rad]: n cycles cover a dt^2 n (n + 1) / 2 at speed a dt n. (The
        continuous sqrt(2 a d) overshoots by up to one step.)"""
        adt = self.limits.acceleration * self.dt
        return adt * (np.sqrt(0.25 + 2.0 * distance / (adt * self.dt)) - 0.5)

    def would_rate_limit(self, goal: ArrayLike) -> bool:
        """True when `goal` is farther than one cycle at the speed limits."""
        return bool(np.any(np.abs(self.clip_goal(goal) - self.q) > self.limits.velocity * self.dt))
