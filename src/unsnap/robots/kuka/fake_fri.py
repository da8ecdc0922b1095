"""A stand-in for the pyFRI bindings that replays a scripted robot, for tests and benchmarks.
It raises where the real bindings raise, with the exception pybind11 produces, so an
adapter that works against it works on first contact with the robot.

`FakeFRI(script)` has the names our glue uses (`LBRClient`, `UdpConnection`,
`ClientApplication`, `ESessionState`, ...). `ClientApplication.step()` plays one FRI cycle as
the SDK and the controller would: wait for the next monitoring packet, change the session
state (calling `onStateChange`), call the callback of that state, then check the command it
got back like the controller does. Every command, ignored command and violation is recorded
on `FakeFRI.robot`.

What it mirrors, read in the SDK sources (cmower/FRI-Client-SDK_Cpp = SDK 1.15, lbr-stack/fri
`client_sdk/fri` = SDK 2.x) and pyFRI (lbr-stack/pyfri, `pyfri/src/wrapper.cpp`):

- `getIpoJointPosition` throws `FRIException` unless the message carries interpolator joint
  positions (`ipoData.has_jointPosition`), i.e. outside COMMANDING_* and, in 2.x, without a
  joint overlay: friLBRState.cpp `LBRState::getIpoJointPosition` (1.15 lines 191-197, 2.7
  lines 178-183 as issue 23 cites them); friLBRState.h:221 documents it ("will throw an
  FRIException during monitoring mode"; 2.x: "if no FRI Joint Overlay is active").
  `FRIException` derives from no `std::exception` (friException.h), so pybind11 raises
  `RuntimeError("Caught an unknown exception!")`: `FRI_EXCEPTION` below.
- `setJointPosition` raises `RuntimeError("Input array must have shape (7,)!")` for a wrong
  shape (pyFRI wrapper.cpp, `LBRCommand.setJointPosition`) and is otherwise silent: the SDK
  never throws for a command in the wrong state; its header says the command "is only
  effective when the client is in a commanding state" (friLBRCommand.h, `setJointPosition`).
  The fake records such commands in `robot.ignored` and lets them have no effect.
- Array getters return float32 (pyFRI copies the SDK's doubles into `py::array_t<float>`).
- `ClientApplication.step()` returns False when `UdpConnection::receive` gets nothing within
  the receive timeout (friUdpConnection.cpp: `select` with `receiveTimeout` ms, 0 = wait
  forever; friClientApplication.cpp `step`: `size <= 0` -> false). In IDLE no callback runs.
  The fake blocks for real in `step()` while the robot is silent: for the receive timeout,
  or (timeout 0) until `disconnect()`. pyFRI 1.2 (`wrapper.cpp`) builds `ClientApplication
  (client)` on its own `UdpConnection` with the default timeout 0; the SDK's constructor is
  `ClientApplication(connection, client)`. The fake accepts both.
- pyFRI's `LBRClient` callbacks are pure virtual (`PYBIND11_OVERRIDE_PURE`): a subclass
  that does not override one fails when the SDK calls it, and a subclass must call
  `super().__init__()`.
"""

from __future__ import annotations

import enum
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from unsnap.geometry.se3 import F64
from unsnap.models.iiwa import IIWA14, home_configuration

TorqueFn = Callable[[float, F64], Any]

FRI_EXCEPTION = "Caught an unknown exception!"  # what pybind11 makes of a KUKA::FRI::FRIException


class ESessionState(enum.IntEnum):
    IDLE = 0
    MONITORING_WAIT = 1
    MONITORING_READY = 2
    COMMANDING_WAIT = 3
    COMMANDING_ACTIVE = 4


class EClientCommandMode(enum.IntEnum):
    NO_COMMAND_MODE = 0
    POSITION = 1  # JOINT_POSITION in FRI 2.x
    WRENCH = 2
    TORQUE = 3
    CARTESIAN_POSE = 4  # FRI 2.x


