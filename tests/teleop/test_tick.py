"""The session's `Tick` record and its subscribers: what a tick returns, who gets it, and
that it says what the cell did (joints, TCP, gains, parts, the end)."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.session_config import SessionConfig
from unsnap.teleop.tick import Tick


@pytest.fixture
def session():
    return build_session(SessionConfig(timeout=25.0), seed=1)


def test_tick_returns_the_record_every_subscriber_gets_in_order(session) -> None:
    got: list[tuple[str, Tick]] = []
    first = session.subscribe(lambda t: got.append(("a", t)))
    session.subscribe(lambda t: got.append(("b", t)))
    tick = session.tick()
    assert isinstance(tick, Tick) and tick is session.last_tick
    assert [(k, t is tick) for k, t in got] == [("a", True), ("b", True)]
    session.unsubscribe(first)
    second = session.tick()
    assert second is not None
    assert [k for k, _ in got] == ["a", "b", "b"]
    assert second.t == pytest.approx(tick.t + session.backend.control_period)
    with pytest.raises(AttributeError):
        tick.phase = Phase.DONE  # type: ignore[misc]


def test_the_tick_carries_the_joints_and_tcp_the_arms_had_at_its_start(session) -> None:
    for _ in range(50):  # under way: the fixation arm is reaching
        session.tick()
    cell = session.cell
    q0 = {a: cell.arms[a].read_state().q.copy() for a in session.arm_names}
    tcp0 = {a: cell.T_world_site(f"{a}/tcp") for a in session.arm_names}
    tick = session.tick()
    assert tick is not None and tick.phase is Phase.FIXATION_APPROACH
    for a in session.arm_names:
        arm = tick.arms[a]
        np.testing.assert_array_equal(arm.q, q0[a])
        np.testing.assert_allclose(arm.T_world_tcp, tcp0[a], atol=1e-6)
        assert arm.command is not None and arm.command.q.shape == (7,)
        assert arm.mode is arm.command.status.mode
        w = cell.grippers[a].read_state()  # read after the step, as the monitors did
        assert arm.gripper_width == pytest.approx(w.width)
        assert arm.gripper_force == w.force_limit
        assert np.isfinite(arm.mount_force) and arm.wrench_world.shape == (6,)
    assert tick.view.active_arm == session.config.fixation_arm
    assert len(tick.view.candidates) > 0 and tick.hand is not None
    # In the simulator the parts are tracked: the housing where the cell has it now.
    assert tick.parts_measured and tick.truth is not None
    np.testing.assert_allclose(tick.part_poses["housing"], cell.T_world_body("housing"), atol=1e-12)
    assert tick.truth.hooks is not None and set(tick.truth.hooks.states.values()) == {"engaged"}


def test_the_next_tick_reports_new_admittance_gains(session) -> None:
    arm = session.config.disassembly_arm
    session.tick()
    M, D, K = (np.full(6, v) for v in (12.0, 300.0, 2500.0))
    session.set_admittance(arm, M, D, K)
    tick = session.tick()
    assert tick is not None
    np.testing.assert_array_equal(tick.arms[arm].gains[2], K)
    np.testing.assert_array_equal(tick.arms[arm].gains[0], M)


def test_an_abort_from_a_subscriber_ends_the_run_with_a_final_record(session) -> None:
    ticks: list[Tick] = []

    def stop_at_half_a_second(tick: Tick) -> None:
        ticks.append(tick)
        if tick.t >= 0.5 and not tick.phase.terminal:
            session.abort(Failure.OPERATOR_LOST, "gone")

    session.subscribe(stop_at_half_a_second)
    result = session.run()
    assert result.failure is Failure.OPERATOR_LOST
    last = ticks[-1]
    assert last is session.last_tick and last.phase is Phase.FAILED
    assert last.verdict is not None and last.verdict.failure is Failure.OPERATOR_LOST
    assert last.verdict.note == "gone"
    assert [tr.dst for tr in last.transitions] == [Phase.FAILED]
    assert ticks[-2].phase is Phase.FIXATION_APPROACH  # the tick the abort came from
    # an ended session's tick() does nothing and hands back the last record
    assert session.tick() is last and ticks[-1] is last
