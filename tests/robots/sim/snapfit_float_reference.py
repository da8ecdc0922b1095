"""The snap-fit law as it was in pure Python (commit f7cd24c, before it was compiled), kept
as the reference of the compiled form: `reference_mate_force_local` is that commit's
`mate_force_local`, `FloatReference.reset` / `apply` its `SnapFitForces.reset` / `apply`,
verbatim, on their own state (python floats) and their own MjData; the law's constants
(mechanics, modes, stiffness, damping, frames, bodies) are read from the `SnapFitForces`
built at the same assembled state."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from unsnap.affordance.snapfit import LocalMateForce, SnapFitMechanics
from unsnap.robots.sim.snapfits import HookEvent, HookState, SnapFitForces, _mul, _mul_t

TOL = 1e-9


def reference_mate_force_local(
    mech: SnapFitMechanics,
    u_s: float,
    u_d: float,
    *,
    guided: bool,
    stiffness: float,
    friction_anchor: float | None = None,
    friction_stiffness: float = 0.0,
    u_w: float = 0.0,
    side_play: float = math.inf,
) -> LocalMateForce:
    """Quasi-static force of one engaged hook on its part [N] (see module docstring).

    u_s, u_d: displacement of the hook part's load point relative to its assembled place,
        along s and d, measured in the catch part's frame [m].
    guided: the part is held laterally at the mate (coupling 0): a stiff guide resists u_d
        and the tip deflection is cammed from u_s. Otherwise (coupling 1) the part's own
        lateral motion u_d deflects the hook (spring 1/C outward, stiff inward) and the
        return face is a stiff one-sided contact.
    stiffness: penalty stiffness [N/m] of the seat (u_s < 0), guide, inward stop and face.
    friction_anchor, friction_stiffness: elasto-plastic (stick-slip) friction: the face
        friction is -friction_stiffness (tangential - friction_anchor) [N], clipped to the
        Coulomb bounds; the caller moves the anchor to `tangential + friction /
        friction_stiffness` after each call (`LocalMateForce.next_anchor`). None means
        sliding outward, as in a monotone pull.
    u_w, side_play: displacement along s x d [m] and the play the catch's window leaves
        the lip that way [m]; beyond it a stiff side stop acts.

    Beyond the undercut (`released`) the caller should stop applying the law.
    """
    C = mech.compliance
    sa, ca = mech.sin_return, mech.cos_return
    mu = mech.mu
    f_s = -stiffness * u_s if u_s < 0.0 else 0.0
    over = abs(u_w) - side_play
    f_w = -math.copysign(stiffness * over, u_w) if over > 0.0 else 0.0
    if guided:
        f_d = -stiffness * u_d
        u_tip = max(u_s, 0.0) * mech.axial_travel_factor
        tangential = u_tip / ca
        if mech.self_locking:
            # the face cannot be climbed by pulling: the tip sticks, a stiff stop in s
            f_s += -stiffness * u_tip
            return LocalMateForce(f_s, f_d, 0.0, 0.0, False, 0.0, 0.0, tangential, f_w)
        lift = u_tip * sa / ca
        delta = min(lift, mech.undercut)
        released = lift >= mech.undercut
        Q = delta / C  # lateral load the beam puts on the tip
        up = mu * Q / (ca - mu * sa)  # Coulomb bound, sliding outward
        down = mu * Q / (ca + mu * sa)  # sliding inward
        f = (
            -up
            if friction_anchor is None
            else min(max(-friction_stiffness * (tangential - friction_anchor), -up), down)
        )
        N = (Q - f * sa) / ca
        f_s += -N * sa + f * ca
        f_d += N * ca + f * sa
        return LocalMateForce(
            f_s, f_d, delta, mech.strain_at(delta), released, N, f, tangential, f_w
        )

    # free: the part's lateral motion deflects the hook
    if u_d >= 0.0:
        f_d = -u_d / C
        e = u_d
    else:
        f_d = -stiffness * u_d
        e = 0.0
    released = u_d >= mech.undercut
    tangential = u_s * ca + u_d * sa
    N = 0.0
    f = 0.0
    # depth behind the return face (d = s tan a' through the assembled point); below the
    # catch's floor (u_d < 0) the floor stop acts instead, so only u_d >= 0 counts here,
    # which keeps the force continuous at the face's foot
    pen = sa * u_s - ca * max(u_d, 0.0)
    if u_s > 0.0 and pen > 0.0 and not released:
        k_face = 1.0 / (1.0 / stiffness + 1.0 / mech.k_a)
        N = k_face * pen
        bound = mu * N
        f = (
            -bound
            if friction_anchor is None
            else min(max(-friction_stiffness * (tangential - friction_anchor), -bound), bound)
        )
        f_s += -N * sa + f * ca
        f_d += N * ca + f * sa
    return LocalMateForce(f_s, f_d, e, mech.strain_at(e), released, N, f, tangential, f_w)


class FloatReference:
    """`SnapFitForces.reset` and `apply` of commit f7cd24c on `data` (a copy of the law's)."""

    def __init__(self, law: SnapFitForces, data: mujoco.MjData):
        self.model, self.data = law.model, data
        self.hook, self.catch = law.hook, law.catch
        self.mates, self.mechs, self.guided = law.mates, law.mechs, law.guided
        self.stiffness, self.friction_stiffness = law.stiffness, law.friction_stiffness
        self._c_stiff, self._c_soft, self.side_play = law._c_stiff, law._c_soft, law.side_play
        self._tip_body, self._R_body_root = law._tip_body, law._R_body_root
        self._refresh = law._refresh
        self._qfrc = np.zeros(self.model.nv)
        self.events: list[HookEvent] = []
        self.reset()

    def remove(self) -> None:
        self.data.qfrc_applied[:] -= self._qfrc
        self._qfrc[:] = 0.0

    def reset(self) -> None:
        """Take the bodies' current relative pose as assembled: every hook engaged."""
        m, d = self.model, self.data
        Rh, ph = self.hook.pose(m, d)
        Rc, pc = self.catch.pose(m, d)
        tips = self._tip_body @ Rh.T + ph
        anchor = (tips - pc) @ Rc  # (n, 3) in the catch body frame
        R_catch_mate = np.einsum("ij,njk->nik", Rc.T @ Rh, self._R_body_root)
        # per hook, as python floats (indexing them is far cheaper than numpy's): the tip in
        # the hook body frame, its assembled place in the catch body frame, and the mate
        # frame's axes (s, d, s x d) in the catch body frame, row-major (catch <- mate)
        self._hooks = [
            (tuple(t), tuple(a), tuple(R.ravel().tolist()))
            for t, a, R in zip(self._tip_body.tolist(), anchor.tolist(), R_catch_mate, strict=True)
        ]
        n = len(self.mates)
        self._state = [HookState.ENGAGED] * n
        self._engaged = n
        self._friction_anchor = [0.0] * n
        self._f_catch = [(0.0, 0.0, 0.0)] * n  # each hook's force, catch body frame [N]
        self._R_world_catch = tuple(Rc.ravel().tolist())
        self._u = [(0.0, 0.0, 0.0)] * n
        self._deflection = [0.0] * n
        self._strain = [0.0] * n
        self._peak = [0.0] * n
        self.events = []
        self.remove()

    def apply(self) -> None:
        """Evaluate every engaged hook at the current state and apply the forces.

        Every hook is evaluated in the catch body's frame, on python floats: with A = Rc^T Rh
        and b = Rc^T (ph - pc), the tip is at t = A tip + b, its displacement in the mate
        frame is u = Rm^T (t - anchor), its velocity relative to the catch is
        Rc^T (vh - vc) + (Rc^T wh) x (t - b) - (Rc^T wc) x t, and the force goes back to
        the world through Rm and Rc once for the sum (rotations keep cross products)."""
        if not self._engaged:
            if self._qfrc.any():
                self.remove()
                self._f_catch = [(0.0, 0.0, 0.0)] * len(self.mates)
            return
        m, d = self.model, self.data
        if self._refresh:
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
        h00, h01, h02, h10, h11, h12, h20, h21, h22, phx, phy, phz, vhx, vhy, vhz, whx, why, whz = (
            self.hook.state(m, d)
        )
        c00, c01, c02, c10, c11, c12, c20, c21, c22, pcx, pcy, pcz, vcx, vcy, vcz, wcx, wcy, wcz = (
            self.catch.state(m, d)
        )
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
        Rc = (c00, c01, c02, c10, c11, c12, c20, c21, c22)
        bx, by, bz = _mul_t(Rc, phx - pcx, phy - pcy, phz - pcz)
        vx0, vy0, vz0 = _mul_t(Rc, vhx - vcx, vhy - vcy, vhz - vcz)
        ohx, ohy, ohz = _mul_t(Rc, whx, why, whz)
        ocx, ocy, ocz = _mul_t(Rc, wcx, wcy, wcz)

        k, kf, cs, play = self.stiffness, self.friction_stiffness, self._c_stiff, self.side_play
        state, anchors, f_catch, us_, peak = (
            self._state,
            self._friction_anchor,
            self._f_catch,
            self._u,
            self._peak,
        )
        Fx = Fy = Fz = 0.0  # the sum, and the torques about the hook and catch origins
        thx = thy = thz = tcx = tcy = tcz = 0.0
        for i, ((tbx, tby, tbz), (ax, ay, az), R) in enumerate(self._hooks):
            tx = a00 * tbx + a01 * tby + a02 * tbz + bx
            ty = a10 * tbx + a11 * tby + a12 * tbz + by
            tz = a20 * tbx + a21 * tby + a22 * tbz + bz
            m00, m01, m02, m10, m11, m12, m20, m21, m22 = R
            ex, ey, ez = tx - ax, ty - ay, tz - az
            us = m00 * ex + m10 * ey + m20 * ez
            ud = m01 * ex + m11 * ey + m21 * ez
            uw = m02 * ex + m12 * ey + m22 * ez
            us_[i] = (us, ud, uw)
            if state[i] is not HookState.ENGAGED:
                continue
            rx, ry, rz = tx - bx, ty - by, tz - bz
            ex = vx0 + (ohy * rz - ohz * ry) - (ocy * tz - ocz * ty)
            ey = vy0 + (ohz * rx - ohx * rz) - (ocz * tx - ocx * tz)
            ez = vz0 + (ohx * ry - ohy * rx) - (ocx * ty - ocy * tx)
            vs = m00 * ex + m10 * ey + m20 * ez
            vd = m01 * ex + m11 * ey + m21 * ez
            vw = m02 * ex + m12 * ey + m22 * ez
            mech, guided = self.mechs[i], self.guided[i]
            lf = reference_mate_force_local(
                mech,
                us,
                ud,
                guided=guided,
                stiffness=k,
                friction_anchor=anchors[i],
                friction_stiffness=kf,
                u_w=uw,
                side_play=play,
            )
            self._deflection[i], self._strain[i] = lf.deflection, lf.strain
            if lf.strain > mech.permissible_strain or lf.released:
                new = (
                    HookState.DAMAGED if lf.strain > mech.permissible_strain else HookState.RELEASED
                )
                state[i] = new
                self._engaged -= 1
                fx, fy, fz = f_catch[i]
                last = math.sqrt(fx * fx + fy * fy + fz * fz)
                self.events.append(
                    HookEvent(float(d.time), self.mates[i].name, new, last, lf.strain)
                )
                f_catch[i] = (0.0, 0.0, 0.0)
                continue
            anchors[i] = lf.next_anchor(kf)
            c_soft = self._c_soft[i]
            fs = lf.f_s - c_soft * vs
            fd = lf.f_d - c_soft * vd
            fw = lf.f_w
            if us < 0.0:
                fs -= cs * vs
            if guided or ud < 0.0:
                fd -= cs * vd
            if abs(uw) > play:
                fw -= cs * vw
            if lf.normal > 0.0 and not guided:
                n_s, n_d = -mech.sin_return, mech.cos_return
                vn = vs * n_s + vd * n_d
                fs -= cs * vn * n_s
                fd -= cs * vn * n_d
            fx = m00 * fs + m01 * fd + m02 * fw
            fy = m10 * fs + m11 * fd + m12 * fw
            fz = m20 * fs + m21 * fd + m22 * fw
            f_catch[i] = (fx, fy, fz)
            f = math.sqrt(fx * fx + fy * fy + fz * fz)
            if f > peak[i]:
                peak[i] = f
            Fx, Fy, Fz = Fx + fx, Fy + fy, Fz + fz
            thx += ry * fz - rz * fy
            thy += rz * fx - rx * fz
            thz += rx * fy - ry * fx
            tcx += ty * fz - tz * fy
            tcy += tz * fx - tx * fz
            tcz += tx * fy - ty * fx
        self._R_world_catch = Rc
        # to the world: F, the hook's torque (about its origin) and the catch's
        Fw, Th, Tc = _mul(Rc, Fx, Fy, Fz), _mul(Rc, thx, thy, thz), _mul(Rc, tcx, tcy, tcz)
        qfrc = self._qfrc
        d.qfrc_applied[:] -= qfrc
        qfrc[:] = 0.0
        self.hook.push_floats(
            m, d, (h00, h01, h02, h10, h11, h12, h20, h21, h22), (phx, phy, phz), Fw, Th, qfrc, 1.0
        )
        self.catch.push_floats(m, d, Rc, (pcx, pcy, pcz), Fw, Tc, qfrc, -1.0)
        d.qfrc_applied[:] += qfrc


def assert_agrees(law: SnapFitForces, ref: FloatReference) -> None:
    """Everything the law exposes equals the reference's, to TOL."""
    np.testing.assert_allclose(law._qfrc, ref._qfrc, rtol=0, atol=TOL)
    np.testing.assert_allclose(law.data.qfrc_applied, ref.data.qfrc_applied, rtol=0, atol=TOL)
    R = np.array(ref._R_world_catch).reshape(3, 3)
    np.testing.assert_allclose(
        law.force_world_per_hook, np.array(ref._f_catch) @ R.T, rtol=0, atol=TOL
    )
    x, y, z = (sum(f[j] for f in ref._f_catch) for j in range(3))
    np.testing.assert_allclose(
        law.total_force_world_floats, _mul(ref._R_world_catch, x, y, z), rtol=0, atol=TOL
    )
    assert list(law.states.values()) == ref._state
    np.testing.assert_allclose(law.friction_anchors, ref._friction_anchor, rtol=0, atol=TOL)
    readings = law.readings()
    for i, r in enumerate(readings):
        np.testing.assert_allclose(r.displacement, ref._u[i], rtol=0, atol=TOL)
        assert abs(r.deflection - ref._deflection[i]) <= TOL
        assert abs(r.strain - ref._strain[i]) <= TOL
        assert abs(r.peak_force - ref._peak[i]) <= TOL
    got = [(e.time, e.mate, e.state, e.force, e.strain) for e in law.events]
    want = [(e.time, e.mate, e.state, e.force, e.strain) for e in ref.events]
    assert [g[:3] for g in got] == [w[:3] for w in want]
    np.testing.assert_allclose([g[3:] for g in got], [w[3:] for w in want], rtol=0, atol=TOL)