class EOverlayType(enum.IntEnum):
    NO_OVERLAY = 0
    JOINT = 1
    CARTESIAN = 2


class EConnectionQuality(enum.IntEnum):
    POOR = 0
    FAIR = 1
    GOOD = 2
    EXCELLENT = 3


_COMMANDING = (ESessionState.COMMANDING_WAIT, ESessionState.COMMANDING_ACTIVE)


@dataclass(frozen=True)
class Phase:
    """The session is in `state` for `duration` [s] at `quality`; `silent`: the robot sends
    no packet at all meanwhile (a pulled cable, a stopped controller)."""

    state: ESessionState
    duration: float
    quality: EConnectionQuality = EConnectionQuality.EXCELLENT
    silent: bool = False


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

    phases: session states and durations; after the last one the robot is silent (no more
    packets). sample_time [s]; q0 (7,) [rad] start joints; command_mode (1 = joint
    position); overlay: the overlay the Sunrise app runs in COMMANDING_* (JOINT, or
    CARTESIAN: no interpolator joint positions); tau_ext(t, q) -> (7,) [N m] external torques
    (a module-level function, to pickle); lag: cycles between a command and the measured
    joints reaching it; realtime: send packets at the sample time (`step()` waits for each)
    instead of having the next one ready at once; check_velocity (7,) [rad/s] / check_lower,
    check_upper (7,) [rad]: the limits the commands are checked against (the iiwa 14's own by
    default).
    """

    phases: tuple[Phase, ...] = field(default_factory=default_phases)
    sample_time: float = 0.005
    q0: tuple[float, ...] = tuple(float(x) for x in home_configuration())
    command_mode: int = EClientCommandMode.POSITION
    overlay: EOverlayType = EOverlayType.JOINT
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
    """The controller side of the fake: packets, state, history and the checks."""

    def __init__(self, script: FakeRobotScript):
        self.script = script
        self.dt = script.sample_time
        self.t = 0.0  # robot time of the last packet (or of the last receive timeout) [s]
        self.k = -1  # index of the last packet
        self.state = ESessionState.IDLE
        self.quality = EConnectionQuality.EXCELLENT
        self.q = np.array(script.q0, dtype=float)
        self.ipo = self.q.copy()
        self.tau = np.zeros(7)
        self.history: list[F64] = []  # commands in COMMANDING_ACTIVE, for the lag
        self.last_cmd: F64 | None = None
        self.cmd: F64 | None = None
        self.commands: list[CommandRecord] = []
        self.ignored: list[CommandRecord] = []  # commands outside COMMANDING_* (no effect)
        self.violations: list[str] = []
        self.timeouts = 0  # receives that timed out
        self.callback_times: list[float] = []  # [s] time spent in our callback per cycle
        self.state_changes: list[tuple[ESessionState, ESessionState]] = []
        self.receive_timeout = 0.0  # [s] of the connection, 0 = wait forever
        self.closed = threading.Event()  # set by disconnect(): a blocked receive returns
        self._ends = np.cumsum([p.duration for p in script.phases])
        self._anchor: float | None = None  # perf_counter() at robot time 0 (realtime)

    # ------------------------------------------------------------------ controller side

    @property
    def has_ipo(self) -> bool:
        """The monitoring message carries interpolator joint positions (ipoData.has_jointPosition)."""
        return self.state in _COMMANDING and self.script.overlay == EOverlayType.JOINT

    def _phase_index(self, t: float) -> int:
        # a packet on a phase boundary (to rounding) belongs to the next phase
        return int(np.searchsorted(self._ends, t + 1e-9, side="right"))

    def phase_at(self, t: float) -> Phase | None:
        i = self._phase_index(t)
        return self.script.phases[i] if i < len(self.script.phases) else None

    def next_packet_time(self) -> float:
        """Robot time of the next packet [s] (the first one at t = 0); inf when none will come."""
        if self.k < 0:
            k = math.ceil(self.t / self.dt - 1e-9)
        else:
            k = math.floor(self.t / self.dt + 1e-9) + 1
        while True:
            t = k * self.dt
            i = self._phase_index(t)
            if i >= len(self.script.phases):
                return math.inf
            if not self.script.phases[i].silent:
                return t
            k = max(k + 1, math.ceil(self._ends[i] / self.dt - 1e-9))

    def receive(self) -> bool:
        """Wait for the next packet like `UdpConnection::receive`; False on a timeout or when
        the connection was closed meanwhile."""
        t_next = self.next_packet_time()
        gap = t_next - self.t  # [s] since the last packet: one period when nothing is amiss
        timeout = self.receive_timeout
        if timeout > 0 and gap > timeout:
            self.closed.wait(timeout)
            self.t += timeout
            self.timeouts += 1
            self._anchor = None
            return False
        if math.isinf(t_next):  # timeout 0: blocks until the socket is closed
            self.closed.wait()
            return False
        delay = 0.0
        if self.script.realtime:  # one packet per period, in wall-clock time
            now = time.perf_counter()
            if self._anchor is None:
                self._anchor = now - self.t
            delay = self._anchor + t_next - now
        elif gap > self.dt + 1e-9:  # a silence shorter than the timeout still takes its time
            delay = gap - self.dt
        if delay > 0 and self.closed.wait(delay):
            return False
        self.t = t_next
        self.k += 1
        return not self.closed.is_set()

    def take(self, values: Any, state_now: ESessionState) -> None:
        """setJointPosition: pyFRI's shape check, then the SDK stores the command."""
        v = np.asarray(values, dtype=float)
        if v.shape != (7,):
            raise RuntimeError("Input array must have shape (7,)!")  # as pyFRI raises
        if state_now not in _COMMANDING:  # only effective in a commanding state
            self.ignored.append(CommandRecord(self.t, state_now, v.copy()))
            return
        self.cmd = v.copy()

    def step(self, client: Any) -> bool:
        if not self.receive():
            return False
        phase = self.phase_at(self.t)
        assert phase is not None  # receive() returns only for a packet of a phase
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
        callback = {
            ESessionState.MONITORING_WAIT: "monitor",
            ESessionState.MONITORING_READY: "monitor",
            ESessionState.COMMANDING_WAIT: "waitForCommand",
            ESessionState.COMMANDING_ACTIVE: "command",
        }.get(self.state)
        if callback is None:  # IDLE: nothing to send back
            return True
        t0 = time.perf_counter()
        _call_override(client, callback)
        self.callback_times.append(time.perf_counter() - t0)
        self._check()
        return True

    def _check(self) -> None:
        s = self.state
        if s not in _COMMANDING:
            return
        if self.script.overlay != EOverlayType.JOINT:
            if self.cmd is not None:
                self.violations.append(
                    f"t={self.t:.3f}: joint position command with a {self.script.overlay.name} overlay"
                )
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


