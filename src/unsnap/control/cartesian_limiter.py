"""Cartesian speed and acceleration limits on a pose command (no MuJoCo, no hardware).

The limiter owns the commanded pose and its velocity (linear [m/s], angular [rad/s], world
frame) and moves them toward each new target under |v| <= v_max and |dv/dt| <= a_max, for
translation and rotation separately. A target that moves within the limits is followed
exactly (the step that lands on it is taken whenever it is allowed); a far or fast one
(a hand jump) is approached along the braking curve v = a dt (sqrt(1/4 + 2 d / (a dt^2))
- 1/2), the fastest speed from which the discrete-time command can still stop at distance d,
plus the target's own velocity, so the command arrives without overshoot and tracks a
moving target without lag.

Braking on request (`stop_along`, used by the wrench guard) is allowed to exceed the
acceleration limit: a stop is always the safe direction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.fast_so3 import exp_rotvec, rotvec_between
from unsnap.errors import check_range
from unsnap.geometry.se3 import F64


@dataclass(frozen=True)
class CartesianLimits:
    """linear_speed [m/s], linear_acceleration [m/s^2], angular_speed [rad/s],
    angular_acceleration [rad/s^2] of the TCP command; all > 0."""

    linear_speed: float = 0.25
    linear_acceleration: float = 2.0
    angular_speed: float = 1.0
    angular_acceleration: float = 8.0

    def __post_init__(self) -> None:
        for name, unit, high in (
            ("linear_speed", "m/s", 5.0),
            ("linear_acceleration", "m/s^2", 100.0),
            ("angular_speed", "rad/s", 20.0),
            ("angular_acceleration", "rad/s^2", 500.0),
        ):
            check_range(
                getattr(self, name), field=name, low=0.0, low_inclusive=False, high=high, unit=unit
            )


_EYE4 = np.eye(4)  # copied, never written: a fresh 4x4 costs less this way than np.eye


def braking_speed(distance: float, accel: float, dt: float) -> float:
    """The fastest speed [m/s or rad/s] from which steps of dt, decelerating by accel dt
    each (v, v - a dt, ... while positive), cover at most `distance` before stopping.

    With v = n a dt + delta (0 <= delta < a dt) the distance is
    dt (n + 1) (n a dt / 2 + delta): take the largest whole n that fits, then the delta
    that uses the rest.
    """
    adt = accel * dt
    n = math.floor(math.sqrt(0.25 + 2.0 * distance / (adt * dt)) - 0.5)
    rest = distance - adt * dt * n * (n + 1) / 2.0
    return n * adt + max(rest, 0.0) / ((n + 1) * dt)


def _channel(
    e: tuple[float, float, float],
    v: tuple[float, float, float],
    vt: tuple[float, float, float],
    vmax: float,
    amax: float,
    dt: float,
) -> tuple[tuple[float, float, float], bool, bool]:
    """One 3-vector channel: error e (target - command), velocity v, target velocity vt.
    Returns (new velocity, speed limited, accel limited)."""
    ex, ey, ez = e
    vx, vy, vz = v
    inv = 1.0 / dt
    lx, ly, lz = ex * inv, ey * inv, ez * inv
    dvx, dvy, dvz = lx - vx, ly - vy, lz - vz
    adt = amax * dt
    tx, ty, tz = vt
    rx, ry, rz = lx - tx, ly - ty, lz - tz
    # Land on the target this step when the speed and the change of speed allow it and the
    # command arrives moving like the target (else it would overshoot on the next step).
    if (
        lx * lx + ly * ly + lz * lz <= vmax * vmax
        and dvx * dvx + dvy * dvy + dvz * dvz <= adt * adt
        and rx * rx + ry * ry + rz * rz <= adt * adt
    ):
        return (lx, ly, lz), False, False
    tn = math.sqrt(tx * tx + ty * ty + tz * tz)
    if tn > vmax:
        s = vmax / tn
        tx, ty, tz = tx * s, ty * s, tz * s
    # Close the gap to where the target was (its own motion this step is the feed-forward
    # term), along the braking curve, never past it.
    gx, gy, gz = ex - tx * dt, ey - ty * dt, ez - tz * dt
    d = math.sqrt(gx * gx + gy * gy + gz * gz)
    if d > 0.0:
        u = min(braking_speed(d, amax, dt), d * inv) / d
        wx, wy, wz = tx + u * gx, ty + u * gy, tz + u * gz
    else:
        wx, wy, wz = tx, ty, tz
    speed_limited = False
    wn = math.sqrt(wx * wx + wy * wy + wz * wz)
    if wn > vmax:
        s = vmax / wn
        wx, wy, wz = wx * s, wy * s, wz * s
        speed_limited = True
    dvx, dvy, dvz = wx - vx, wy - vy, wz - vz
    dn = math.sqrt(dvx * dvx + dvy * dvy + dvz * dvz)
    accel_limited = dn > adt
    if accel_limited:
        s = adt / dn
        dvx, dvy, dvz = dvx * s, dvy * s, dvz * s
    nx, ny, nz = vx + dvx, vy + dvy, vz + dvz
    nn = math.sqrt(nx * nx + ny * ny + nz * nz)
    if nn > vmax:  # only when v itself was above the limit (a changed limit)
        s = vmax / nn
        nx, ny, nz = nx * s, ny * s, nz * s
    return (nx, ny, nz), speed_limited or wn > vmax, accel_limited


class CartesianLimiter:
    """Speed/acceleration-limited pose command for one TCP, advanced every `dt` [s].

    State: `p` (3,) [m], `R` (3, 3), `v` (3,) [m/s], `w` (3,) [rad/s], world frame.
    After each `step`, `speed_limited` / `accel_limited` say whether a limit shaped it.
    """

    def __init__(self, limits: CartesianLimits, dt: float):
        self.limits = limits
        self.dt = check_range(dt, field="dt", low=0.0, low_inclusive=False, high=1.0, unit="s")
        self.p = np.zeros(3)
        self.R = np.eye(3)
        self.v = (0.0, 0.0, 0.0)
        self.w = (0.0, 0.0, 0.0)
        self._pt: list[float] | None = None
        self._Rt: F64 | None = None
        self.speed_limited = False
        self.accel_limited = False

    def reset(self, T_world_cmd: ArrayLike) -> None:
        """Start from pose T (4, 4) at rest."""
        T = np.asarray(T_world_cmd, dtype=float)
        self.p = T[:3, 3].copy()
        self.R = T[:3, :3].copy()
        self.v = (0.0, 0.0, 0.0)
        self.w = (0.0, 0.0, 0.0)
        self._pt = None
        self._Rt = None

    @property
    def T_world_cmd(self) -> F64:
        T = _EYE4.copy()
        T[:3, :3] = self.R
        T[:3, 3] = self.p
        return T

    @property
    def linear_velocity(self) -> F64:
        return np.array(self.v)

    @property
    def angular_velocity(self) -> F64:
        return np.array(self.w)

    def stopping_pose(self) -> F64:
        """(4, 4) where the command comes to rest if the target froze here now."""
        lim = self.limits
        dt = self.dt
        vn = math.sqrt(sum(c * c for c in self.v))
        wn = math.sqrt(sum(c * c for c in self.w))
        T = np.eye(4)
        # Distance covered by v, v - a dt, ...: v^2 / (2 a) + v dt / 2.
        sp = (vn / (2.0 * lim.linear_acceleration) + 0.5 * dt) if vn > 0 else 0.0
        sr = (wn / (2.0 * lim.angular_acceleration) + 0.5 * dt) if wn > 0 else 0.0
        T[:3, 3] = self.p + sp * np.array(self.v)
        wx, wy, wz = self.w
        T[:3, :3] = exp_rotvec(sr * wx, sr * wy, sr * wz).dot(self.R) if sr > 0 else self.R
        return T

    def forget_target_motion(self) -> None:
        """Do not estimate the next target's velocity from the previous target (call when
        the target's meaning changes, e.g. a guard or a mode takes over)."""
        self._pt = None
        self._Rt = None

    def stop_along(self, linear_dir: ArrayLike | None, angular_dir: ArrayLike | None) -> None:
        """Remove at once the velocity components along -linear_dir and -angular_dir
        (unit (3,) vectors, or None): the command stops moving that way."""
        if linear_dir is not None:
            self.v = _remove_against(self.v, linear_dir)
        if angular_dir is not None:
            self.w = _remove_against(self.w, angular_dir)

    def step(self, T_world_target: ArrayLike) -> F64:
        """Advance one dt toward T_world_target (4, 4); returns the new command (4, 4)."""
        T = np.asarray(T_world_target, dtype=float)
        lim = self.limits
        dt = self.dt
        pt = T[:3, 3].tolist()
        Rt = T[:3, :3].copy()
        px, py, pz = self.p.tolist()
        ep = (pt[0] - px, pt[1] - py, pt[2] - pz)
        er = rotvec_between(Rt, self.R)
        if self._pt is None or self._Rt is None:
            vt: tuple[float, float, float] = (0.0, 0.0, 0.0)
            wt: tuple[float, float, float] = (0.0, 0.0, 0.0)
        else:
            q = self._pt
            inv = 1.0 / dt
            vt = ((pt[0] - q[0]) * inv, (pt[1] - q[1]) * inv, (pt[2] - q[2]) * inv)
            r = rotvec_between(Rt, self._Rt)
            wt = (r[0] * inv, r[1] * inv, r[2] * inv)
        self._pt = pt
        self._Rt = Rt
        self.v, s1, a1 = _channel(ep, self.v, vt, lim.linear_speed, lim.linear_acceleration, dt)
        self.w, s2, a2 = _channel(er, self.w, wt, lim.angular_speed, lim.angular_acceleration, dt)
        self.speed_limited = s1 or s2
        self.accel_limited = a1 or a2
        vx, vy, vz = self.v
        nx, ny, nz = px + vx * dt, py + vy * dt, pz + vz * dt
        self.p = np.array((nx, ny, nz))
        wx, wy, wz = self.w
        if wx != 0.0 or wy != 0.0 or wz != 0.0:
            self.R = exp_rotvec(wx * dt, wy * dt, wz * dt).dot(self.R)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self.R.tolist()
        return np.array(
            (r00, r01, r02, nx, r10, r11, r12, ny, r20, r21, r22, nz, 0.0, 0.0, 0.0, 1.0)
        ).reshape(4, 4)


def _remove_against(
    v: tuple[float, float, float], direction: ArrayLike
) -> tuple[float, float, float]:
    n = np.asarray(direction, dtype=float)
    into = -(v[0] * n[0] + v[1] * n[1] + v[2] * n[2])
    if into <= 0.0:
        return v
    return (v[0] + into * n[0], v[1] + into * n[1], v[2] + into * n[2])
