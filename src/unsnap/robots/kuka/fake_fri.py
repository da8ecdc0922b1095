"""A stand-in for the pyFRI bindings that replays a scripted robot, for tests and benchmarks.

`FakeFRI(script)` has the names our glue uses (`LBRClient`, `ClientApplication`,
`ESessionState`, ...). Its `ClientApplication.step()` plays one FRI cycle as the controller
would: advance time, change the session state per the script (calling `onStateChange`), set
the measured joints (they follow the previous command, or a lag of several), the external
torques (a function of time and joints), call the callback FRI calls in that state, and
then check the command it got back like the controller does: present in COMMANDING_*,
equal to the interpolator's position in COMMANDING_WAIT, within the joint limits and one
cycle of the joint speed limits in COMMANDING_ACTIVE. Every command and every violation is
recorded on `FakeFRI.robot`.
"""

from __future__ import annotations

import enum
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from unsnap.geometry.se3 import F64
from unsnap.robots.sim.iiwa import IIWA14, home_configuration

TorqueFn = Callable[[float, F64], Any]


class ESessionState(enum.IntEnum):
    IDLE = 0
    MONITORING_WAIT = 1
    MONITORING_READY = 2
    COMMANDING_WAIT = 3
    COMMANDING_ACTIVE = 4


class EClientCommandMode(enum.IntEnum):
    NO_COMMAND_MODE = 0
    POSITION = 1
    WRENCH = 2
    TORQUE = 3


class EConnectionQuality(enum.IntEnum):
    POOR = 0
    FAIR = 1
    GOOD = 2
    EXCELLENT = 3


@dataclass(frozen=True)
class Phase:
    """The session is in `state` for `duration` [s]."""

    state: ESessionState
    duration: float
    quality: EConnectionQuality = EConnectionQuality.EXCELLENT


def default_phases(commanding: float = 1.0) -> tuple[Phase, ...]:
    return (
        Phase(ESessionState.MONITORING_WAIT, 0.01),
        Phase(ESessionState.MONITORING_READY, 0.02),
        Phase(ESessionState.COMMANDING_WAIT, 0.01),
        Phase(ESessionState.COMMANDING_ACTIVE, commanding),
    )


@dataclass(frozen=True)
class FakeRobotScript:
    """What the fake controller replays.

    phases: session states and durations; after the last one `step()` returns False.
    sample_time [s]; q0 (7,) [rad] start joints; command_mode (1 = joint position);
    tau_ext(t, q) -> (7,) [N m] external torques (a module-level function, to pickle);
    lag: cycles between a command and the measured joints reaching it; realtime: pace
    `step()` at the sample time (like waiting for the UDP packet) instead of returning at once;
    check_velocity (7,) [rad/s] / check_lower, check_upper (7,) [rad]: the limits the
    commands are checked against (the iiwa 14's own by default).
    """

    phases: tuple[Phase, ...] = field(default_factory=default_phases)
    sample_time: float = 0.005
    q0: tuple[float, ...] = tuple(float(x) for x in home_configuration())
    command_mode: int = EClientCommandMode.POSITION
    tau_ext: TorqueFn | None = None
    lag: int = 1
    realtime: bool = False
    check_velocity: tuple[float, ...] = tuple(float(v) for v in IIWA14.limits().velocity)
    check_lower: tuple[float, ...] = tuple(float(v) for v in IIWA14.limits().lower)
    check_upper: tuple[float, ...] = tuple(float(v) for v in IIWA14.limits().upper)


@dataclass(frozen=True)
class CommandRecord:
    t: float
    state: ESessionState
    q: F64


