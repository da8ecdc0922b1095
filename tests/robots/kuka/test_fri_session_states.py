"""The adapter against the faithful fake FRI client through every FRI session state: IDLE ->
MONITORING_WAIT -> MONITORING_READY -> COMMANDING_WAIT -> COMMANDING_ACTIVE and back, a
connection-quality drop mid-command, a Cartesian overlay, and a robot that falls silent.
The fake raises where the SDK raises, so reading the interpolator in monitoring fails here
as it would on the robot."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from unsnap.errors import ConfigError, HardwareError
from unsnap.robots.cell_config import EXAMPLE_CELL_YAML, load_cell_file
from unsnap.robots.kuka import FRIConfig, IiwaFRI, SessionState
from unsnap.robots.kuka.bindings import make_application, make_client
from unsnap.robots.kuka.fake_fri import (
    EConnectionQuality,
    EOverlayType,
    ESessionState,
    FakeFRI,
    FakeFRISource,
    FakeRobotScript,
    Phase,
    default_phases,
)

from .harness import Harness, harness_config, wait_until

S = ESessionState
Q = EConnectionQuality


def _script(*phases: Phase, dt: float = 0.005, **kw) -> FakeRobotScript:
    return FakeRobotScript(phases=phases, sample_time=dt, **kw)


def test_connect_survives_the_first_monitoring_packet():
    """Before the fix: `HardwareError: ... FRI loop failed: RuntimeError: Caught an unknown
    exception!` (the cycle read the interpolator in MONITORING_WAIT)."""
    src = FakeFRISource(_script(*default_phases(commanding=5.0)))
    arm = IiwaFRI(FRIConfig(runner="thread", sample_time=0.005, stale_timeout=2.0), source=src)
    with arm:
        assert arm.is_connected
        assert wait_until(lambda: arm.session_state is SessionState.COMMANDING_ACTIVE)
        assert arm.error() == ""
    assert src.last is not None and src.last.robot.violations == []


def test_every_session_state_there_and_back():
    h = Harness(
        _script(
            Phase(S.IDLE, 0.01),
            Phase(S.MONITORING_WAIT, 0.02),
            Phase(S.MONITORING_READY, 0.02),
            Phase(S.COMMANDING_WAIT, 0.02),
            Phase(S.COMMANDING_ACTIVE, 0.5),
            Phase(S.MONITORING_READY, 0.03),
            Phase(S.COMMANDING_WAIT, 0.02),
            Phase(S.COMMANDING_ACTIVE, 0.2),
            Phase(S.MONITORING_WAIT, 0.02),
            Phase(S.IDLE, 0.02),
        )
    )
    robot = h.robot
    goal_set = False
    seen: list[ESessionState] = []
    q_first_active: np.ndarray | None = None
    q_left: np.ndarray | None = None
    while h.step():
        s = robot.state
        if not seen or seen[-1] != s:
            seen.append(s)
        if s == S.IDLE:
            continue
        snap = h.arm.snapshot()
        assert SessionState(snap.session) == SessionState(int(s))
        if s in (S.MONITORING_WAIT, S.MONITORING_READY):
            # no interpolator here: the held command is the measured position
            assert snap.q_cmd == pytest.approx(robot.q, abs=1e-6)
            assert not snap.commanding
        elif s == S.COMMANDING_WAIT:
            assert snap.q_cmd == pytest.approx(robot.ipo, abs=1e-6)
        elif s == S.COMMANDING_ACTIVE and seen.count(S.COMMANDING_ACTIVE) == 1:
            if q_first_active is None:
                q_first_active = snap.q.copy()
            h.ex.post_goal(q_first_active + 0.05)  # the teleop loop streams its goal
            goal_set = True
        if s == S.MONITORING_READY and q_left is None and goal_set:
            q_left = robot.q.copy()
    assert seen == [
        S.IDLE, S.MONITORING_WAIT, S.MONITORING_READY, S.COMMANDING_WAIT, S.COMMANDING_ACTIVE,
        S.MONITORING_READY, S.COMMANDING_WAIT, S.COMMANDING_ACTIVE, S.MONITORING_WAIT, S.IDLE,
    ]  # fmt: skip
    assert robot.violations == [] and robot.ignored == []
    assert q_first_active is not None and q_left is not None
    # the first COMMANDING_ACTIVE reached the goal; the second held where the arm stopped
    assert q_left == pytest.approx(q_first_active + 0.05, abs=1e-6)
    second = [c.q for c in robot.commands if c.t > 0.63 and c.state == S.COMMANDING_ACTIVE]
    assert second and all(np.allclose(c, q_left, atol=1e-6) for c in second)
    assert h.arm.error() == ""


def test_a_quality_drop_mid_command_is_ridden_out_and_old_goals_are_dropped():
    h = Harness(
        _script(
            Phase(S.COMMANDING_WAIT, 0.02),
            Phase(S.COMMANDING_ACTIVE, 0.1),
            Phase(S.COMMANDING_ACTIVE, 0.05, Q.POOR),
            Phase(S.MONITORING_READY, 0.05, Q.POOR),
            Phase(S.MONITORING_READY, 0.05, Q.GOOD),
            Phase(S.COMMANDING_WAIT, 0.02),
            Phase(S.COMMANDING_ACTIVE, 0.3),
        )
    )
    h.run_until(S.COMMANDING_ACTIVE)
    goal = h.arm.read_state().q + 0.8  # far: still moving when the link degrades
    qualities = []
    while h.robot.state == S.COMMANDING_ACTIVE:
        h.ex.post_goal(goal)
        assert h.step()
        qualities.append(h.arm.snapshot().quality)
    assert Q.POOR in qualities  # the state reports the drop while it lasts
    q_stop = h.robot.q.copy()
    assert not np.allclose(q_stop, goal, atol=0.05)
    assert h.arm.send_joint_command(goal).rejected  # monitoring: refused
    h.run_until(S.COMMANDING_ACTIVE)
    n = len(h.robot.commands)
    assert h.step(40)
    later = [c.q for c in h.robot.commands[n:]]
    assert later and all(np.allclose(c, q_stop, atol=1e-6) for c in later)  # no resume
    assert h.robot.violations == [] and h.robot.ignored == []


def test_a_cartesian_overlay_is_reported_and_never_read_as_joints():
    h = Harness(
        _script(
            Phase(S.MONITORING_READY, 0.02),
            Phase(S.COMMANDING_WAIT, 0.02),
            Phase(S.COMMANDING_ACTIVE, 0.1),
            overlay=EOverlayType.CARTESIAN,
        )
    )
    h.run_until(S.COMMANDING_ACTIVE)
    h.arm.send_joint_command(h.arm.read_state().q + 0.1)
    assert h.step(10)  # no exception from the interpolator
    assert h.robot.violations == []  # and no joint command sent into a Cartesian overlay
    assert "overlay" in h.arm.error() and "FRIJointOverlay" in h.arm.error()
    assert not h.arm.snapshot().commanding


def test_a_silent_robot_is_a_hardware_error_naming_its_address():
    src = FakeFRISource(_script())  # no phases: not one packet
    cfg = FRIConfig(runner="thread", host="192.0.2.7", receive_timeout=0.3, connect_timeout=60.0)
    arm = IiwaFRI(cfg, source=src)
    with pytest.raises(HardwareError, match=r"192\.0\.2\.7:30200") as info:
        arm.connect()
    # the receive timeout ended the wait, not the 60 s connect timeout
    assert "receive timeout (0.3 s)" in str(info.value)
    assert not arm.is_connected


def test_a_robot_that_falls_silent_mid_session_ends_the_loop_with_its_address():
    phases = (*default_phases(commanding=0.1), Phase(S.COMMANDING_ACTIVE, 5.0, silent=True))
    src = FakeFRISource(_script(*phases))
    cfg = FRIConfig(runner="thread", host="192.0.2.8", receive_timeout=0.2, stale_timeout=5.0)
    arm = IiwaFRI(cfg, source=src)
    arm.connect()
    try:
        assert wait_until(lambda: arm.snapshot().exited)
        with pytest.raises(HardwareError, match=r"192\.0\.2\.8:30200.*receive timeout"):
            arm.read_state()
    finally:
        arm.disconnect()
    assert src.last is not None and src.last.robot.timeouts == 1


def test_disconnect_is_honoured_while_the_loop_waits_for_a_packet():
    phases = (*default_phases(commanding=0.05), Phase(S.COMMANDING_ACTIVE, 60.0, silent=True))
    src = FakeFRISource(_script(*phases))
    arm = IiwaFRI(FRIConfig(runner="thread", receive_timeout=0.5), source=src)
    arm.connect()
    assert wait_until(lambda: src.last is not None and src.last.robot.t > 0.05)  # gone quiet
    arm.disconnect()  # the blocked receive gives up within one receive timeout
    assert src.last is not None and src.last.robot.closed.is_set()  # the loop closed it
    assert not arm.is_connected


def test_the_thread_runner_is_refused_with_the_real_bindings():
    arm = IiwaFRI(FRIConfig(runner="thread"))  # default source: pyFRI
    with pytest.raises(ConfigError, match=r"runner.*test doubles"):
        arm.connect()
    assert not arm.is_connected


def test_a_cell_file_cannot_choose_the_thread_runner(tmp_path):
    p = tmp_path / "cell.yaml"
    p.write_text(
        EXAMPLE_CELL_YAML.replace(
            "sample_time: 0.005", "sample_time: 0.005\n      runner: thread", 1
        )
    )
    with pytest.raises(ConfigError, match=r"arms\.left\.iiwa.*fake FRI") as info:
        load_cell_file(p)
    assert "cell.yaml" in str(info.value)


def test_the_receive_timeout_spans_several_periods():
    with pytest.raises(ValueError, match="receive_timeout"):
        FRIConfig(sample_time=0.01, receive_timeout=0.02)
    assert FRIConfig(receive_timeout=0.25).receive_timeout_ms() == 250


def test_bindings_without_a_udp_connection_are_used_with_a_warning(caplog):
    fri = FakeFRI(_script(Phase(S.MONITORING_READY, 0.02)))
    del fri.UdpConnection  # pyFRI 1.2: ClientApplication(client) makes its own connection
    h = Harness(_script(Phase(S.MONITORING_READY, 0.02)))  # for a cycle to call
    with caplog.at_level(logging.WARNING):
        app, connection = make_application(fri, make_client(fri, h.cycle), harness_config(0.005))
    assert connection is None and "receive timeout" in caplog.text
    app.connect(30200, None)
    assert app.step() and fri.robot.violations == []
