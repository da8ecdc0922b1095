"""The FRI adapter against the fake FRI client: it commands only in COMMANDING_ACTIVE, every
cycle, within the limits and without jumps; it stops safely when the session leaves
commanding and never resumes toward an old goal; it estimates the wrench from the replayed
external torques."""

from __future__ import annotations

import importlib.util
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from unsnap.errors import HardwareError, MissingDependencyError, NotConnectedError
from unsnap.robots.kuka import FRIBindingsMissingError, FRIConfig, IiwaFRI, SessionState
from unsnap.robots.kuka.bindings import PYFRI_MODULES
from unsnap.robots.kuka.fake_fri import (
    EClientCommandMode,
    ESessionState,
    FakeFRISource,
    FakeRobotScript,
    Phase,
    default_phases,
)

from .harness import Harness, wait_until

S = ESessionState


def script(*phases: tuple[ESessionState, float], dt: float = 0.005, **kw) -> FakeRobotScript:
    return FakeRobotScript(phases=tuple(Phase(s, d) for s, d in phases), sample_time=dt, **kw)


def test_monitoring_reads_state_and_refuses_commands():
    h = Harness(script((S.MONITORING_WAIT, 0.02), (S.MONITORING_READY, 0.1)))
    h.run_until(S.MONITORING_READY)
    st_ = h.arm.read_state()
    assert st_.q == pytest.approx(h.robot.q, abs=1e-6)
    assert st_.q_cmd == pytest.approx(h.robot.ipo, abs=1e-6)
    assert h.arm.session_state == SessionState.MONITORING_READY
    res = h.arm.send_joint_command(st_.q + 0.1)
    assert res.rejected and "COMMANDING_ACTIVE" in res.reason
    h.step(10)
    assert h.robot.commands == [] and h.robot.violations == []


def test_commanding_wait_echoes_ipo_then_a_far_goal_is_approached_within_limits():
    h = Harness(
        script((S.MONITORING_READY, 0.01), (S.COMMANDING_WAIT, 0.02), (S.COMMANDING_ACTIVE, 3.0))
    )
    h.run_until(S.COMMANDING_ACTIVE)
    q0 = h.arm.read_state().q
    goal = q0 + np.array([0.6, -0.3, 0.5, 0.4, -0.5, 0.3, 1.0])
    res = h.arm.send_joint_command(goal)
    assert not res.rejected and res.rate_limited and not res.any_clipped
    steps = 0
    while not np.allclose(h.arm.read_state().q_cmd, goal, atol=1e-9):
        h.ex.post_goal(goal)  # the teleop loop keeps sending; the goal never goes stale
        assert h.step()
        steps += 1
    # every cycle in COMMANDING_* had a command, none broke the checks
    assert h.robot.violations == []
    n_cmd = sum(1 for c in h.robot.commands if c.state == S.COMMANDING_ACTIVE)
    assert n_cmd == steps + 1
    # bounded speed: the slowest joint needs at least distance / v_max
    lim = h.arm.limits
    t_min = np.max(np.abs(goal - q0) / lim.velocity)
    assert steps * 0.005 >= t_min - 0.005
    assert h.arm.read_state().q == pytest.approx(goal, abs=0.01)


def test_goal_outside_the_limits_is_clipped():
    h = Harness(script((S.COMMANDING_WAIT, 0.01), (S.COMMANDING_ACTIVE, 1.0)))
    h.run_until(S.COMMANDING_ACTIVE)
    q = h.arm.read_state().q.copy()
    q[1] = 5.0
    res = h.arm.send_joint_command(q)
    assert res.clipped[1] and res.sent[1] == pytest.approx(h.arm.limits.upper[1])
    assert "clipped" in res.reason


def test_non_finite_command_is_rejected_and_the_arm_brakes():
    h = Harness(script((S.COMMANDING_WAIT, 0.01), (S.COMMANDING_ACTIVE, 2.0)))
    h.run_until(S.COMMANDING_ACTIVE)
    q0 = h.arm.read_state().q
    h.arm.send_joint_command(q0 + 1.0)
    h.step(40)
    res = h.arm.send_joint_command(np.full(7, np.nan))
    assert res.rejected and "non-finite" in res.reason
    h.step(200)
    cmds = h.commanded()
    assert np.allclose(cmds[-1], cmds[-2]) and h.robot.violations == []
    assert np.all(np.abs(cmds[-1] - q0) < 1.0)  # stopped short of the old goal


