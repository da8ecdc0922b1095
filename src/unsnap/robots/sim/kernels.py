"""The compiled per-physics-step loops of the sim: the snap-fit hooks of one body pair
(`SnapFitForces.apply`) and the joint setpoint generator (`SimCell`'s servos).

Both run once per 1 ms step, so they are compiled (`unsnap.compiled`):
the hook loop calls the same `mate_force_core` as the affordance. Their state lives in
arrays that the owning objects make once; the column layouts are named here.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from unsnap.affordance.snapfit import SnapFitMechanics, mate_force_core
from unsnap.compiled import compiled, compiled_calling

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# ---- per hook constants, `law` (n, LAW_COLS)
LAW_MECH = 0  # SnapFitMechanics.law_numbers, 11 columns (self_locking as 0 / 1)
LAW_PERMISSIBLE = 11  # permissible strain [-]
LAW_C_SOFT = 12  # damping of the hook's own spring [N s/m]
LAW_GUIDED = 13  # 1: guided, 0: free
LAW_TIP = 14  # (3) the tip in the hook body frame [m]
LAW_ANCHOR = 17  # (3) its assembled place in the catch body frame [m] (set by reset)
LAW_R = 20  # (9) mate axes (s, d, s x d) in the catch body frame, row-major (catch <- mate)
LAW_COLS = 29

# ---- per hook state, `hooks` (n, HOOK_COLS)
HOOK_STATE = 0  # STATE_ENGAGED / RELEASED / DAMAGED
HOOK_ANCHOR = 1  # friction anchor [m]
HOOK_F = 2  # (3) force of the catch on the hook, catch body frame [N]
HOOK_U = 5  # (3) displacement (s, d, s x d) [m]
HOOK_DEFLECTION = 8  # [m]
HOOK_STRAIN = 9  # [-]
HOOK_PEAK = 10  # largest force magnitude while engaged [N]
HOOK_LAST = 11  # force magnitude just before the hook let go [N]
HOOK_COLS = 12
STATE_ENGAGED, STATE_RELEASED, STATE_DAMAGED = 0.0, 1.0, 2.0

# ---- how each body's state is read, `bodies` (2, 4): hook row 0, catch row 1
BODY_FREE, BODY_STATIC, BODY_GIVEN = 0, 1, 2  # from qpos/qvel; xmat/xpos at rest; `given`
# columns: kind, body id, qpos address, dof address

# ---- `out` (OUT_COLS): what the step leaves for the caller
OUT_F = 0  # (3) net force on the hook body, world [N]
OUT_TH = 3  # (3) its torque about the hook body's origin, world [N m]
OUT_TC = 6  # (3) the torque about the catch body's origin, world [N m]
OUT_RH = 9  # (9) R_world_hook, row-major
OUT_PH = 18  # (3) hook body origin, world [m]
OUT_RC = 21  # (9) R_world_catch, row-major
OUT_PC = 30  # (3) catch body origin, world [m]
OUT_COLS = 33


def law_row(mech: SnapFitMechanics, *, guided: bool, c_soft: float) -> list[float]:
    """The constant part of a `law` row (up to LAW_TIP) of one hook."""
    row = [float(x) for x in mech.law_numbers]
    return [*row, mech.permissible_strain, c_soft, 1.0 if guided else 0.0]


@compiled
def _body_state(body: I64, qpos: F64, qvel: F64, xmat: F64, xpos: F64, given: F64, s: F64) -> bool:
    """R_world_body row-major (9), origin (3), linear and angular velocity (3 + 3), world,
    into s (18,); False where a free body's quaternion is not a rotation."""
    kind, bid, qa, da = body[0], body[1], body[2], body[3]
    if kind == BODY_FREE:
        x, y, z = qpos[qa], qpos[qa + 1], qpos[qa + 2]
        qw, qx, qy, qz = qpos[qa + 3], qpos[qa + 4], qpos[qa + 5], qpos[qa + 6]
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        if not math.isfinite(n) or n < 1e-12:
            return False
        qw, qx, qy, qz = qw / n, qx / n, qy / n, qz / n
        r00 = 1 - 2 * (qy * qy + qz * qz)
        r01 = 2 * (qx * qy - qw * qz)
        r02 = 2 * (qx * qz + qw * qy)
        r10 = 2 * (qx * qy + qw * qz)
        r11 = 1 - 2 * (qx * qx + qz * qz)
        r12 = 2 * (qy * qz - qw * qx)
        r20 = 2 * (qx * qz - qw * qy)
        r21 = 2 * (qy * qz + qw * qx)
        r22 = 1 - 2 * (qx * qx + qy * qy)
        lx, ly, lz = qvel[da + 3], qvel[da + 4], qvel[da + 5]
        s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7], s[8] = (
            r00, r01, r02, r10, r11, r12, r20, r21, r22,
        )  # fmt: skip
        s[9], s[10], s[11] = x, y, z
        s[12], s[13], s[14] = qvel[da], qvel[da + 1], qvel[da + 2]
        s[15] = r00 * lx + r01 * ly + r02 * lz
        s[16] = r10 * lx + r11 * ly + r12 * lz
        s[17] = r20 * lx + r21 * ly + r22 * lz
    elif kind == BODY_STATIC:
        for j in range(9):
            s[j] = xmat[bid, j]
        for j in range(3):
            s[9 + j] = xpos[bid, j]
        for j in range(12, 18):
            s[j] = 0.0
    else:
        for j in range(18):
            s[j] = given[j]
    return True


