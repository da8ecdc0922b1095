"""The snap-fit law (`SnapFitForces.apply`) against the numpy form of commit 564a654 (kept
here as the reference): the same generalized forces, hook forces, states and events to
1e-9 on the states of a whole simulated session and on random states of bodies that are
free, welded to the world or moved by joints. The session also checks the compiled law
against the float form of commit f7cd24c (`snapfit_float_reference`, and `test_kernels`)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from unsnap.affordance.directions import resolve_lateral_modes
from unsnap.affordance.snapfit import mate_force_local
from unsnap.assembly import load_builtin
from unsnap.geometry.se3 import make_transform
from unsnap.robots.sim.snapfits import HookState, SnapFitForces

from .snapfit_float_reference import FloatReference, assert_agrees

TOL = 1e-9


def _skew(w: np.ndarray) -> np.ndarray:
    x, y, z = w
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _push(body, m, d, R, p, force, torque, qfrc) -> None:
    if body.static:
        return
    if body.free:
        qfrc[body.dadr : body.dadr + 3] += force
        qfrc[body.dadr + 3 : body.dadr + 6] += R.T @ torque
        return
    mujoco.mj_applyFT(m, d, force, torque, p, body.id, qfrc)


class Reference:
    """The numpy snap-fit step of commit 564a654, on its own MjData; the law's constants
    (mechanics, modes, stiffness, damping, frames) are read from `law`, built at the same
    assembled state."""

    def __init__(self, law: SnapFitForces, data: mujoco.MjData):
        self.law, self.data = law, data
        m = law.model
        Rh, ph = law.hook.pose(m, data)
        Rc, pc = law.catch.pose(m, data)
        tips = law._tip_body @ Rh.T + ph
        self.anchor = (tips - pc) @ Rc
        self.R_catch_mate = np.einsum("ij,njk->nik", Rc.T @ Rh, law._R_body_root)
        n = len(law.mates)
        self.state = [HookState.ENGAGED] * n
        self.friction_anchor = [0.0] * n
        self.force_world = np.zeros((n, 3))
        self.peak = np.zeros(n)
        self.qfrc = np.zeros(m.nv)
        self.events: list[tuple[str, HookState, float, float]] = []

    def apply(self) -> None:
        law, m, d = self.law, self.law.model, self.data
        if law._refresh:
            mujoco.mj_kinematics(m, d)
            mujoco.mj_comPos(m, d)
        Rh, ph = law.hook.pose(m, d)
        Rc, pc = law.catch.pose(m, d)
        vh, wh = law.hook.velocity(m, d, Rh)
        vc, wc = law.catch.velocity(m, d, Rc)
        tips = law._tip_body @ Rh.T + ph
        r_h, r_c = tips - ph, tips - pc
        R_wm = np.matmul(Rc, self.R_catch_mate)
        vel = (vh - vc) + r_h @ _skew(wh).T - r_c @ _skew(wc).T
        diff = tips - (self.anchor @ Rc.T + pc)
        U = np.einsum("nji,nj->ni", R_wm, diff)
        V = np.einsum("nji,nj->ni", R_wm, vel)
        n = len(law.mates)
        forces = np.zeros((n, 3))
        F, th, tc = np.zeros(3), np.zeros(3), np.zeros(3)
        k, kf, cs = law.stiffness, law.friction_stiffness, law._c_stiff
        for i in range(n):
            if self.state[i] is not HookState.ENGAGED:
                continue
            mech, guided = law.mechs[i], law.guided[i]
            us, ud, uw = U[i]
            vs, vd, vw = V[i]
            lf = mate_force_local(
                mech, us, ud, guided=guided, stiffness=k,
                friction_anchor=self.friction_anchor[i], friction_stiffness=kf,
                u_w=uw, side_play=law.side_play,
            )  # fmt: skip
            if lf.strain > mech.permissible_strain or lf.released:
                state = (
                    HookState.DAMAGED if lf.strain > mech.permissible_strain else HookState.RELEASED
                )
                self.state[i] = state
                last = float(np.linalg.norm(self.force_world[i]))
                self.events.append((law.mates[i].name, state, last, lf.strain))
                continue
            self.friction_anchor[i] = lf.next_anchor(kf)
            c_soft = law._c_soft[i]
            fs, fd, fw = lf.f_s - c_soft * vs, lf.f_d - c_soft * vd, lf.f_w
            if us < 0.0:
                fs -= cs * vs
            if guided or ud < 0.0:
                fd -= cs * vd
            if abs(uw) > law.side_play:
                fw -= cs * vw
            if lf.normal > 0.0 and not guided:
                n_s, n_d = -mech.sin_return, mech.cos_return
                vn = vs * n_s + vd * n_d
                fs -= cs * vn * n_s
                fd -= cs * vn * n_d
            f = R_wm[i] @ np.array([fs, fd, fw])
            forces[i] = f
            self.peak[i] = max(self.peak[i], float(np.linalg.norm(f)))
            F += f
            th += np.cross(r_h[i], f)
            tc += np.cross(r_c[i], f)
        self.force_world = forces
        self.qfrc[:] = 0.0
        _push(law.hook, m, d, Rh, ph, F, th, self.qfrc)
        _push(law.catch, m, d, Rc, pc, -F, -tc, self.qfrc)


def _agree(law: SnapFitForces, ref: Reference) -> None:
    np.testing.assert_allclose(law._qfrc, ref.qfrc, rtol=0, atol=TOL)
    np.testing.assert_allclose(law.force_world_per_hook, ref.force_world, rtol=0, atol=TOL)
    np.testing.assert_allclose([r.peak_force for r in law.readings()], ref.peak, rtol=0, atol=TOL)
    assert list(law.states.values()) == ref.state
    np.testing.assert_allclose(law.friction_anchors, ref.friction_anchor, rtol=0, atol=TOL)
    got = [(e.mate, e.state, e.force, e.strain) for e in law.events]
    assert [g[:2] for g in got] == [r[:2] for r in ref.events]
    np.testing.assert_allclose([g[2:] for g in got], [r[2:] for r in ref.events], atol=TOL)


def test_a_whole_session_gives_the_reference_forces_at_every_step() -> None:
    """Every physics step of a proposed-method session to the cover's release: the law's
    contribution to qfrc_applied, each hook's force, peak, state, friction anchor and
    events equal the numpy form's and the float form's, each on a copy of the same state
    (the float form's to the bit: the same IEEE operations in the same order)."""
    from unsnap.teleop.build import build_session
    from unsnap.teleop.session_config import SessionConfig

    s = build_session(SessionConfig(timeout=16.0), seed=1)
    cell = s.cell
    (law,) = [h for h in cell._hooks if isinstance(h, SnapFitForces)]
    ref_data = mujoco.MjData(cell.model)
    mujoco.mj_copyData(ref_data, cell.model, cell.data)
    ref = Reference(law, ref_data)
    float_data = mujoco.MjData(cell.model)
    mujoco.mj_copyData(float_data, cell.model, cell.data)
    float_ref = FloatReference(law, float_data)
    worst = [0.0, 0.0]

    def both(c: object) -> None:
        mujoco.mj_copyData(ref_data, cell.model, cell.data)
        mujoco.mj_copyData(float_data, cell.model, cell.data)
        ref.apply()
        float_ref.apply()
        law.apply()
        worst[0] = max(worst[0], float(np.abs(law._qfrc - ref.qfrc).max()))
        worst[1] = max(worst[1], float(np.abs(law._qfrc - float_ref._qfrc).max()))
        _agree(law, ref)
        assert_agrees(law, float_ref)

    cell._hooks[:] = [both if h is law else h for h in cell._hooks]
    while not s.phase.terminal and not law.all_released:
        s.tick()
    assert law.all_released and not law.any_damaged  # the comparison covered the release
    assert [e.state for e in law.events] == [HookState.RELEASED] * len(law.mates)
    assert max(ref.peak) > 10.0  # the hooks carried load: the comparison is not of zeros
    assert worst[0] < TOL
    assert worst[1] == 0.0


MOVING_CATCH = """
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <body name="base" pos="0 0 0.05">
      <joint name="slide" type="slide" axis="1 0.3 0"/>
      <joint name="hinge" type="hinge" axis="0.2 0 1"/>
      <inertial pos="0.01 0 0" mass="2" diaginertia="0.02 0.02 0.02"/>
      <body name="catch" pos="0.02 -0.01 0.01" euler="5 -3 20">
        <inertial pos="0 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
      </body>
    </body>
    <body name="hook" pos="0 0 0.2">
      <freejoint/>
      <inertial pos="0 0 0" mass="0.5" diaginertia="0.002 0.002 0.002"/>
    </body>
    <body name="wall" pos="0 0 -0.3" euler="10 0 0"/>
  </worldbody>
</mujoco>
"""


@pytest.mark.parametrize("catch", ["catch", "wall"])
def test_random_states_give_the_reference_forces(catch: str) -> None:
    """The builtin cover's seven hooks between a free hook body and a catch body moved by
    a slide and a hinge (its pose from the kinematics), or welded to the world: random
    displacements (up to 3 mm, past the undercuts) and velocities, in sequence so that the
    friction anchors and the releases evolve."""
    asm = load_builtin()
    modes = resolve_lateral_modes(asm)
    mates = [mt for mt in asm.mates if mt.hook_part == asm.target]
    m = mujoco.MjModel.from_xml_string(MOVING_CATCH)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    law = SnapFitForces(
        m, d, hook_body="hook", catch_body=catch, mates=mates, lateral=modes,
        T_hookbody_hookpart=make_transform(p=np.array([0.0, 0.0, -0.1])),
    )  # fmt: skip
    assert law._refresh == (catch == "catch")
    d_ref = mujoco.MjData(m)
    mujoco.mj_copyData(d_ref, m, d)
    ref = Reference(law, d_ref)
    rng = np.random.default_rng(7)
    q0 = d.qpos.copy()
    loaded = 0
    for step in range(600):
        # never exactly the assembled pose: there the one-sided dampers switch on the sign
        # of a displacement of 1e-17 m, which rounding decides
        grow = min(1.0, 0.05 + step / 400)
        d.qpos[:] = q0
        d.qpos[0:2] += rng.normal(0, 0.01, 2)  # the catch's slide and hinge
        d.qpos[2:5] += rng.normal(0, 1.5e-3 * grow, 3)
        rot = rng.normal(0, 0.02 * grow, 3)
        w = math.cos(np.linalg.norm(rot) / 2)
        d.qpos[5:9] = np.r_[w, np.sin(np.linalg.norm(rot) / 2) * rot / (np.linalg.norm(rot) or 1)]
        d.qvel[:] = rng.normal(0, 0.05, m.nv)
        mujoco.mj_copyData(d_ref, m, d)
        law.apply()
        ref.apply()
        _agree(law, ref)
        loaded += int(np.abs(ref.force_world).max() > 1.0)
    assert loaded > 100  # most states load the hooks
    assert any(s is not HookState.ENGAGED for s in law._state)  # and some let go
