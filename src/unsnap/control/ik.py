"""Differential inverse kinematics for the 7-DoF arm: damped least squares with a
null-space posture task and joint position/velocity limits.

Chosen over mink's QP after measuring both on the same model (benchmarks/ik_compare.py,
also printed by benchmarks/control_tick.py): the same convergence and limit behaviour in
the tests, at a fraction of the cost per step. One step, at joints q (7,) [rad]:

1. Task: e = (p_target - p, w_r * log(R_target R^T)) (6,) with w_r the orientation weight
   [m/rad]; J_w = diag(1, 1, 1, w_r, w_r, w_r) J (6, 7); dx = gain * e.
2. Damped least squares: dq = J_w^T (J_w J_w^T + lambda^2 I)^-1 dx. lambda^2 grows as the
   manipulability w = sqrt(det(J_w J_w^T)) falls under a threshold w0 (Nakamura-Hanafusa:
   lambda^2 = lambda0^2 + lambda_s^2 (1 - w / w0)^2), so the step stays bounded near
   singularities (arm stretched, wrist aligned).
3. Posture in the null space: + (I - J_w^# J_w) k_p dt (q_posture - q).
4. Limits: the step is scaled down uniformly so no joint exceeds its velocity limit
   (keeping the Cartesian direction), then any joint that would leave its position range
   (minus a margin) is fixed at the bound and the task is solved again with the others
   (at most three passes; a final clip guarantees the bounds).

The result says whether a limit was active; `RangeOfMotionMonitor` turns a task error that
persists while limited into the "range of motion exceeded" signal.

Everything after MuJoCo's kinematics and Jacobian runs compiled (`dls_step`), with the
same BLAS/LAPACK calls as the float form (`DifferentialIK.step_float`), to the bit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from operator import gt, mul, sub

import numpy as np
import scipy.linalg.lapack as lapack
from numpy.typing import ArrayLike

from unsnap.control.compiled import as_c64
from unsnap.control.dls_step import (
    B_HALF,
    B_HI,
    B_INV_VMAX,
    B_LO,
    B_MID,
    B_VMAX,
    BOUNDS,
    O_DQ,
    O_E,
    O_EP,
    O_Q,
    OUT,
    P_DAMPING,
    P_GAIN,
    P_GW,
    P_POSTURE_GAIN,
    P_SINGULAR,
    P_TASK_ANGULAR,
    P_TASK_SPEED,
    P_W0,
    P_WR,
    PRM,
    dls_step,
)
from unsnap.control.fast_so3 import rotvec_between
from unsnap.control.kinematics import ArmKinematics
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import F64


@dataclass(frozen=True)
class IKConfig:
    """Damped-least-squares IK settings.

    orientation_weight: [m/rad] how much 1 rad of orientation error counts against 1 m.
    gain: fraction (0, 1] of the task error removed per step.
    damping: [m^2] base lambda0^2.
    singular_damping: [m^2] extra lambda_s^2 reached at zero manipulability.
    manipulability_threshold: w0 [m^6 ... dimensionless mix] below which damping grows;
        the default is about the 3rd percentile of w over the iiwa's joint space
        (the home pose has w = 5.4e-4, a stretched arm 0).
    posture_gain: [1/s] rate at which the null space pulls toward the posture.
    velocity_fraction: (0, 1] fraction of the rated joint speeds the IK may use.
    limit_margin: [rad] distance kept from the joint position limits.
    task_speed, task_angular_speed: [m/s], [rad/s] the most one step asks of the TCP (the
        Cartesian limiter upstream keeps the command far below; this only matters for far
        targets, where it keeps the linearisation valid).
    """

    orientation_weight: float = 0.2
    gain: float = 1.0
    damping: float = 1e-8
    singular_damping: float = 2.5e-3
    manipulability_threshold: float = 2e-5
    posture_gain: float = 1.0
    velocity_fraction: float = 0.9
    limit_margin: float = math.radians(2.0)
    task_speed: float = 1.0
    task_angular_speed: float = 3.0

    def __post_init__(self) -> None:
        check_range(
            self.orientation_weight,
            field="orientation_weight",
            low=0.0,
            low_inclusive=False,
            high=10.0,
            unit="m/rad",
        )
        check_range(self.gain, field="gain", low=0.0, low_inclusive=False, high=1.0)
        check_range(self.damping, field="damping", low=0.0, high=1.0, unit="m^2")
        check_range(self.singular_damping, field="singular_damping", low=0.0, high=1.0, unit="m^2")
        check_range(self.manipulability_threshold, field="manipulability_threshold", low=0.0)
        check_range(self.posture_gain, field="posture_gain", low=0.0, high=1000.0, unit="1/s")
        check_range(
            self.velocity_fraction,
            field="velocity_fraction",
            low=0.0,
            low_inclusive=False,
            high=1.0,
        )
        check_range(self.limit_margin, field="limit_margin", low=0.0, high=0.5, unit="rad")
        check_range(self.task_speed, field="task_speed", low=0.0, low_inclusive=False, unit="m/s")
        check_range(
            self.task_angular_speed,
            field="task_angular_speed",
            low=0.0,
            low_inclusive=False,
            unit="rad/s",
        )


@dataclass(slots=True)
class IKResult:
    """One IK step.

    q: (7,) joints after the step [rad]; dq: (7,) the step [rad].
    error: (6,) pose error at the input q, before the step (position [m], rotation vector
        [rad], world frame; target minus current).
    position_error [m], orientation_error [rad]: its norms.
    joint_limited: a position limit stopped at least one joint this step.
    velocity_scaled: the step was scaled down to respect the joint speeds.
    damped: manipulability under the threshold, extra damping in use.
    task_clamped: the error was farther than one step at the task speed; only part of it
        was asked for.
    manipulability: w = sqrt(det(J_w J_w^T)) at the input q.
    """

    q: F64
    dq: F64
    error: F64
    position_error: float
    orientation_error: float
    joint_limited: bool
    velocity_scaled: bool
    damped: bool
    task_clamped: bool
    manipulability: float

    @property
    def limited(self) -> bool:
        """A joint position or speed limit, or the singularity damping, shaped this step."""
        return self.joint_limited or self.velocity_scaled or self.damped


class DifferentialIK:
    """DLS IK on an `ArmKinematics` model. Holds no state between steps but scratch arrays.

    MuJoCo computes the kinematics and the Jacobian; the rest of `step` is one compiled
    call (`dls_step.dls_step`), compiled (or loaded from numba's disk cache) here, when the
    IK is built. `step_float` is the same step in python floats and numpy.
    """

    def __init__(self, kinematics: ArmKinematics, config: IKConfig | None = None):
        self.kin = kinematics
        self.config = config or IKConfig()
        c = self.config
        lim = kinematics.limits
        if lim.n != kinematics.n:
            raise ConfigError(
                f"limits for {lim.n} joints, model has {kinematics.n}", field="limits"
            )
        self._lo = lim.lower + c.limit_margin
        self._hi = lim.upper - c.limit_margin
        self._vmax = c.velocity_fraction * lim.velocity
        wr = c.orientation_weight
        self._w = np.array([1.0, 1.0, 1.0, wr, wr, wr])
        self._gw = c.gain * self._w
        self._inv_vmax = 1.0 / self._vmax
        self._mid = 0.5 * (self._lo + self._hi)
        self._half = 0.5 * (self._hi - self._lo)
        self._zero = np.zeros(kinematics.n)
        self._eye6 = np.eye(6)
        self._damping_eye = c.damping * self._eye6  # lambda0^2 I, the undamped-case term
        self._J = np.zeros((6, kinematics.n))
        self._bind()
        self._wr = float(wr)
        if kinematics.n != 7:
            raise ConfigError(f"needs a 7-joint arm, model has {kinematics.n}", field="model")
        # Per-joint bounds as python floats for the per-step checks (same values).
        self._inv_vmax_l = self._inv_vmax.tolist()
        self._mid_l = self._mid.tolist()
        self._half_l = self._half.tolist()
        b = np.empty((BOUNDS, kinematics.n))
        b[B_LO], b[B_HI], b[B_VMAX], b[B_INV_VMAX] = self._lo, self._hi, self._vmax, self._inv_vmax
        b[B_MID], b[B_HALF] = self._mid, self._half
        self._bounds = b
        prm = np.empty(PRM)
        prm[P_WR], prm[P_GAIN] = wr, c.gain
        prm[P_TASK_SPEED], prm[P_TASK_ANGULAR] = c.task_speed, c.task_angular_speed
        prm[P_DAMPING], prm[P_SINGULAR] = c.damping, c.singular_damping
        prm[P_W0], prm[P_POSTURE_GAIN] = c.manipulability_threshold, c.posture_gain
        prm[P_GW : P_GW + 6] = self._gw
        self._prm = prm
        self._warm()

    def _bind(self) -> None:
        self._Jp, self._Jr = self._J[:3], self._J[3:]  # row-block views: linear, angular

    def __setstate__(self, state: dict) -> None:
        # a copy copies the views as arrays of their own: view the copy's own _J again
        self.__dict__.update(state)
        self._bind()

    def _warm(self) -> None:
        """Compile the step's kernel for the argument types `step` passes."""
        n = self.kin.n
        J = np.zeros((6, n))
        J[:, :6] = np.eye(6)
        q = np.zeros(n)
        dls_step(
            J,
            np.eye(4),
            np.zeros(3),
            np.eye(3),
            q,
            q,
            True,
            self._prm,
            self._bounds,
            1e-3,
            np.empty(OUT),
        )

    def _solve(self, Jw: F64, dx: F64, z: F64, lam2: float) -> tuple[F64, float]:
        """dq = Jw^T A^-1 (dx - Jw z) + z with A = Jw Jw^T + lam2 I (the DLS step plus the
        posture z projected into the damped null space, I - Jw^T A^-1 Jw); also
        prod(diag(chol(A))) = sqrt(det A)."""
        A = Jw.dot(Jw.T)
        A += self._damping_eye if lam2 == self.config.damping else lam2 * self._eye6
        b = dx - Jw.dot(z) if z is not self._zero else dx
        # A is symmetric, so its transpose is the Fortran-ordered A that LAPACK wants.
        c, y, info = lapack.dposv(A.T, b, overwrite_a=1)
        if info != 0:  # not positive definite: only at lam2 = 0 and an exact singularity
            A = Jw.dot(Jw.T)  # dposv overwrote it with its partial factor
            A += lam2 * self._eye6
            y = np.linalg.lstsq(A, b, rcond=None)[0]
            return Jw.T.dot(y) + z, 0.0
        d = c.diagonal().tolist()
        return Jw.T.dot(y) + z, d[0] * d[1] * d[2] * d[3] * d[4] * d[5]

    @property
    def joint_bounds(self) -> tuple[F64, F64]:
        """(lower, upper) (n,) [rad]: the joint range the IK keeps to (the limits less the
        margin)."""
        return self._lo.copy(), self._hi.copy()

    def step(
        self,
        q: ArrayLike,
        T_world_target: ArrayLike,
        dt: float,
        q_posture: ArrayLike | None = None,
    ) -> IKResult:
        """One step from joints q (7,) toward T_world_target (4, 4), for a cycle of dt [s]
        (which sets the joint-speed bound); q_posture (7,) is the null-space posture
        (default: none, the null space is left alone)."""
        kin = self.kin
        q = as_c64(q)
        T = as_c64(T_world_target)
        if q.shape != (kin.n,) or T.shape != (4, 4):
            raise ValueError(f"q must be ({kin.n},) and T (4, 4), got {q.shape}, {T.shape}")
        kin.update(q)
        kin.jacobian_rows_into(self._Jp, self._Jr)
        z = self._zero if q_posture is None else as_c64(q_posture)
        o = np.empty(OUT)
        dls_step(
            self._J,
            T,
            kin.tcp_position_view,
            kin.tcp_rotation_view,
            q,
            z,
            q_posture is not None,
            self._prm,
            self._bounds,
            float(dt),
            o,
        )
        ep, er, manip, jl, vs, dmp, tc, failed = o[O_EP:].tolist()
        if failed != 0.0:
            return self.step_float(q, T, dt, q_posture)
        return IKResult(
            q=o[O_Q:O_DQ],
            dq=o[O_DQ:O_E],
            error=o[O_E:O_EP],
            position_error=ep,
            orientation_error=er,
            joint_limited=jl != 0.0,
            velocity_scaled=vs != 0.0,
            damped=dmp != 0.0,
            task_clamped=tc != 0.0,
            manipulability=manip,
        )

    def step_float(
        self,
        q: ArrayLike,
        T_world_target: ArrayLike,
        dt: float,
        q_posture: ArrayLike | None = None,
    ) -> IKResult:
        """`step` in python floats and numpy (LAPACK's `dposv`): its fallback where the
        6x6 system is not positive definite (then least squares), and the reference the
        compiled step is tested against (tests/control/test_compiled_ik.py)."""
        c = self.config
        kin = self.kin
        q = np.asarray(q, dtype=float)
        T = np.asarray(T_world_target, dtype=float)
        kin.update(q)
        J = self._J
        kin.jacobian_rows_into(self._Jp, self._Jr)
        tx, ty, tz = T[:3, 3].tolist()
        cx, cy, cz = kin.tcp_position_view.tolist()
        px, py, pz = tx - cx, ty - cy, tz - cz
        rx, ry, rz = rotvec_between(T[:3, :3], kin.tcp_rotation_view)
        e = np.array((px, py, pz, rx, ry, rz))
        ep = math.sqrt(px * px + py * py + pz * pz)
        er = math.sqrt(rx * rx + ry * ry + rz * rz)

        # Ask for at most one step at the task speeds: keeps the linearisation honest
        # for far targets and the step bounded at the workspace boundary.
        dx = e * self._gw
        sp = c.gain * ep / (c.task_speed * dt)
        sr = c.gain * er / (c.task_angular_speed * dt)
        task_clamped = sp > 1.0 or sr > 1.0
        if task_clamped:
            dx *= 1.0 / max(sp, sr)
        self._Jr *= self._wr  # J_w = diag(1, 1, 1, w_r, w_r, w_r) J
        if q_posture is None or c.posture_gain == 0.0:
            z = self._zero
        else:
            z = np.subtract(q_posture, q, dtype=float)
            z *= min(1.0, c.posture_gain * dt)

        lam2 = c.damping
        dq, manip = self._solve(J, dx, z, lam2)
        w0 = c.manipulability_threshold
        damped = manip < w0
        if damped:
            lam2 = lam2 + c.singular_damping * (1.0 - manip / w0) ** 2
            dq, _ = self._solve(J, dx, z, lam2)

        speeds = list(map(mul, map(abs, dq.tolist()), self._inv_vmax_l))
        # As numpy's max: NaN when any entry is (python's max would skip a NaN after the
        # first entry); a sum of non-negative terms is NaN only then.
        ratio = max(speeds) / dt if sum(speeds) == sum(speeds) else math.nan
        velocity_scaled = ratio > 1.0
        if velocity_scaled:
            dq *= 1.0 / ratio
        q_new = q + dq
        joint_limited = any(map(gt, map(abs, map(sub, q_new.tolist(), self._mid_l)), self._half_l))
        if joint_limited:
            dq = self._limit_position(q, J, dx, z, dq, lam2, dt)
            q_new = q + dq
        return IKResult(
            q=q_new,
            dq=dq,
            error=e,
            position_error=ep,
            orientation_error=er,
            joint_limited=joint_limited,
            velocity_scaled=velocity_scaled,
            damped=damped,
            task_clamped=task_clamped,
            manipulability=manip,
        )

    def _limit_position(
        self, q: F64, Jw: F64, dx: F64, z: F64, dq: F64, lam2: float, dt: float
    ) -> F64:
        """Fix the joints that would leave [lower + margin, upper - margin] at the bound and
        solve the task again with the rest (joints already outside may only move back)."""
        vstep = self._vmax * dt
        lo = np.maximum(-vstep, np.minimum(0.0, self._lo - q))
        hi = np.minimum(vstep, np.maximum(0.0, self._hi - q))
        free = np.ones(q.shape[0])
        dq_fixed = np.zeros(q.shape[0])
        total = dq
        for _ in range(3):
            out = (total < lo) | (total > hi)
            if not out.any():
                return total
            dq_fixed = np.where(out, np.clip(total, lo, hi), dq_fixed)
            free = np.where(out, 0.0, free)
            dq, _ = self._solve(Jw * free, dx - Jw.dot(dq_fixed), z * free, lam2)
            dq *= free
            ratio = float((np.abs(dq) / vstep).max())
            if ratio > 1.0:
                dq *= 1.0 / ratio
            total = dq_fixed + dq
        return np.clip(total, lo, hi)