@compiled_calling(mate_force_core)
def snapfit_step(
    law: F64,
    hooks: F64,
    bodies: I64,
    consts: F64,
    qpos: F64,
    qvel: F64,
    xmat: F64,
    xpos: F64,
    given: F64,
    qfrc_applied: F64,
    qfrc: F64,
    out: F64,
) -> int:
    """One evaluation of every engaged hook (`SnapFitForces.apply`; see its docstring).

    consts: stiffness, friction stiffness, penalty damping, side play; given (2, 18): the
    state of a BODY_GIVEN body (hook row 0, catch row 1). Updates `hooks` and `out`, takes
    the previous `qfrc` out of `qfrc_applied` and puts the free bodies' new share in `qfrc`
    (a body that is neither free nor static is the caller's to push), adding `qfrc` back to
    `qfrc_applied` when both bodies are free or static.
    Returns how many hooks let go (their STATE changed), or -1 / -2 where the hook / catch
    body's orientation is invalid (then nothing changed)."""
    hs = np.empty(18)
    cs_ = np.empty(18)
    if not _body_state(bodies[0], qpos, qvel, xmat, xpos, given[0], hs):
        return -1
    if not _body_state(bodies[1], qpos, qvel, xmat, xpos, given[1], cs_):
        return -2
    h00, h01, h02, h10, h11, h12, h20, h21, h22 = (
        hs[0], hs[1], hs[2], hs[3], hs[4], hs[5], hs[6], hs[7], hs[8],
    )  # fmt: skip
    phx, phy, phz, vhx, vhy, vhz, whx, why, whz = (
        hs[9], hs[10], hs[11], hs[12], hs[13], hs[14], hs[15], hs[16], hs[17],
    )  # fmt: skip
    c00, c01, c02, c10, c11, c12, c20, c21, c22 = (
        cs_[0], cs_[1], cs_[2], cs_[3], cs_[4], cs_[5], cs_[6], cs_[7], cs_[8],
    )  # fmt: skip
    pcx, pcy, pcz, vcx, vcy, vcz, wcx, wcy, wcz = (
        cs_[9], cs_[10], cs_[11], cs_[12], cs_[13], cs_[14], cs_[15], cs_[16], cs_[17],
    )  # fmt: skip
    # A = Rc^T Rh (catch <- hook body)
    a00 = c00 * h00 + c10 * h10 + c20 * h20
    a01 = c00 * h01 + c10 * h11 + c20 * h21
    a02 = c00 * h02 + c10 * h12 + c20 * h22
    a10 = c01 * h00 + c11 * h10 + c21 * h20
    a11 = c01 * h01 + c11 * h11 + c21 * h21
    a12 = c01 * h02 + c11 * h12 + c21 * h22
    a20 = c02 * h00 + c12 * h10 + c22 * h20
    a21 = c02 * h01 + c12 * h11 + c22 * h21
    a22 = c02 * h02 + c12 * h12 + c22 * h22
    # Rc^T of (ph - pc), of (vh - vc), of wh and of wc
    dx, dy, dz = phx - pcx, phy - pcy, phz - pcz
    bx = c00 * dx + c10 * dy + c20 * dz
    by = c01 * dx + c11 * dy + c21 * dz
    bz = c02 * dx + c12 * dy + c22 * dz
    dx, dy, dz = vhx - vcx, vhy - vcy, vhz - vcz
    vx0 = c00 * dx + c10 * dy + c20 * dz
    vy0 = c01 * dx + c11 * dy + c21 * dz
    vz0 = c02 * dx + c12 * dy + c22 * dz
    ohx = c00 * whx + c10 * why + c20 * whz
    ohy = c01 * whx + c11 * why + c21 * whz
    ohz = c02 * whx + c12 * why + c22 * whz
    ocx = c00 * wcx + c10 * wcy + c20 * wcz
    ocy = c01 * wcx + c11 * wcy + c21 * wcz
    ocz = c02 * wcx + c12 * wcy + c22 * wcz

    k, kf, cs, play = consts[0], consts[1], consts[2], consts[3]
    let_go = 0
    Fx = Fy = Fz = 0.0  # the sum, and the torques about the hook and catch origins
    thx = thy = thz = tcx = tcy = tcz = 0.0
    for i in range(law.shape[0]):
        p = law[i]
        h = hooks[i]
        tbx, tby, tbz = p[LAW_TIP], p[LAW_TIP + 1], p[LAW_TIP + 2]
        tx = a00 * tbx + a01 * tby + a02 * tbz + bx
        ty = a10 * tbx + a11 * tby + a12 * tbz + by
        tz = a20 * tbx + a21 * tby + a22 * tbz + bz
        m00, m01, m02 = p[LAW_R], p[LAW_R + 1], p[LAW_R + 2]
        m10, m11, m12 = p[LAW_R + 3], p[LAW_R + 4], p[LAW_R + 5]
        m20, m21, m22 = p[LAW_R + 6], p[LAW_R + 7], p[LAW_R + 8]
        ex, ey, ez = tx - p[LAW_ANCHOR], ty - p[LAW_ANCHOR + 1], tz - p[LAW_ANCHOR + 2]
        us = m00 * ex + m10 * ey + m20 * ez
        ud = m01 * ex + m11 * ey + m21 * ez
        uw = m02 * ex + m12 * ey + m22 * ez
        h[HOOK_U], h[HOOK_U + 1], h[HOOK_U + 2] = us, ud, uw
        if h[HOOK_STATE] != STATE_ENGAGED:
            continue
        rx, ry, rz = tx - bx, ty - by, tz - bz
        ex = vx0 + (ohy * rz - ohz * ry) - (ocy * tz - ocz * ty)
        ey = vy0 + (ohz * rx - ohx * rz) - (ocz * tx - ocx * tz)
        ez = vz0 + (ohx * ry - ohy * rx) - (ocx * ty - ocy * tx)
        vs = m00 * ex + m10 * ey + m20 * ez
        vd = m01 * ex + m11 * ey + m21 * ez
        vw = m02 * ex + m12 * ey + m22 * ez
        guided = p[LAW_GUIDED] != 0.0
        sa, ca = p[LAW_MECH + 1], p[LAW_MECH + 2]
        f_s, f_d, deflection, strain, released, normal, friction, tangential, f_w = (
            mate_force_core(
                p[LAW_MECH], sa, ca, p[LAW_MECH + 3], p[LAW_MECH + 4], p[LAW_MECH + 5] != 0.0,
                p[LAW_MECH + 6], p[LAW_MECH + 7], p[LAW_MECH + 8], p[LAW_MECH + 9],
                p[LAW_MECH + 10], us, ud, guided, k, True, h[HOOK_ANCHOR], kf, uw, play,
            )
        )  # fmt: skip
        h[HOOK_DEFLECTION], h[HOOK_STRAIN] = deflection, strain
        damaged = strain > p[LAW_PERMISSIBLE]
        if damaged or released:
            h[HOOK_STATE] = STATE_DAMAGED if damaged else STATE_RELEASED
            let_go += 1
            fx, fy, fz = h[HOOK_F], h[HOOK_F + 1], h[HOOK_F + 2]
            h[HOOK_LAST] = math.sqrt(fx * fx + fy * fy + fz * fz)
            h[HOOK_F], h[HOOK_F + 1], h[HOOK_F + 2] = 0.0, 0.0, 0.0
            continue
        # LocalMateForce.next_anchor
        h[HOOK_ANCHOR] = tangential if kf <= 0.0 else tangential + friction / kf
        c_soft = p[LAW_C_SOFT]
        fs = f_s - c_soft * vs
        fd = f_d - c_soft * vd
        fw = f_w
        if us < 0.0:
            fs -= cs * vs
        if guided or ud < 0.0:
            fd -= cs * vd
        if abs(uw) > play:
            fw -= cs * vw
        if normal > 0.0 and not guided:
            n_s, n_d = -sa, ca
            vn = vs * n_s + vd * n_d
            fs -= cs * vn * n_s
            fd -= cs * vn * n_d
        fx = m00 * fs + m01 * fd + m02 * fw
        fy = m10 * fs + m11 * fd + m12 * fw
        fz = m20 * fs + m21 * fd + m22 * fw
        h[HOOK_F], h[HOOK_F + 1], h[HOOK_F + 2] = fx, fy, fz
        f = math.sqrt(fx * fx + fy * fy + fz * fz)
        if f > h[HOOK_PEAK]:
            h[HOOK_PEAK] = f
        Fx, Fy, Fz = Fx + fx, Fy + fy, Fz + fz
        thx += ry * fz - rz * fy
        thy += rz * fx - rx * fz
        thz += rx * fy - ry * fx
        tcx += ty * fz - tz * fy
        tcy += tz * fx - tx * fz
        tcz += tx * fy - ty * fx
    # to the world: F, the hook's torque (about its origin) and the catch's
    out[OUT_F] = c00 * Fx + c01 * Fy + c02 * Fz
    out[OUT_F + 1] = c10 * Fx + c11 * Fy + c12 * Fz
    out[OUT_F + 2] = c20 * Fx + c21 * Fy + c22 * Fz
    out[OUT_TH] = c00 * thx + c01 * thy + c02 * thz
    out[OUT_TH + 1] = c10 * thx + c11 * thy + c12 * thz
    out[OUT_TH + 2] = c20 * thx + c21 * thy + c22 * thz
    out[OUT_TC] = c00 * tcx + c01 * tcy + c02 * tcz
    out[OUT_TC + 1] = c10 * tcx + c11 * tcy + c12 * tcz
    out[OUT_TC + 2] = c20 * tcx + c21 * tcy + c22 * tcz
    for j in range(9):
        out[OUT_RH + j] = hs[j]
        out[OUT_RC + j] = cs_[j]
    for j in range(3):
        out[OUT_PH + j] = hs[9 + j]
        out[OUT_PC + j] = cs_[9 + j]
    for j in range(qfrc.shape[0]):
        qfrc_applied[j] -= qfrc[j]
        qfrc[j] = 0.0
    _push_free(bodies[0], hs, out[OUT_F : OUT_F + 3], out[OUT_TH : OUT_TH + 3], qfrc, 1.0)
    _push_free(bodies[1], cs_, out[OUT_F : OUT_F + 3], out[OUT_TC : OUT_TC + 3], qfrc, -1.0)
    if bodies[0, 0] != BODY_GIVEN and bodies[1, 0] != BODY_GIVEN:
        for j in range(qfrc.shape[0]):
            qfrc_applied[j] += qfrc[j]
    return let_go