def test_safe_stop_when_the_session_leaves_commanding_and_no_resume_of_old_goals():
    h = Harness(
        script(
            (S.COMMANDING_WAIT, 0.01),
            (S.COMMANDING_ACTIVE, 0.2),
            (S.MONITORING_READY, 0.1),
            (S.COMMANDING_WAIT, 0.02),
            (S.COMMANDING_ACTIVE, 1.0),
        )
    )
    h.run_until(S.COMMANDING_ACTIVE)
    q0 = h.arm.read_state().q
    goal = q0 + 0.8
    while h.robot.state == S.COMMANDING_ACTIVE:
        h.ex.post_goal(goal)
        h.step()
    q_stop = h.robot.q.copy()
    assert not np.allclose(q_stop, goal, atol=0.05)  # interrupted mid-way
    assert h.arm.send_joint_command(goal).rejected
    h.run_until(S.COMMANDING_ACTIVE)
    h.step(60)  # no new goal since the interruption
    cmds = [c.q for c in h.robot.commands if c.t > 0.33]
    assert all(np.allclose(c, q_stop, atol=1e-6) for c in cmds)  # holds, no jump, no resume
    assert h.robot.violations == []
    # a new goal after re-entry is followed again
    res = h.arm.send_joint_command(q_stop + 0.05)
    assert not res.rejected
    assert h.step(100)
    assert h.arm.read_state().q_cmd == pytest.approx(q_stop + 0.05, abs=1e-9)
    assert h.robot.violations == []


def test_stale_goal_brakes_to_a_stop():
    cfg = FRIConfig(runner="thread", sample_time=0.005, command_timeout=0.01, stale_timeout=1.0)
    h = Harness(script((S.COMMANDING_WAIT, 0.01), (S.COMMANDING_ACTIVE, 5.0)), cfg)
    h.run_until(S.COMMANDING_ACTIVE)
    q0 = h.arm.read_state().q
    h.arm.send_joint_command(q0 + 1.0)
    h.step(20)
    time.sleep(0.02)  # the teleop loop went quiet
    h.step(200)
    cmds = h.commanded()
    assert np.allclose(cmds[-1], cmds[-2]) and np.all(np.abs(cmds[-1] - q0) < 0.9)
    assert h.robot.violations == []


def test_wrong_command_mode_holds_and_reports():
    h = Harness(
        script(
            (S.COMMANDING_WAIT, 0.01),
            (S.COMMANDING_ACTIVE, 0.5),
            command_mode=EClientCommandMode.TORQUE,
        )
    )
    h.run_until(S.COMMANDING_ACTIVE)
    q0 = h.arm.read_state().q
    res = h.arm.send_joint_command(q0 + 0.3)
    assert res.rejected and "joint position" in res.reason
    h.step(50)
    assert np.allclose(h.commanded(), q0, atol=1e-6)
    assert "command mode" in h.arm.error()


def torque_of_a_wrench(t, q):  # module level: the process runner pickles the script
    from .test_wrench import torques_for

    return torques_for(q, np.array([15.0, -10.0, 25.0, 1.0, 0.5, -0.8]))


def test_wrench_estimate_from_replayed_external_torques_within_5_percent():
    cfg = FRIConfig(runner="thread", sample_time=0.001, stale_timeout=1.0)
    h = Harness(script((S.MONITORING_READY, 1.0), dt=0.001, tau_ext=torque_of_a_wrench), cfg)
    h.step(500)
    w_true = np.array([15.0, -10.0, 25.0, 1.0, 0.5, -0.8])
    ext = h.cycle.estimator.last_external
    assert np.linalg.norm(ext - w_true) <= 0.05 * np.linalg.norm(w_true)
    # read_state adds the gripper's weight back (the controller's load data removed it)
    w = h.arm.read_state().wrench_mount
    assert np.linalg.norm(w[:3] - ext[:3]) == pytest.approx(9.81 * cfg.wrench.tool_mass, rel=1e-6)


goal_offsets = st.lists(st.floats(-3.5, 3.5), min_size=7, max_size=7)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    plan=st.lists(st.tuples(goal_offsets, st.integers(1, 60)), min_size=1, max_size=5),
    interrupt=st.booleans(),
)
def test_property_no_command_violates_position_or_speed_limits(plan, interrupt):
    phases = [(S.COMMANDING_WAIT, 0.01), (S.COMMANDING_ACTIVE, 0.6)]
    if interrupt:
        phases += [
            (S.MONITORING_READY, 0.05),
            (S.COMMANDING_WAIT, 0.01),
            (S.COMMANDING_ACTIVE, 0.6),
        ]
    h = Harness(script(*phases, dt=0.002))
    h.run_until(S.COMMANDING_ACTIVE)
    q0 = h.arm.read_state().q
    alive = True
    while alive:
        for offsets, n in plan:
            if h.robot.state == S.COMMANDING_ACTIVE:
                h.arm.send_joint_command(q0 + np.array(offsets))
            alive = h.step(n)
            if not alive:
                break
    assert h.robot.violations == []
    lim = h.arm.limits
    q = h.commanded()
    assert np.all(q >= lim.lower - 1e-9) and np.all(q <= lim.upper + 1e-9)


# ---------------------------------------------------------------------- end to end


def _holds(arm: IiwaFRI, cycles: int = 50) -> bool:
    """The command stays put over the next `cycles` FRI cycles."""
    s0 = arm.snapshot()
    assert wait_until(lambda: arm.snapshot().cycles >= s0.cycles + cycles)
    return bool(np.array_equal(arm.snapshot().q_cmd, s0.q_cmd))


