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

from unsnap.control.blas import gemv_rows
from unsnap.control.compiled import as_c64, compiled
from unsnap.control.fast_so3 import Mat9, exp_of, exp_rotvec, log_of, mat9, mul, mul_t, rot_of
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


@compiled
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


@compiled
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


# ---- the limiter's state, one flat array `s` (STATE,)
P = 0  # (3) command position [m]
R = 3  # (9) command rotation, row-major
V = 12  # (3) command velocity [m/s]
W = 15  # (3) command angular velocity [rad/s]
PT = 18  # (3) the previous target's position [m]
RT = 21  # (9) the previous target's rotation, row-major
HAS_PREV = 30  # 1: PT / RT hold a target (its velocity is estimated), 0: none
STATE = 31


@compiled
def _step(
    T: F64, s: F64, vl: float, al: float, va: float, aa: float, dt: float, out: F64
) -> tuple[bool, bool]:
    """`CartesianLimiter.step` on the state array s (advanced in place); the new command
    into out (4, 4); returns (speed limited, accel limited)."""
    pt0, pt1, pt2 = T[0, 3], T[1, 3], T[2, 3]
    Rt = rot_of(T)
    px, py, pz = s[P], s[P + 1], s[P + 2]
    Rc = mat9(s, R, 3)
    ep = (pt0 - px, pt1 - py, pt2 - pz)
    er = log_of(mul_t(Rt, Rc))
    if s[HAS_PREV] == 0.0:
        vt = (0.0, 0.0, 0.0)
        wt = (0.0, 0.0, 0.0)
    else:
        inv = 1.0 / dt
        vt = ((pt0 - s[PT]) * inv, (pt1 - s[PT + 1]) * inv, (pt2 - s[PT + 2]) * inv)
        r = log_of(mul_t(Rt, mat9(s, RT, 3)))
        wt = (r[0] * inv, r[1] * inv, r[2] * inv)
    s[PT], s[PT + 1], s[PT + 2] = pt0, pt1, pt2
    for i in range(9):
        s[RT + i] = Rt[i]
    s[HAS_PREV] = 1.0
    v, s1, a1 = _channel(ep, (s[V], s[V + 1], s[V + 2]), vt, vl, al, dt)
    w, s2, a2 = _channel(er, (s[W], s[W + 1], s[W + 2]), wt, va, aa, dt)
    vx, vy, vz = v
    wx, wy, wz = w
    s[V], s[V + 1], s[V + 2] = vx, vy, vz
    s[W], s[W + 1], s[W + 2] = wx, wy, wz
    nx, ny, nz = px + vx * dt, py + vy * dt, pz + vz * dt
    s[P], s[P + 1], s[P + 2] = nx, ny, nz
    if wx != 0.0 or wy != 0.0 or wz != 0.0:
        Rc = mul(exp_of(wx * dt, wy * dt, wz * dt), Rc)
        for i in range(9):
            s[R + i] = Rc[i]
    _pose_into(out, Rc, nx, ny, nz)
    return s1 or s2, a1 or a2