class FakeRobot:
    """The controller side of the fake: state, history and the checks."""

    def __init__(self, script: FakeRobotScript):
        self.script = script
        self.dt = script.sample_time
        self.t = 0.0
        self.k = -1
        self.state = ESessionState.IDLE
        self.quality = EConnectionQuality.EXCELLENT
        self.q = np.array(script.q0, dtype=float)
        self.ipo = self.q.copy()
        self.tau = np.zeros(7)
        self.history: list[F64] = []  # commands in COMMANDING_ACTIVE, for the lag
        self.last_cmd: F64 | None = None
        self.cmd: F64 | None = None
        self.commands: list[CommandRecord] = []
        self.violations: list[str] = []
        self.callback_times: list[float] = []  # [s] time spent in our callback per cycle
        self.state_changes: list[tuple[ESessionState, ESessionState]] = []
        self._ends = np.cumsum([p.duration for p in script.phases])
        self._next_tick = 0.0

    def phase_at(self, t: float) -> Phase | None:
        i = int(np.searchsorted(self._ends, t, side="right"))
        return self.script.phases[i] if i < len(self.script.phases) else None

    def receive(self, values: Any) -> None:
        v = np.asarray(values, dtype=float)
        if v.shape != (7,):
            raise RuntimeError("Input array must have shape (7,)!")  # as pyFRI raises
        self.cmd = v.copy()

    def step(self, client: Any) -> bool:
        if self.script.realtime:
            now = time.perf_counter()
            if self._next_tick == 0.0:
                self._next_tick = now
            self._next_tick += self.dt
            delay = self._next_tick - now
            if delay > 0:
                time.sleep(delay)
        self.k += 1
        self.t = self.k * self.dt
        phase = self.phase_at(self.t)
        if phase is None:
            return False
        self.quality = phase.quality
        if phase.state != self.state:
            old, self.state = self.state, phase.state
            self.state_changes.append((old, phase.state))
            if old == ESessionState.COMMANDING_ACTIVE:
                self.ipo = self.q.copy()  # the controller stops the arm where it is
                self.history.clear()
            if phase.state == ESessionState.COMMANDING_WAIT:
                self.ipo = self.q.copy()
            client.onStateChange(old, phase.state)
        if self.state == ESessionState.COMMANDING_ACTIVE and self.history:
            lag = max(1, self.script.lag)
            self.q = self.history[-lag] if len(self.history) >= lag else self.history[0]
        if self.script.tau_ext is not None:
            self.tau = np.asarray(self.script.tau_ext(self.t, self.q.copy()), dtype=float)
        self.cmd = None
        t0 = time.perf_counter()
        if self.state in (ESessionState.MONITORING_WAIT, ESessionState.MONITORING_READY):
            client.monitor()
        elif self.state == ESessionState.COMMANDING_WAIT:
            client.waitForCommand()
        elif self.state == ESessionState.COMMANDING_ACTIVE:
            client.command()
        self.callback_times.append(time.perf_counter() - t0)
        self._check()
        return True

    def _check(self) -> None:
        s = self.state
        if s not in (ESessionState.COMMANDING_WAIT, ESessionState.COMMANDING_ACTIVE):
            return
        if self.cmd is None:
            self.violations.append(f"t={self.t:.3f}: no joint position command in {s.name}")
            return
        q = self.cmd
        self.commands.append(CommandRecord(self.t, s, q.copy()))
        if s == ESessionState.COMMANDING_WAIT:
            if not np.allclose(q, self.ipo, atol=1e-6):
                self.violations.append(f"t={self.t:.3f}: COMMANDING_WAIT command != IPO position")
            self.last_cmd = q.copy()
            return
        lo, hi = np.array(self.script.check_lower), np.array(self.script.check_upper)
        if np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9):
            self.violations.append(f"t={self.t:.3f}: command outside the joint limits: {q}")
        ref = self.last_cmd if self.last_cmd is not None else self.ipo
        step = np.abs(q - ref)
        vmax = np.array(self.script.check_velocity)
        if np.any(step > vmax * self.dt + 1e-9):
            j = int(np.argmax(step / (vmax * self.dt)))
            self.violations.append(
                f"t={self.t:.3f}: joint A{j + 1} jumps {step[j]:.5f} rad in one cycle "
                f"(limit {vmax[j] * self.dt:.5f})"
            )
        self.last_cmd = q.copy()
        self.history.append(q.copy())


class FakeFRI:
    """Module-like object with pyFRI's names, bound to one `FakeRobot`."""

    ESessionState = ESessionState
    EClientCommandMode = EClientCommandMode
    EConnectionQuality = EConnectionQuality

    def __init__(self, script: FakeRobotScript | None = None):
        self.robot = FakeRobot(script or FakeRobotScript())
        robot = self.robot

        class LBRState:
            def getSampleTime(self) -> float:
                return robot.dt

            def getSessionState(self) -> ESessionState:
                return robot.state

            def getConnectionQuality(self) -> EConnectionQuality:
                return robot.quality

            def getClientCommandMode(self) -> int:
                return robot.script.command_mode

            def getTimestampSec(self) -> int:
                return int(robot.t)

            def getTimestampNanoSec(self) -> int:
                return round((robot.t - int(robot.t)) * 1e9)

            def getMeasuredJointPosition(self) -> Any:
                return robot.q.astype(np.float32)  # pyFRI returns float32

            def getIpoJointPosition(self) -> Any:
                return robot.ipo.astype(np.float32)

            def getExternalTorque(self) -> Any:
                return robot.tau.astype(np.float32)

        class LBRCommand:
            def setJointPosition(self, values: Any) -> None:
                robot.receive(values)

        state, command = LBRState(), LBRCommand()

        class LBRClient:
            def robotState(self) -> LBRState:
                return state

            def robotCommand(self) -> LBRCommand:
                return command

            # The defaults of FRI's LBRClient: nothing on a state change, and in every
            # other callback the interpolator's position sent back (the robot stays put).
            # The adapter overrides all four; these answer a client that does not.
            def onStateChange(self, old_state: Any, new_state: Any) -> None:
                return None

            def monitor(self) -> None:
                command.setJointPosition(state.getIpoJointPosition())

            def waitForCommand(self) -> None:
                command.setJointPosition(state.getIpoJointPosition())

            def command(self) -> None:
                command.setJointPosition(state.getIpoJointPosition())

        class ClientApplication:
            def __init__(self, client: LBRClient):
                self.client = client
                self.connected = False

            def connect(self, port: int, host: str | None = None) -> bool:
                self.connected = True
                return True

            def step(self) -> bool:
                return self.connected and robot.step(self.client)

            def disconnect(self) -> None:
                self.connected = False

        self.LBRState = LBRState
        self.LBRCommand = LBRCommand
        self.LBRClient = LBRClient
        self.ClientApplication = ClientApplication


class FakeFRISource:
    """An `FRISource` that builds a `FakeFRI` from a script; `last` is the latest one built
    (reachable when the loop runs in a thread)."""

    def __init__(self, script: FakeRobotScript | None = None):
        self.script = script or FakeRobotScript()
        self.last: FakeFRI | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {"script": self.script, "last": None}

    def load(self) -> FakeFRI:
        self.last = FakeFRI(self.script)
        return self.last