def _e2e_config(runner: str, sample_time: float) -> FRIConfig:
    # generous stale/connect limits: two cores shared with other jobs may stall a cycle
    return FRIConfig(
        runner=runner,  # type: ignore[arg-type]
        sample_time=sample_time,
        connect_timeout=60.0,
        stale_timeout=2.0,
        command_timeout=0.1,
    )


def test_end_to_end_thread_runner_reaches_the_goal_then_holds_on_a_stale_one():
    src = FakeFRISource(
        FakeRobotScript(realtime=True, sample_time=0.002, phases=default_phases(120.0))
    )
    arm = IiwaFRI(_e2e_config("thread", 0.002), source=src)
    with arm:
        assert arm.is_connected
        assert wait_until(lambda: arm.session_state is SessionState.COMMANDING_ACTIVE)
        q0 = arm.read_state().q
        goal = q0 + 0.2

        def streamed_goal_reached() -> bool:
            assert not arm.send_joint_command(goal).rejected
            return bool(np.allclose(arm.read_state().q, goal, atol=1e-4))

        assert wait_until(streamed_goal_reached)
        # one far goal, never refreshed: it goes stale, the arm brakes and stays short of it
        arm.send_joint_command(q0 + 1.5)
        assert wait_until(lambda: _holds(arm))
        q_stop = arm.read_state().q_cmd
        assert np.all(np.abs(q_stop - (q0 + 1.5)) > 0.1)
    robot = src.last.robot
    assert robot.violations == [] and robot.ignored == []
    assert np.allclose(robot.commands[-1].q, q_stop)  # what the fake got is what we held
    assert not arm.is_connected
    with pytest.raises(NotConnectedError):
        arm.read_state()


def test_end_of_session_becomes_a_hardware_error():
    phases = (*default_phases(0.05), Phase(S.IDLE, 0.05))  # the Sunrise app closed FRI
    src = FakeFRISource(FakeRobotScript(phases=phases))
    arm = IiwaFRI(FRIConfig(runner="thread", sample_time=0.005), source=src)
    arm.connect()
    assert wait_until(lambda: arm.snapshot().exited)
    with pytest.raises(HardwareError, match="FRI loop ended: the robot ended the FRI session"):
        arm.read_state()
    arm.disconnect()


def test_sample_time_mismatch_is_reported():
    src = FakeFRISource(FakeRobotScript(phases=default_phases(0.05), sample_time=0.002))
    arm = IiwaFRI(FRIConfig(runner="thread", sample_time=0.005), source=src)
    arm.connect()
    deadline = time.monotonic() + 5.0
    while "sample time" not in arm.error() and time.monotonic() < deadline:
        time.sleep(0.005)
    assert "sample time" in arm.error()
    arm.disconnect()


def test_guard_follows_the_robots_sample_time_when_the_cell_file_is_wrong():
    cfg = FRIConfig(runner="thread", sample_time=0.005, stale_timeout=1.0)
    h = Harness(script((S.COMMANDING_WAIT, 0.01), (S.COMMANDING_ACTIVE, 1.0), dt=0.001), cfg)
    h.run_until(S.COMMANDING_ACTIVE)
    h.arm.send_joint_command(h.arm.read_state().q + 1.0)
    h.step(300)
    assert h.robot.violations == []  # speed checked per 1 ms cycle, not per 5 ms
    assert "sample time" in h.arm.error()


@pytest.mark.skipif(
    any(importlib.util.find_spec(m) for m in PYFRI_MODULES), reason="pyFRI is installed here"
)
def test_missing_pyfri_explains_building_from_source():
    arm = IiwaFRI(FRIConfig(connect_timeout=60.0))  # the loop's process fails to import it
    with pytest.raises(FRIBindingsMissingError, match="build them from source") as info:
        arm.connect()
    assert isinstance(info.value, MissingDependencyError)
    assert not arm.is_connected


def test_end_to_end_process_runner_reaches_the_goal_then_holds():
    src = FakeFRISource(
        FakeRobotScript(realtime=True, sample_time=0.005, phases=default_phases(120.0))
    )
    arm = IiwaFRI(_e2e_config("process", 0.005), source=src)
    with arm:
        assert wait_until(lambda: arm.session_state is SessionState.COMMANDING_ACTIVE)
        q0 = arm.read_state().q
        goal = q0 + 0.1

        def streamed_goal_reached() -> bool:
            assert not arm.send_joint_command(goal).rejected
            s = arm.read_state()
            return bool(np.allclose(s.q_cmd, goal, atol=1e-9) and np.allclose(s.q, goal, atol=1e-4))

        assert wait_until(streamed_goal_reached)  # commands reach the robot, the arm follows
        assert wait_until(lambda: _holds(arm))  # the goal goes stale: the arm stays there
        assert arm.read_state().q_cmd == pytest.approx(goal, abs=1e-9)
        assert arm.error() == ""


def test_realtime_priority_request_is_harmless_without_permission():
    src = FakeFRISource(FakeRobotScript(phases=default_phases(0.05)))
    arm = IiwaFRI(FRIConfig(runner="thread", sample_time=0.005, realtime_priority=10), source=src)
    arm.connect()
    time.sleep(0.05)
    arm.disconnect()
    assert src.last is not None and src.last.robot.k > 5
