"""The compiled math of one damped-least-squares IK step (`ik.DifferentialIK.step`): all
of it after MuJoCo's kinematics and Jacobian, in one call per tick.

The steps and their order are `ik.py`'s (its module docstring says what they do), and so
are the float operations: every product with the Jacobian and the 6x6 solve call the
BLAS and LAPACK routines the float form (`DifferentialIK.step_float`) calls through numpy
and scipy (`unsnap.control.blas`), so the step gives its results to the bit. Where dposv
fails (A not positive definite: only at zero damping and an exact singularity) the kernel
says so and `step` takes the float form, whose least squares it does not repeat.
"""

from __future__ import annotations

import math

import numpy as np

from unsnap.control.blas import gemv_cols, gemv_rows, posv, syrk
from unsnap.control.compiled import compiled
from unsnap.control.fast_so3 import log_of, mul_t, rot_of
from unsnap.geometry.se3 import F64

# ---- constant parameters, `prm` (PRM,)
P_WR = 0  # orientation weight [m/rad]
P_GAIN = 1
P_TASK_SPEED = 2  # [m/s]
P_TASK_ANGULAR = 3  # [rad/s]
P_DAMPING = 4  # lambda0^2 [m^2]
P_SINGULAR = 5  # lambda_s^2 [m^2]
P_W0 = 6  # manipulability threshold
P_POSTURE_GAIN = 7  # [1/s]
P_GW = 8  # (6) gain * (1, 1, 1, w_r, w_r, w_r)
PRM = 14

# ---- per joint bounds, `bounds` (BOUNDS, n)
B_LO, B_HI, B_VMAX, B_INV_VMAX, B_MID, B_HALF = 0, 1, 2, 3, 4, 5
BOUNDS = 6

# ---- what the step leaves, `out` (OUT,) for n = 7 joints
O_Q = 0  # (7) joints after the step [rad]
O_DQ = 7  # (7) the step [rad]
O_E = 14  # (6) pose error before the step [m, rad]
O_EP, O_ER, O_MANIP = 20, 21, 22  # its norms [m], [rad]; the manipulability
O_JOINT_LIMITED, O_VELOCITY_SCALED, O_DAMPED, O_TASK_CLAMPED = 23, 24, 25, 26  # 1.0 / 0.0
O_FAILED = 27  # 1.0: a 6x6 system was not positive definite; nothing else is set
OUT = 28


@compiled
def _minimum(a: float, b: float) -> float:
    """np.minimum of two floats (NaN wins)."""
    return a if a <= b or a != a else b


@compiled
def _maximum(a: float, b: float) -> float:
    """np.maximum of two floats (NaN wins)."""
    return a if a >= b or a != a else b


@compiled
def _clip(x: float, lo: float, hi: float) -> float:
    """np.clip of one float: numpy's _NPY_MIN(_NPY_MAX(x, lo), hi)."""
    y = x if x > lo or x != x else lo
    return y if y < hi or y != y else hi


@compiled
def _solve(Jw: F64, dx: F64, z: F64, posture: bool, lam2: float, dq: F64) -> float:
    """`DifferentialIK._solve`: dq = Jw^T A^-1 (dx - Jw z) + z with A = Jw Jw^T + lam2 I,
    the same BLAS and LAPACK calls (`posture` False: z is the float form's zero sentinel,
    which b leaves out); returns prod(diag(chol(A))) = sqrt(det A), or -1.0 where dposv
    fails (A not positive definite: the caller takes the float path, least squares)."""
    m, n = Jw.shape
    A = np.empty((m, m))
    syrk(Jw, A)
    for i in range(m):
        for j in range(m):
            A[i, j] += lam2 if i == j else 0.0  # A += lam2 I
    y = np.empty(m)
    if posture:
        gemv_rows(Jw, z, y)
        for i in range(m):
            y[i] = dx[i] - y[i]
    else:
        y[:] = dx
    if posv(A, y) != 0:
        return -1.0
    det = A[0, 0]
    for i in range(1, m):
        det *= A[i, i]
    gemv_cols(Jw, y, dq)
    for k in range(n):
        dq[k] += z[k]
    return det


