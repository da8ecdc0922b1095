"""The fake FRI client behaves like pyFRI on the FRI client SDK where our adapter can tell:
the interpolator's joint position raises outside COMMANDING_* (and without a joint overlay)
with pybind11's message for a KUKA FRIException, commands outside a commanding state have no
effect, arrays are float32, and `step()` blocks while the robot is silent, for the
connection's receive timeout or (timeout 0) until `disconnect()`."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from unsnap.robots.kuka.fake_fri import (
    FRI_EXCEPTION,
    EOverlayType,
    ESessionState,
    FakeFRI,
    FakeRobotScript,
    Phase,
)

S = ESessionState


def _fri(*phases: Phase, **kw) -> FakeFRI:
    return FakeFRI(FakeRobotScript(phases=tuple(phases), sample_time=0.005, **kw))


class Probe:
    """A client that records, in every callback, what the SDK lets it read."""

    def __init__(self, fri: FakeFRI, *, command_in_monitoring: bool = False):
        probe = self
        self.ipo: dict[ESessionState, list[object]] = {}

        class Client(fri.LBRClient):
            def __init__(self) -> None:
                super().__init__()

            def _read(self) -> None:
                state = self.robotState()
                s = ESessionState(int(state.getSessionState()))
                try:
                    value: object = state.getIpoJointPosition()
                except RuntimeError as exc:
                    value = exc
                probe.ipo.setdefault(s, []).append(value)

            def onStateChange(self, old_state, new_state) -> None:
                return None

            def monitor(self) -> None:
                self._read()
                if command_in_monitoring:
                    self.robotCommand().setJointPosition(np.zeros(7))

            def waitForCommand(self) -> None:
                self._read()
                self.robotCommand().setJointPosition(self.robotState().getIpoJointPosition())

            def command(self) -> None:
                self._read()
                self.robotCommand().setJointPosition(self.robotState().getIpoJointPosition())

        self.client = Client()


def test_ipo_position_raises_like_pybind11_outside_commanding():
    fri = _fri(
        Phase(S.MONITORING_WAIT, 0.02),
        Phase(S.MONITORING_READY, 0.02),
        Phase(S.COMMANDING_WAIT, 0.02),
        Phase(S.COMMANDING_ACTIVE, 0.02),
    )
    probe = Probe(fri)
    app = fri.ClientApplication(fri.UdpConnection(50), probe.client)
    app.connect(30200, None)
    while app.step():
        pass
    for s in (S.MONITORING_WAIT, S.MONITORING_READY):
        assert probe.ipo[s] and all(isinstance(v, RuntimeError) for v in probe.ipo[s])
        assert all(str(v) == FRI_EXCEPTION for v in probe.ipo[s])
    for s in (S.COMMANDING_WAIT, S.COMMANDING_ACTIVE):
        values = probe.ipo[s]
        assert values and all(isinstance(v, np.ndarray) for v in values)
    assert fri.robot.violations == []


def test_a_cartesian_overlay_has_no_ipo_joint_position_even_when_commanding():
    fri = _fri(
        Phase(S.COMMANDING_WAIT, 0.01),
        Phase(S.COMMANDING_ACTIVE, 0.01),
        overlay=EOverlayType.CARTESIAN,
    )
    state = fri.LBRState()
    fri.robot.state = S.COMMANDING_ACTIVE
    with pytest.raises(RuntimeError, match=FRI_EXCEPTION):
        state.getIpoJointPosition()
    assert int(state.getOverlayType()) == EOverlayType.CARTESIAN


def test_commands_outside_a_commanding_state_are_ignored_not_raised():
    fri = _fri(Phase(S.MONITORING_READY, 0.05))
    probe = Probe(fri, command_in_monitoring=True)
    app = fri.ClientApplication(fri.UdpConnection(50), probe.client)
    app.connect(30200, None)
    assert app.step() and app.step()
    assert len(fri.robot.ignored) == 2 and fri.robot.commands == []
    assert fri.robot.q == pytest.approx(np.array(fri.robot.script.q0))  # no effect
    with pytest.raises(RuntimeError, match=r"shape \(7,\)"):
        fri.LBRCommand().setJointPosition(np.zeros(6))


def test_arrays_are_float32_like_pyfri():
    fri = _fri(Phase(S.COMMANDING_ACTIVE, 0.05))
    fri.robot.state = S.COMMANDING_ACTIVE
    state = fri.LBRState()
    for getter in (
        state.getMeasuredJointPosition,
        state.getIpoJointPosition,
        state.getExternalTorque,
        state.getMeasuredTorque,
    ):
        a = getter()
        assert a.dtype == np.float32 and a.shape == (7,)


def test_callbacks_are_pure_virtual_and_the_base_must_be_constructed():
    fri = _fri(Phase(S.MONITORING_READY, 0.05))

    class NoMonitor(fri.LBRClient):
        pass

    app = fri.ClientApplication(fri.UdpConnection(50), NoMonitor())
    app.connect(30200, None)
    with pytest.raises(RuntimeError, match="pure virtual"):
        app.step()

    class NoSuper(fri.LBRClient):
        def __init__(self) -> None:
            pass

    with pytest.raises(TypeError, match="__init__"):
        fri.ClientApplication(NoSuper())


def test_step_blocks_for_the_receive_timeout_while_the_robot_is_silent():
    fri = _fri(Phase(S.MONITORING_READY, 0.01))  # two packets, then nothing
    probe = Probe(fri)
    app = fri.ClientApplication(fri.UdpConnection(200), probe.client)
    app.connect(30200, "192.0.2.1")
    assert app.step() and app.step()
    t0 = time.monotonic()
    assert not app.step()  # times out
    waited = time.monotonic() - t0
    assert waited >= 0.2 - 1e-3  # it really waited the receive timeout
    assert fri.robot.timeouts == 1


def test_a_silent_phase_shorter_than_the_timeout_only_delays_the_next_packet():
    fri = _fri(
        Phase(S.MONITORING_READY, 0.01),
        Phase(S.MONITORING_READY, 0.05, silent=True),
        Phase(S.MONITORING_READY, 0.01),
    )
    probe = Probe(fri)
    app = fri.ClientApplication(fri.UdpConnection(500), probe.client)
    app.connect(30200, None)
    times = []
    while app.step():
        times.append(fri.robot.t)
    assert fri.robot.timeouts == 1  # only after the script's end
    gaps = np.diff(times)
    assert gaps.max() == pytest.approx(0.055, abs=1e-9)  # the silence, in robot time


def test_timeout_zero_blocks_until_disconnect():
    fri = _fri(Phase(S.MONITORING_READY, 0.005))
    probe = Probe(fri)
    app = fri.ClientApplication(probe.client)  # pyFRI 1.2's form: default UdpConnection
    app.connect(30200, None)
    assert app.step()
    result: list[bool] = []
    waiter = threading.Thread(target=lambda: result.append(app.step()), daemon=True)
    waiter.start()
    waiter.join(0.2)
    assert waiter.is_alive()  # waits forever for a packet
    app.disconnect()
    waiter.join(2.0)
    assert result == [False]
