"""The control loop's float forms as they were before the kernels were compiled (commit
f64530d), kept verbatim as the reference the compiled kernels are tested against
(tests/control/test_compiled_*.py). Only the names changed (Float..., float_...). The IK's
float form stays in the package (`DifferentialIK.step_float`, the compiled step's fallback)."""

from __future__ import annotations

import functools
import itertools
import math

import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.admittance import AdmittanceConfig, _six, discretise
from unsnap.control.cartesian_limiter import CartesianLimits
from unsnap.control.compiled import fma
from unsnap.control.fast_so3 import exp_rotvec, rotvec_between
from unsnap.control.wrench_guard import GuardLevel, GuardState, WrenchGuardConfig
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import F64

_EYE4 = np.eye(4)


@functools.cache
def numpy_products_are_fma_chains() -> bool:
    """Whether numpy's 3x3 products (`A.dot(B)`, `A.dot(B.T)`) on this machine sum as the
    compiled kernels do (fma, k = 0, 1, 2; unsnap.control.compiled): OpenBLAS's
    Haswell-class kernels do. Where another kernel is picked, the compiled 3x3 products
    differ from numpy's by an ulp at most, and the bit-for-bit tests are skipped."""
    rng = np.random.default_rng(0)
    for _ in range(32):
        A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
        P, Q = A.dot(B), A.dot(B.T)
        for i, j in itertools.product(range(3), range(3)):
            p = fma(A[i, 2], B[2, j], fma(A[i, 1], B[1, j], A[i, 0] * B[0, j]))
            q = fma(A[i, 2], B[j, 2], fma(A[i, 1], B[j, 1], A[i, 0] * B[j, 0]))
            if p != P[i, j] or q != Q[i, j]:
                return False
    return True


# ---------------------------------------------------------------- cartesian_limiter.py


def float_braking_speed(distance: float, accel: float, dt: float) -> float:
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


