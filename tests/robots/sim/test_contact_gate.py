"""The contact gate: MuJoCo's collision test between two bodies skipped only while they
cannot touch, so the physics is the same, bit for bit."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.robots.sim.cell import disarm_exclusions
from unsnap.robots.sim.contact_gate import ContactGate

# Two free boxes, B 1 mm above A and drifting down onto it (gravity off, B pushed down by a
# constant force), plus a box welded to the world.
TWO_BOXES = """
<mujoco>
  <option timestep="0.001" gravity="0 0 0"/>
  <worldbody>
    <geom name="ground" type="box" size="1 1 0.01" pos="0 0 -0.5"/>
    <body name="a" pos="0 0 0"><freejoint/><geom type="box" size="0.05 0.05 0.02" mass="1"/></body>
    <body name="b" pos="0.01 0 0.041" euler="0 0 10">
      <freejoint/><geom type="box" size="0.03 0.03 0.02" mass="0.5"/>
      <geom type="sphere" size="0.01" pos="0 0 0.03" mass="0.1"/>
    </body>
    <body name="fixed" pos="0.5 0 0"><geom type="box" size="0.01 0.01 0.01"/></body>
  </worldbody>
</mujoco>
"""


def _model() -> mujoco.MjModel:
    spec = mujoco.MjSpec.from_string(TWO_BOXES)
    spec.add_exclude(bodyname1="a", bodyname2="b")
    m = spec.compile()
    disarm_exclusions(m)
    assert list(m.exclude_signature) == [0]
    return m


def _run(gated: bool, steps: int = 600) -> tuple[np.ndarray, list[int], ContactGate | None, float]:
    m = _model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    gate = ContactGate(m, d, "a", "b", remeasure_period=0.01) if gated else None
    clearance = gate.clearance if gate is not None else float("nan")
    qs, ncon = [], []
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "b")
    for k in range(steps):
        d.xfrc_applied[b, 2] = -0.5 if k > 100 else 0.0  # rest, then pushed down onto A
        if gate is not None:
            gate.update()
        mujoco.mj_step(m, d)
        qs.append(d.qpos.copy())
        ncon.append(int(d.ncon))
    return np.array(qs), ncon, gate, clearance


def test_the_gate_changes_nothing_and_skips_while_apart() -> None:
    q0, n0, _, _ = _run(False)
    q1, n1, gate, clearance = _run(True)
    assert gate is not None
    np.testing.assert_array_equal(q1, q0)  # the same physics, bit for bit
    assert n1 == n0 and max(n0) > 0  # B lands on A: the contacts came, and identically
    assert clearance == pytest.approx(0.001, abs=1e-9)  # measured exactly at the start
    first_contact = next(k for k, n in enumerate(n0) if n > 0)
    assert gate.armed_steps >= 100  # skipped while B rested 1 mm above A
    assert not gate.armed  # and handed back before the contact
    assert first_contact > 100


def test_a_session_is_the_same_with_the_gate_and_skips_most_steps() -> None:
    """The built-in cell, seed 1, with and without the gate: every joint of every tick
    equal; the pair is skipped for most of the steps (the cover sits on its hooks until
    the pull, four fifths of the session)."""
    from unsnap.teleop.build import build_session
    from unsnap.teleop.session_config import SessionConfig

    runs = []
    for gated in (False, True):
        s = build_session(SessionConfig(timeout=16.0), seed=1, contact_gate=gated)
        qs = []
        while not s.phase.terminal:
            s.tick()
            qs.append(s.cell.data.qpos.copy())
        runs.append((np.array(qs), s))
    (q0, s0), (q1, s1) = runs
    assert s0.result().success and s1.result().success
    np.testing.assert_array_equal(q1, q0)
    (gate,) = [h for h in s1.cell._hooks if isinstance(h, ContactGate)]
    assert not [h for h in s0.cell._hooks if isinstance(h, ContactGate)]
    assert gate.armed_steps > 0.6 * gate.steps, (gate.armed_steps, gate.steps)


def test_a_cell_reset_hands_the_pair_back() -> None:
    from unsnap.teleop.build import build_session
    from unsnap.teleop.session_config import SessionConfig

    s = build_session(SessionConfig(timeout=5.0), seed=0)
    for _ in range(50):
        s.tick()
    (gate,) = [h for h in s.cell._hooks if isinstance(h, ContactGate)]
    assert gate.armed and s.cell.model.exclude_signature[0] != 0
    s.cell.reset()
    assert list(s.cell.model.exclude_signature) == [0] and not gate.armed
    s.cell.step(5)  # the parts at their keyframe poses, at rest: skipped again
    assert gate.armed and s.cell.model.exclude_signature[0] != 0


def test_what_the_gate_cannot_handle_is_refused() -> None:
    m = _model()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    with pytest.raises(ConfigError, match="'fixed' is not a free body"):
        ContactGate(m, d, "a", "fixed")
    with pytest.raises(ConfigError, match="no body named 'nope'"):
        ContactGate(m, d, "a", "nope")
    ContactGate(m, d, "a", "b")
    m2 = mujoco.MjModel.from_xml_string(TWO_BOXES)  # compiled without an exclusion slot
    with pytest.raises(ConfigError, match="no disarmed exclusion slot"):
        ContactGate(m2, mujoco.MjData(m2), "a", "b")


def test_a_copied_cell_gates_its_own_model() -> None:
    """deepcopy of a running cell (a session branched mid-run): the copy's gate builds its
    own python-fcl objects, arms the copy's exclusion only, and both step alike."""
    import copy

    from unsnap.teleop.build import build_session
    from unsnap.teleop.session_config import SessionConfig

    s = build_session(SessionConfig(timeout=5.0), seed=0)
    for _ in range(50):
        s.tick()
    twin = copy.deepcopy(s.cell)
    (gate,) = [h for h in s.cell._hooks if isinstance(h, ContactGate)]
    (twin_gate,) = [h for h in twin._hooks if isinstance(h, ContactGate)]
    assert twin_gate is not gate and twin_gate.model is twin.model
    assert np.shares_memory(twin_gate._signatures, twin.model.exclude_signature)
    assert not np.shares_memory(twin_gate._signatures, s.cell.model.exclude_signature)
    twin_gate.disarm()
    assert gate.armed and s.cell.model.exclude_signature[0] != 0
    twin.step(300)
    s.cell.step(300)
    np.testing.assert_array_equal(twin.data.qpos, s.cell.data.qpos)
    assert twin_gate.armed and twin_gate.clearance == gate.clearance