@compiled
def dls_step(
    J: F64,
    T: F64,
    p: F64,
    Rm: F64,
    q: F64,
    z: F64,
    posture: bool,
    prm: F64,
    bounds: F64,
    dt: float,
    out: F64,
) -> None:
    """One step from q (n,) with the TCP at p (3,), Rm (3, 3) and its Jacobian J (6, n)
    (scaled in place to J_w, as `step` leaves it) toward T (4, 4); z (n,): the posture
    pull q_posture - q, used where `posture`. Fills out (OUT,)."""
    out[O_FAILED] = 1.0
    n = q.shape[0]
    px, py, pz = T[0, 3] - p[0], T[1, 3] - p[1], T[2, 3] - p[2]
    rx, ry, rz = log_of(mul_t(rot_of(T), rot_of(Rm)))
    ep = math.sqrt(px * px + py * py + pz * pz)
    er = math.sqrt(rx * rx + ry * ry + rz * rz)
    e = (px, py, pz, rx, ry, rz)
    dx = np.empty(6)
    for i in range(6):
        out[O_E + i] = e[i]
        dx[i] = e[i] * prm[P_GW + i]
    gain = prm[P_GAIN]
    sp = gain * ep / (prm[P_TASK_SPEED] * dt)
    sr = gain * er / (prm[P_TASK_ANGULAR] * dt)
    task_clamped = sp > 1.0 or sr > 1.0
    if task_clamped:
        f = 1.0 / (sr if sr > sp else sp)  # python's max(sp, sr)
        for i in range(6):
            dx[i] *= f
    wr = prm[P_WR]
    for i in range(3, 6):
        for k in range(n):
            J[i, k] *= wr
    posture = posture and prm[P_POSTURE_GAIN] != 0.0
    zs = np.zeros(n)
    if posture:
        g = prm[P_POSTURE_GAIN] * dt
        g = g if g < 1.0 else 1.0  # python's min(1.0, g)
        for k in range(n):
            zs[k] = (z[k] - q[k]) * g
    lam2 = prm[P_DAMPING]
    dq = np.empty(n)
    manip = _solve(J, dx, zs, posture, lam2, dq)
    if manip < 0.0:
        return
    w0 = prm[P_W0]
    damped = manip < w0
    if damped:
        lam2 = lam2 + prm[P_SINGULAR] * (1.0 - manip / w0) ** 2
        if _solve(J, dx, zs, posture, lam2, dq) < 0.0:
            return
    inv_vmax = bounds[B_INV_VMAX]
    ratio = abs(dq[0]) * inv_vmax[0]
    for k in range(1, n):  # python's max; NaN when any speed is (as numpy's max)
        s = abs(dq[k]) * inv_vmax[k]
        if s != s or ratio != ratio:
            ratio = math.nan
        elif s > ratio:
            ratio = s
    ratio = ratio / dt
    velocity_scaled = ratio > 1.0
    if velocity_scaled:
        f = 1.0 / ratio
        for k in range(n):
            dq[k] *= f
    mid, half = bounds[B_MID], bounds[B_HALF]
    joint_limited = False
    for k in range(n):
        if abs((q[k] + dq[k]) - mid[k]) > half[k]:
            joint_limited = True
    if joint_limited and not _limit_position(q, J, dx, zs, dq, lam2, dt, bounds):
        return
    for k in range(n):
        out[O_DQ + k] = dq[k]
        out[O_Q + k] = q[k] + dq[k]
    out[O_EP], out[O_ER], out[O_MANIP] = ep, er, manip
    out[O_JOINT_LIMITED] = 1.0 if joint_limited else 0.0
    out[O_VELOCITY_SCALED] = 1.0 if velocity_scaled else 0.0
    out[O_DAMPED] = 1.0 if damped else 0.0
    out[O_TASK_CLAMPED] = 1.0 if task_clamped else 0.0
    out[O_FAILED] = 0.0


@compiled
def _limit_position(
    q: F64,
    Jw: F64,
    dx: F64,
    z: F64,
    dq: F64,
    lam2: float,
    dt: float,
    bounds: F64,
) -> bool:
    """`DifferentialIK._limit_position`: dq (n,) in place becomes the step with the joints
    that would leave their range fixed at the bound and the task solved with the rest;
    False where a solve failed."""
    m, n = Jw.shape
    vstep = np.empty(n)
    lo = np.empty(n)
    hi = np.empty(n)
    for k in range(n):
        vstep[k] = bounds[B_VMAX, k] * dt
        lo[k] = _maximum(-vstep[k], _minimum(0.0, bounds[B_LO, k] - q[k]))
        hi[k] = _minimum(vstep[k], _maximum(0.0, bounds[B_HI, k] - q[k]))
    free = np.ones(n)
    fixed = np.zeros(n)
    total = dq.copy()
    Jf = np.empty((m, n))
    b = np.empty(m)
    zf = np.empty(n)
    for _ in range(3):
        any_out = False
        for k in range(n):
            if total[k] < lo[k] or total[k] > hi[k]:
                any_out = True
                fixed[k] = _clip(total[k], lo[k], hi[k])
                free[k] = 0.0
        if not any_out:
            dq[:] = total
            return True
        gemv_rows(Jw, fixed, b)
        for i in range(m):
            b[i] = dx[i] - b[i]
            for k in range(n):
                Jf[i, k] = Jw[i, k] * free[k]
        for k in range(n):
            zf[k] = z[k] * free[k]
        # z * free is not the float form's zero sentinel: b keeps the (zero) posture term
        if _solve(Jf, b, zf, True, lam2, dq) < 0.0:
            return False
        ratio = -1.0
        for k in range(n):
            dq[k] *= free[k]
            s = abs(dq[k]) / vstep[k]
            ratio = _maximum(ratio, s)
        if ratio > 1.0:
            f = 1.0 / ratio
            for k in range(n):
                dq[k] *= f
        for k in range(n):
            total[k] = fixed[k] + dq[k]
    for k in range(n):
        dq[k] = _clip(total[k], lo[k], hi[k])
    return True