def float_channel(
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
        u = min(float_braking_speed(d, amax, dt), d * inv) / d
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


class FloatCartesianLimiter:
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
            self.v = float_remove_against(self.v, linear_dir)
        if angular_dir is not None:
            self.w = float_remove_against(self.w, angular_dir)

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
        self.v, s1, a1 = float_channel(
            ep, self.v, vt, lim.linear_speed, lim.linear_acceleration, dt
        )
        self.w, s2, a2 = float_channel(
            er, self.w, wt, lim.angular_speed, lim.angular_acceleration, dt
        )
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


def float_remove_against(
    v: tuple[float, float, float], direction: ArrayLike
) -> tuple[float, float, float]:
    n = np.asarray(direction, dtype=float)
    into = -(v[0] * n[0] + v[1] * n[1] + v[2] * n[2])
    if into <= 0.0:
        return v
    return (v[0] + into * n[0], v[1] + into * n[1], v[2] + into * n[2])


# ---------------------------------------------------------------- admittance.py


def float_shape(wrench: list[float], config: AdmittanceConfig) -> list[float]:
    """`shape_wrench` on python floats (6 in, 6 out)."""
    fx, fy, fz, tx, ty, tz = wrench
    nf = math.sqrt(fx * fx + fy * fy + fz * fz)
    nt = math.sqrt(tx * tx + ty * ty + tz * tz)
    mf = min(max(nf - config.force_deadband, 0.0), config.force_saturation)
    mt = min(max(nt - config.torque_deadband, 0.0), config.torque_saturation)
    sf = mf / nf if mf > 0.0 else 0.0
    st = mt / nt if mt > 0.0 else 0.0
    return [fx * sf, fy * sf, fz * sf, tx * st, ty * st, tz * st]


class FloatAdmittanceFilter:
    """The discretised filter for one arm. `step(wrench)` advances one `dt` and returns x.

    The state (x, v) are (6,) arrays: the correction [m, rad] and its rate [m/s, rad/s].
    The gains may change between steps (`set_gains`, the impedance tuner's), and the
    translational axes may run in a task frame (`set_frame`): K, D, M per axis of that frame.
    """

    def __init__(self, config: AdmittanceConfig, dt: float):
        self.config = config
        self.dt = check_range(dt, field="dt", low=0.0, low_inclusive=False, high=1.0, unit="s")
        self.gains = (config.mass.copy(), config.damping.copy(), config.stiffness.copy())
        # Per-axis (a11, a12, a21, a22, b1, b2) as python floats: six 2x2 updates in plain
        # arithmetic cost less than a dozen numpy calls on 6-vectors.
        self._coeffs = [self._axis(i, *(float(g[i]) for g in self.gains)) for i in range(6)]
        self._x = [0.0] * 6
        self._v = [0.0] * 6
        # R_world_task of the translational axes (None: the world axes, the state is world)
        self._R: F64 | None = None

    def _axis(self, i: int, m: float, d: float, k: float) -> tuple[float, ...]:
        Ad, Bd = discretise(m, d, k, self.dt, self.config.discretisation)
        return tuple(float(c) for c in (Ad[0, 0], Ad[0, 1], Ad[1, 0], Ad[1, 1], Bd[0], Bd[1]))

    def set_gains(self, mass: ArrayLike, damping: ArrayLike, stiffness: ArrayLike) -> None:
        """New per-axis gains (6,) (in the task frame when one is set), same ranges as
        `AdmittanceConfig`; the state (x, v) is kept. Only changed axes are rediscretised."""
        M = _six(mass, field="mass", low=0.0, strict=True)
        D = _six(damping, field="damping", low=0.0, strict=True)
        K = _six(stiffness, field="stiffness", low=0.0, strict=False)
        m0, d0, k0 = self.gains
        for i in range(6):
            if M[i] != m0[i] or D[i] != d0[i] or K[i] != k0[i]:
                self._coeffs[i] = self._axis(i, float(M[i]), float(D[i]), float(K[i]))
        self.gains = (M, D, K)

    def set_frame(self, R_world_task: ArrayLike | None) -> None:
        """Run the translational axes in the frame whose columns are R_world_task (3, 3)
        (a rotation; None: the world axes). The state is carried over into the new frame."""
        x, v = self.x, self.v
        if R_world_task is None:
            self._R = None
        else:
            R = np.asarray(R_world_task, dtype=float)
            if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
                raise ConfigError(f"needs a (3, 3) rotation, got {R!r}", field="frame")
            self._R = R.copy()
            x[:3], v[:3] = R.T @ x[:3], R.T @ v[:3]
        self._x, self._v = x.tolist(), v.tolist()

    @property
    def frame(self) -> F64 | None:
        """R_world_task (3, 3) of the translational axes, or None (world axes)."""
        return None if self._R is None else self._R.copy()

    @property
    def state_task(self) -> tuple[F64, F64]:
        """(x, v) (6,) each in the filter's own axes (the task frame when one is set)."""
        return np.array(self._x), np.array(self._v)

    @property
    def x(self) -> F64:
        """(6,) the correction [m, rad], world frame."""
        x = np.array(self._x)
        if self._R is not None:
            x[:3] = self._R @ x[:3]
        return x

    @property
    def v(self) -> F64:
        """(6,) its rate [m/s, rad/s], world frame."""
        v = np.array(self._v)
        if self._R is not None:
            v[:3] = self._R @ v[:3]
        return v

    def reset(self) -> None:
        """Zero correction at rest (entering HYBRID: x_ref = x_hat, no jump)."""
        self._x = [0.0] * 6
        self._v = [0.0] * 6

    def step(self, wrench: ArrayLike, *, shaped: bool = False) -> F64:
        """Advance one step with the external wrench (6,) [N, N m], world frame, about the
        TCP; deadband and saturation are applied unless `shaped` says it already was.
        Returns the new correction x (6,) [m, rad] (a copy)."""
        f = np.asarray(wrench, dtype=float).tolist()
        if not shaped:
            f = float_shape(f, self.config)
        R = self._R
        if R is not None:
            f[:3] = (R.T @ np.array(f[:3])).tolist()
        nx, nv = [0.0] * 6, [0.0] * 6
        for i, (fi, xi, vi, (a11, a12, a21, a22, b1, b2)) in enumerate(
            zip(f, self._x, self._v, self._coeffs, strict=True)
        ):
            nx[i] = a11 * xi + a12 * vi + b1 * fi
            nv[i] = a21 * xi + a22 * vi + b2 * fi
        self._x, self._v = nx, nv
        return np.array(nx) if R is None else self.x


def float_apply_correction(T_world_hat: ArrayLike, x: ArrayLike) -> F64:
    """x_ref = x_hat (+) x: T (4, 4) with the translation x[:3] [m] added and the rotation
    vector x[3:] [rad] applied on the left (about world axes, through the TCP)."""
    Th = np.asarray(T_world_hat, dtype=float)
    if Th.shape != (4, 4):
        raise ValueError(f"T_world_hat must be (4, 4), got {Th.shape}")
    dx, dy, dz, rx, ry, rz = np.asarray(x, dtype=float).tolist()
    # Built from python floats (the same additions as numpy's), one array at the end.
    (r00, r01, r02, px), (r10, r11, r12, py), (r20, r21, r22, pz), (b0, b1, b2, b3) = Th.tolist()
    if rx != 0.0 or ry != 0.0 or rz != 0.0:
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
            exp_rotvec(rx, ry, rz).dot(Th[:3, :3]).ravel().tolist()
        )
    return np.array(
        (r00, r01, r02, px + dx, r10, r11, r12, py + dy, r20, r21, r22, pz + dz, b0, b1, b2, b3)
    ).reshape(4, 4)