def _call_override(client: Any, name: str) -> None:
    """What PYBIND11_OVERRIDE_PURE does: call the Python override, fail without one."""
    if getattr(type(client), name) is getattr(_PureLBRClient, name):
        raise RuntimeError(f'Tried to call pure virtual function "LBRClient::{name}"')
    getattr(client, name)()


class _PureLBRClient:
    """The callbacks of pyFRI's LBRClient base (see `_call_override`)."""

    def onStateChange(self, old_state: Any, new_state: Any) -> None:
        return None

    def monitor(self) -> None:
        return None

    def waitForCommand(self) -> None:
        return None

    def command(self) -> None:
        return None


class FakeFRI:
    """Module-like object with pyFRI's names, bound to one `FakeRobot`."""

    ESessionState = ESessionState
    EClientCommandMode = EClientCommandMode
    EConnectionQuality = EConnectionQuality
    EOverlayType = EOverlayType

    def __init__(self, script: FakeRobotScript | None = None):
        self.robot = FakeRobot(script or FakeRobotScript())
        robot = self.robot

        def f32(x: F64) -> Any:
            return x.astype(np.float32)  # pyFRI returns py::array_t<float>

        class LBRState:
            def getSampleTime(self) -> float:
                return robot.dt

            def getSessionState(self) -> ESessionState:
                return robot.state

            def getConnectionQuality(self) -> EConnectionQuality:
                return robot.quality

            def getClientCommandMode(self) -> int:
                return robot.script.command_mode

            def getOverlayType(self) -> EOverlayType:
                in_overlay = robot.state in _COMMANDING
                return robot.script.overlay if in_overlay else EOverlayType.NO_OVERLAY

            def getTimestampSec(self) -> int:
                return int(robot.t)

            def getTimestampNanoSec(self) -> int:
                return round((robot.t - int(robot.t)) * 1e9)

            def getMeasuredJointPosition(self) -> Any:
                return f32(robot.q)

            def getIpoJointPosition(self) -> Any:
                if not robot.has_ipo:
                    raise RuntimeError(FRI_EXCEPTION)
                return f32(robot.ipo)

            def getExternalTorque(self) -> Any:
                return f32(robot.tau)

            def getMeasuredTorque(self) -> Any:
                return f32(robot.tau)  # no gravity model: the external part only

        class LBRCommand:
            def setJointPosition(self, values: Any) -> None:
                robot.take(values, robot.state)

        state, command = LBRState(), LBRCommand()

        class LBRClient(_PureLBRClient):
            def __init__(self) -> None:
                self._pybind_constructed = True

            def robotState(self) -> LBRState:
                return state

            def robotCommand(self) -> LBRCommand:
                return command

        class UdpConnection:
            """receiveTimeout [ms]: how long `receive` waits for a packet (0 = forever)."""

            def __init__(self, receiveTimeout: int = 0):
                if receiveTimeout < 0:
                    raise TypeError("receiveTimeout is an unsigned int")  # pybind11's cast fails
                self.receive_timeout_ms = int(receiveTimeout)

        class ClientApplication:
            """`ClientApplication(client)` (pyFRI 1.2) or `(connection, client)` (the SDK)."""

            def __init__(self, *args: Any):
                if len(args) == 1:
                    self.connection, self.client = UdpConnection(), args[0]
                elif len(args) == 2:
                    self.connection, self.client = args
                else:
                    raise TypeError("ClientApplication(client) or (connection, client)")
                if not getattr(self.client, "_pybind_constructed", False):
                    raise TypeError(
                        f"{type(self.client).__name__}.__init__() must be called when "
                        "overriding __init__"
                    )
                self.connected = False

            def connect(self, port: int, host: str | None = None) -> bool:
                self.connected = True
                robot.receive_timeout = self.connection.receive_timeout_ms / 1000.0
                robot.closed.clear()
                return True

            def step(self) -> bool:
                return self.connected and robot.step(self.client)

            def disconnect(self) -> None:
                self.connected = False
                robot.closed.set()

        self.LBRState = LBRState
        self.LBRCommand = LBRCommand
        self.LBRClient = LBRClient
        self.UdpConnection = UdpConnection
        self.ClientApplication = ClientApplication


class FakeFRISource:
    """An `FRISource` that builds a `FakeFRI` from a script; `last` is the latest one built
    (reachable when the loop runs in a thread). A test double: the thread runner accepts it."""

    for_tests = True

    def __init__(self, script: FakeRobotScript | None = None):
        self.script = script or FakeRobotScript()
        self.last: FakeFRI | None = None

    def __getstate__(self) -> dict[str, Any]:
        return {"script": self.script, "last": None}

    def load(self) -> FakeFRI:
        self.last = FakeFRI(self.script)
        return self.last