@compiled
def _pose_into(out: F64, Rm: Mat9, x: float, y: float, z: float) -> None:
    """out (4, 4) = [[Rm, (x, y, z)], [0, 0, 0, 1]]."""
    for i in range(3):
        for j in range(3):
            out[i, j] = Rm[3 * i + j]
    out[0, 3], out[1, 3], out[2, 3] = x, y, z
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@compiled
def _rotate(s: F64, v: F64, out: F64) -> None:
    R_cmd = np.empty((3, 3))
    for i in range(9):
        R_cmd[i // 3, i % 3] = s[R + i]
    gemv_rows(R_cmd, v, out)


class CartesianLimiter:
    """Speed/acceleration-limited pose command for one TCP, advanced every `dt` [s].

    State: `p` (3,) [m], `R` (3, 3), `v` (3,) [m/s], `w` (3,) [rad/s], world frame (each
    read as a copy, set by assignment). After each `step`, `speed_limited` /
    `accel_limited` say whether a limit shaped it. The step is compiled (`_step`, warmed
    here); tests/control/float_reference.py keeps the float form it reproduces to the bit.
    """

    def __init__(self, limits: CartesianLimits, dt: float):
        self.limits = limits
        self.dt = check_range(dt, field="dt", low=0.0, low_inclusive=False, high=1.0, unit="s")
        self._s = np.zeros(STATE)
        self._s[R : R + 9] = np.eye(3).ravel()
        self._lim = (
            float(limits.linear_speed),
            float(limits.linear_acceleration),
            float(limits.angular_speed),
            float(limits.angular_acceleration),
            float(self.dt),
        )
        self.speed_limited = False
        self.accel_limited = False
        _step(np.eye(4), self._s.copy(), *self._lim, np.empty((4, 4)))  # compile now
        _rotate(self._s, np.zeros(3), np.empty(3))

    @property
    def p(self) -> F64:
        return self._s[P : P + 3].copy()

    @p.setter
    def p(self, value: ArrayLike) -> None:
        self._s[P : P + 3] = value

    @property
    def R(self) -> F64:
        return self._s[R : R + 9].reshape(3, 3).copy()

    @R.setter
    def R(self, value: ArrayLike) -> None:
        self._s[R : R + 9] = np.asarray(value, dtype=float).reshape(9)

    @property
    def v(self) -> tuple[float, float, float]:
        x, y, z = self._s[V : V + 3].tolist()
        return x, y, z

    @v.setter
    def v(self, value: tuple[float, float, float]) -> None:
        self._s[V : V + 3] = value

    @property
    def w(self) -> tuple[float, float, float]:
        x, y, z = self._s[W : W + 3].tolist()
        return x, y, z

    @w.setter
    def w(self, value: tuple[float, float, float]) -> None:
        self._s[W : W + 3] = value

    def reset(self, T_world_cmd: ArrayLike) -> None:
        """Start from pose T (4, 4) at rest."""
        T = np.asarray(T_world_cmd, dtype=float)
        s = self._s
        s[:] = 0.0
        s[P : P + 3] = T[:3, 3]
        s[R : R + 9] = T[:3, :3].ravel()

    @property
    def T_world_cmd(self) -> F64:
        T = _EYE4.copy()
        T[:3, :3] = self._s[R : R + 9].reshape(3, 3)
        T[:3, 3] = self._s[P : P + 3]
        return T

    def rotate(self, v: F64) -> F64:
        """R v: the vector v (3,) of the command's frame in the world frame, as
        `R.dot(v)` gives it."""
        out = np.empty(3)
        _rotate(self._s, v, out)
        return out

    @property
    def linear_velocity(self) -> F64:
        return self._s[V : V + 3].copy()

    @property
    def angular_velocity(self) -> F64:
        return self._s[W : W + 3].copy()

    def stopping_pose(self) -> F64:
        """(4, 4) where the command comes to rest if the target froze here now."""
        lim = self.limits
        dt = self.dt
        v, w = self.v, self.w
        vn = math.sqrt(sum(c * c for c in v))
        wn = math.sqrt(sum(c * c for c in w))
        T = np.eye(4)
        # Distance covered by v, v - a dt, ...: v^2 / (2 a) + v dt / 2.
        sp = (vn / (2.0 * lim.linear_acceleration) + 0.5 * dt) if vn > 0 else 0.0
        sr = (wn / (2.0 * lim.angular_acceleration) + 0.5 * dt) if wn > 0 else 0.0
        T[:3, 3] = self.p + sp * np.array(v)
        wx, wy, wz = w
        R_cmd = self.R
        T[:3, :3] = exp_rotvec(sr * wx, sr * wy, sr * wz).dot(R_cmd) if sr > 0 else R_cmd
        return T

    def forget_target_motion(self) -> None:
        """Do not estimate the next target's velocity from the previous target (call when
        the target's meaning changes, e.g. a guard or a mode takes over)."""
        self._s[HAS_PREV] = 0.0

    def stop_along(self, linear_dir: ArrayLike | None, angular_dir: ArrayLike | None) -> None:
        """Remove at once the velocity components along -linear_dir and -angular_dir
        (unit (3,) vectors, or None): the command stops moving that way."""
        if linear_dir is not None:
            self.v = _remove_against(self.v, linear_dir)
        if angular_dir is not None:
            self.w = _remove_against(self.w, angular_dir)

    def step(self, T_world_target: ArrayLike) -> F64:
        """Advance one dt toward T_world_target (4, 4); returns the new command (4, 4)."""
        T = as_c64(T_world_target)
        if T.shape != (4, 4):
            raise ValueError(f"T_world_target must be (4, 4), got {T.shape}")
        out = np.empty((4, 4))
        self.speed_limited, self.accel_limited = _step(T, self._s, *self._lim, out)
        return out


def _remove_against(
    v: tuple[float, float, float], direction: ArrayLike
) -> tuple[float, float, float]:
    n = np.asarray(direction, dtype=float)
    into = -(v[0] * n[0] + v[1] * n[1] + v[2] * n[2])
    if into <= 0.0:
        return v
    return (v[0] + into * n[0], v[1] + into * n[1], v[2] + into * n[2])