# ---------------------------------------------------------------- wrench_guard.py


def float_grade(ratio: float, c: WrenchGuardConfig) -> GuardLevel:
    if ratio >= 1.0:
        return GuardLevel.OVERLOAD
    if ratio >= c.retreat_fraction:
        return GuardLevel.RETREAT
    if ratio >= c.block_fraction:
        return GuardLevel.BLOCK
    return GuardLevel.OK


class FloatWrenchGuard:
    """Grades wrenches and constrains command displacements accordingly."""

    def __init__(self, config: WrenchGuardConfig | None = None):
        self.config = config or WrenchGuardConfig()
        self.peak_force = 0.0
        self.peak_torque = 0.0

    def assess(self, wrench_world: ArrayLike) -> GuardState:
        """Grade the external wrench (6,) [N, N m] at the mount (world frame)."""
        fx, fy, fz, tx, ty, tz = np.asarray(wrench_world, dtype=float).tolist()
        c = self.config
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        tn = math.sqrt(tx * tx + ty * ty + tz * tz)
        self.peak_force = max(self.peak_force, fn)
        self.peak_torque = max(self.peak_torque, tn)
        fr, tr = fn / c.force_limit, tn / c.torque_limit
        fl, tl = float_grade(fr, c), float_grade(tr, c)
        return GuardState(
            fl if fl >= tl else tl,
            fl,
            tl,
            fr,
            tr,
            (fx / fn, fy / fn, fz / fn) if fn > 0 else (0.0, 0.0, 0.0),
            (tx / tn, ty / tn, tz / tn) if tn > 0 else (0.0, 0.0, 0.0),
        )


# ---------------------------------------------------------------- input_check.py


def float_valid_transform(T: ArrayLike | None, *, tol: float = 1e-6) -> bool:
    """True when T is a finite (4, 4) rigid transform: orthonormal right-handed rotation
    (to `tol`), bottom row (0, 0, 0, 1)."""
    if T is None:
        return False
    try:
        a = np.asarray(T, dtype=float)
    except (TypeError, ValueError):
        return False
    if a.shape != (4, 4):
        return False
    r0, r1, r2, r3 = a.tolist()
    # A sum of floats is finite only when every term is (inf - inf is nan).
    if not math.isfinite(sum(r0) + sum(r1) + sum(r2)):
        return False
    if r3 != [0.0, 0.0, 0.0, 1.0]:
        return False
    a0, a1, a2, _ = r0
    b0, b1, b2, _ = r1
    c0, c1, c2, _ = r2
    # R R^T = I (unit, orthogonal rows) and det R > 0 (right-handed).
    if (
        abs(a0 * a0 + a1 * a1 + a2 * a2 - 1.0) > tol
        or abs(b0 * b0 + b1 * b1 + b2 * b2 - 1.0) > tol
        or abs(c0 * c0 + c1 * c1 + c2 * c2 - 1.0) > tol
        or abs(a0 * b0 + a1 * b1 + a2 * b2) > tol
        or abs(a0 * c0 + a1 * c1 + a2 * c2) > tol
        or abs(b0 * c0 + b1 * c1 + b2 * c2) > tol
    ):
        return False
    det = a0 * (b1 * c2 - b2 * c1) - a1 * (b0 * c2 - b2 * c0) + a2 * (b0 * c1 - b1 * c0)
    return det > 0.0