@compiled
def _push_free(body: I64, s: F64, force: F64, torque: F64, qfrc: F64, sign: float) -> None:
    """sign * (force, torque about the origin) on a free body's dofs (its torque in the
    body frame: R^T torque, R = s[0:9] row-major); nothing for any other body."""
    if body[0] != BODY_FREE:
        return
    a = body[3]
    tx, ty, tz = torque[0], torque[1], torque[2]
    lx = s[0] * tx + s[3] * ty + s[6] * tz
    ly = s[1] * tx + s[4] * ty + s[7] * tz
    lz = s[2] * tx + s[5] * ty + s[8] * tz
    qfrc[a] += sign * force[0]
    qfrc[a + 1] += sign * force[1]
    qfrc[a + 2] += sign * force[2]
    qfrc[a + 3] += sign * lx
    qfrc[a + 4] += sign * ly
    qfrc[a + 5] += sign * lz


@compiled
def advance_setpoints(
    goal: F64,
    sp: F64,
    v: F64,
    vgoal: F64,
    vmax: F64,
    ff: F64,
    act: I64,
    ctrl: F64,
    dt: float,
    accel: float,
) -> bool:
    """One step of the joint setpoints (`sim._SetpointBlock`): per joint, the setpoint
    velocity moves toward the goal's velocity plus the fastest speed from which it can
    still stop at the goal, sqrt(2 accel |e|), capped at vmax, by at most accel dt; the
    servo command ctrl[act] = setpoint + ff * its velocity. Returns whether any joint is
    still moving."""
    a2, dv_max = 2.0 * accel, accel * dt
    moving = False
    for j in range(goal.shape[0]):
        g, s, vj, vg, vm = goal[j], sp[j], v[j], vgoal[j], vmax[j]
        e = g - s
        ae = abs(e)
        brake = min(math.sqrt(a2 * ae), ae / dt)
        v_des = min(max(vg + math.copysign(brake, e), -vm), vm)
        vn = vj + min(max(v_des - vj, -dv_max), dv_max)
        step = vn * dt
        # Arrive (and stop) only at a goal that is itself at rest.
        if abs(step) >= ae and vg == 0.0:
            sp[j], v[j] = g, 0.0
        else:
            sp[j], v[j] = s + step, vn
            moving = True
        ctrl[act[j]] = sp[j] + ff[j] * v[j]
    return moving
