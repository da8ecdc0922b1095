"""The compiled per-step loops (`robots/sim/kernels.py`) against the pure-Python forms they
replaced: the snap-fit law (`SnapFitForces.apply`, `mate_force_local`) against commit
f7cd24c's (`snapfit_float_reference`) to 1e-9 on random states covering every branch of
the law (a whole session: `test_snapfit_reference`); the joint setpoint generator bit for
bit."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from unsnap.affordance.directions import resolve_lateral_modes
from unsnap.affordance.snapfit import SnapFitMechanics, mate_force_local
from unsnap.assembly import MATERIALS, load_builtin
from unsnap.geometry.se3 import make_transform
from unsnap.robots.sim import kernels
from unsnap.robots.sim.sim import JOINT_ACCEL, SimCell
from unsnap.robots.sim.snapfits import HookState, SnapFitForces

from .snapfit_float_reference import FloatReference, assert_agrees, reference_mate_force_local
from .test_snapfit_reference import MOVING_CATCH

DEG = math.pi / 180


def _branch_mates() -> list:
    """The built-in cover's hooks, plus a self-locking one and one that breaks before it
    clears (12 % strain at full deflection, 2.5 % allowed)."""
    asm = load_builtin()
    mates = [mt for mt in asm.mates if mt.hook_part == asm.target]
    locking = replace(mates[0], name="locking", return_angle=75 * DEG)
    brittle = replace(
        mates[1], name="brittle", length=0.005, thickness=0.002, undercut=0.001,
        material=MATERIALS["ABS"], root=replace(mates[1].root, k_t=math.inf, k_r=math.inf),
    )  # fmt: skip
    assert SnapFitMechanics.from_mate(locking).self_locking
    assert SnapFitMechanics.from_mate(brittle).damaged_at_release
    return [*mates, locking, brittle]


@pytest.mark.parametrize("catch", ["catch", "wall"])
@pytest.mark.parametrize("flip", [False, True])
def test_random_states_cover_every_branch(catch: str, flip: bool) -> None:
    """Random displacements and velocities of a free hook body against a catch body moved
    by joints (state read on the python side) or welded to the world, each mate guided or
    free (and the other way round with `flip`), re-assembled every 150 steps: seat, guide,
    side stop, return face with sticking and slipping friction, self-locking, release and
    damage all occur, and the compiled law agrees with the float form throughout."""
    mates = _branch_mates()
    modes = dict(resolve_lateral_modes(load_builtin()))
    modes["locking"], modes["brittle"] = "free", "guided"
    if flip:
        modes = {k: ("free" if v == "guided" else "guided") for k, v in modes.items()}
    m = mujoco.MjModel.from_xml_string(MOVING_CATCH)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    q0 = d.qpos.copy()
    law = SnapFitForces(
        m, d, hook_body="hook", catch_body=catch, mates=mates, lateral=modes,
        T_hookbody_hookpart=make_transform(p=np.array([0.0, 0.0, -0.1])),
    )  # fmt: skip
    d_ref = mujoco.MjData(m)
    mujoco.mj_copyData(d_ref, m, d)
    ref = FloatReference(law, d_ref)
    rng = np.random.default_rng(11 + flip)
    play = law.side_play
    seen: set[str] = set()
    for step in range(900):
        if step % 150 == 0:  # assembled again: every hook engaged
            d.qpos[:] = q0
            d.qpos[0:2] += rng.normal(0, 0.01, 2)
            mujoco.mj_forward(m, d)
            mujoco.mj_copyData(d_ref, m, d)
            law.reset()
            ref.reset()
            base = d.qpos.copy()
        grow = min(1.0, 0.02 + (step % 150) / 100)
        d.qpos[:] = base
        d.qpos[2:5] += rng.normal(0, 1.5e-3 * grow, 3)
        rot = rng.normal(0, 0.02 * grow, 3)
        a = float(np.linalg.norm(rot)) or 1.0
        d.qpos[5:9] = np.r_[math.cos(a / 2), math.sin(a / 2) * rot / a]
        d.qvel[:] = rng.normal(0, 0.05, m.nv)
        d.time = 0.001 * step
        mujoco.mj_copyData(d_ref, m, d)
        law.apply()
        ref.apply()
        assert_agrees(law, ref)
        for i, (r, mech, g) in enumerate(zip(ref._u, law.mechs, law.guided, strict=True)):
            if ref._state[i] is not HookState.ENGAGED:
                continue
            us, ud, uw = r
            kind = "guided" if g else "free"
            seen.add(kind)
            if us < 0.0:
                seen.add("seat")
            if abs(uw) > play:
                seen.add("side stop")
            if mech.self_locking and us > 0.0:
                seen.add("self-locking")
            if not g and us > 0.0 and mech.sin_return * us > mech.cos_return * max(ud, 0.0):
                seen.add("face")
            if g and us > 0.0 and not mech.self_locking:
                seen.add("cammed")
        seen.update(e.state.value for e in ref.events)
    assert seen >= {
        "guided", "free", "seat", "side stop", "self-locking", "face", "cammed",
        "released", "damaged",
    }  # fmt: skip


def test_mate_force_local_is_the_float_form_to_the_bit() -> None:
    """Random arguments on every hook of `_branch_mates`, both modes, with and without a
    friction anchor: the same numbers, signs of zero included."""
    rng = np.random.default_rng(5)
    for mate in _branch_mates():
        mech = SnapFitMechanics.from_mate(mate)
        for _ in range(3000):
            us, ud, uw = rng.uniform(-1, 1, 3) * 10.0 ** rng.uniform(-7, -2, 3)
            anchor = None if rng.random() < 0.3 else float(rng.uniform(-1e-3, 3e-3))
            kw = dict(
                guided=bool(rng.random() < 0.5), stiffness=float(10.0 ** rng.uniform(4, 6)),
                friction_anchor=anchor, friction_stiffness=float(10.0 ** rng.uniform(4, 6)),
                u_w=float(uw), side_play=5e-4,
            )  # fmt: skip
            got = mate_force_local(mech, float(us), float(ud), **kw)  # type: ignore[arg-type]
            want = reference_mate_force_local(mech, float(us), float(ud), **kw)  # type: ignore[arg-type]
            assert tuple(got) == tuple(want)
            assert [math.copysign(1.0, x) for x in got] == [math.copysign(1.0, x) for x in want]


def _reference_advance(b: dict, dt: float) -> bool:
    """`_SetpointBlock.advance` of commit f7cd24c on python floats (ctrl by joint)."""
    a2, dv_max = 2.0 * JOINT_ACCEL, JOINT_ACCEL * dt
    sp, v = b["sp"].tolist(), b["v"].tolist()
    ctrl = [0.0] * len(sp)
    moving = False
    for j, (g, s, vj, vg, vm, ff) in enumerate(
        zip(b["goal"].tolist(), sp, v, b["vgoal"].tolist(), b["vmax"].tolist(), b["ff"].tolist(), strict=True)
    ):  # fmt: skip
        e = g - s
        ae = abs(e)
        brake = min(math.sqrt(a2 * ae), ae / dt)
        v_des = min(max(vg + math.copysign(brake, e), -vm), vm)
        vn = vj + min(max(v_des - vj, -dv_max), dv_max)
        step = vn * dt
        if abs(step) >= ae and vg == 0.0:
            sp[j], v[j] = g, 0.0
        else:
            sp[j], v[j] = s + step, vn
            moving = True
        ctrl[j] = sp[j] + ff * v[j]
    b["sp"][:], b["v"][:] = sp, v
    b["ctrl"][b["act"]] = ctrl
    return moving


def _bits(x: np.ndarray) -> np.ndarray:
    return np.asarray(x, dtype=np.float64).view(np.int64)


def test_the_setpoint_generator_is_the_float_form_to_the_bit() -> None:
    """Random goals, goal velocities, setpoints and speeds (far, near, at rest, exactly at
    the goal), stepped 20 times each: the same setpoints, velocities, servo commands and
    moving flag, bit for bit."""
    cell = SimCell()
    blk = cell._setpoints
    n = blk.goal.size
    rng = np.random.default_rng(3)
    for _ in range(300):
        goal = rng.normal(0, 1, n) * 10.0 ** rng.uniform(-6, 0, n)
        sp = goal + rng.normal(0, 1, n) * 10.0 ** rng.uniform(-7, -0.5, n)
        near = rng.random(n) < 0.2
        sp[near] = goal[near] + rng.normal(0, 1e-12, n)[near]  # a hair from the goal...
        at = rng.random(n) < 0.15
        sp[at] = goal[at]  # ...or on it
        v = rng.normal(0, 1, n) * (rng.random(n) < 0.7)
        vgoal = rng.normal(0, 0.5, n) * (rng.random(n) < 0.5)
        dt = float(rng.choice([1e-3, 2e-3, 5e-4]))
        ref = {
            "goal": goal.copy(), "sp": sp.copy(), "v": v.copy(), "vgoal": vgoal.copy(),
            "vmax": blk.vmax.copy(), "ff": blk.ff.copy(), "act": blk.act.copy(),
            "ctrl": cell.data.ctrl.copy(),
        }  # fmt: skip
        blk.goal[:], blk.sp[:], blk.v[:], blk.vgoal[:] = goal, sp, v, vgoal
        for _ in range(20):
            blk.moving = True
            blk.advance(dt)
            moving = _reference_advance(ref, dt)
            assert blk.moving == moving
            for key in ("sp", "v"):
                np.testing.assert_array_equal(_bits(getattr(blk, key)), _bits(ref[key]))
            np.testing.assert_array_equal(_bits(cell.data.ctrl), _bits(ref["ctrl"]))


def test_the_kernels_are_compiled_when_built_not_in_the_first_step() -> None:
    """Building a SimCell and a SnapFitForces leaves numba nothing to compile in the first
    physics step (a real-time loop would stall for it)."""
    asm = load_builtin()
    mates = [mt for mt in asm.mates if mt.hook_part == asm.target]
    m = mujoco.MjModel.from_xml_string(MOVING_CATCH)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    law = SnapFitForces(
        m, d, hook_body="hook", catch_body="wall", mates=mates,
        lateral=resolve_lateral_modes(asm),
    )  # fmt: skip
    cell = SimCell()
    before = {
        k: len(k.signatures)
        for k in (kernels.snapfit_step, kernels.advance_setpoints)  # type: ignore[attr-defined]
    }
    assert all(before.values())
    for arm in cell.arms.values():
        arm.send_joint_command(arm.read_state().q + 0.1)
    cell.step(2)
    law.apply()
    assert {k: len(k.signatures) for k in before} == before
