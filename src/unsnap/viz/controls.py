"""Operator controls in the GUI panel, turned into commands on a thread-safe queue.

Buttons: start, pause, e-stop, reset; a dropdown for the active arm; sliders for the
impedance (admittance) parameters. GUI callbacks run in the web server's threads and only
enqueue; the session drains `CommandQueue` at its own pace (never blocked by the viewer).
An e-stop also sets `CommandQueue.estop`, an event the control loop can poll in
nanoseconds.
"""

from __future__ import annotations

import math
import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

from unsnap.control.defaults import DEFAULT_DAMPING_RATIO, DEFAULT_MASS, DEFAULT_STIFFNESS
from unsnap.errors import check_range
from unsnap.viz.backend import GuiBackend


@dataclass(frozen=True)
class ImpedanceParams:
    """Admittance parameters per translational axis and for rotation.

    mass [kg], stiffness [N/m], damping_ratio [-]; rot_inertia [kg m^2], rot_stiffness
    [N m/rad], rot_damping_ratio [-]. Defaults: the controller's (`control.defaults`).
    """

    mass: float = DEFAULT_MASS[0]
    stiffness: float = DEFAULT_STIFFNESS[0]
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    rot_inertia: float = DEFAULT_MASS[1]
    rot_stiffness: float = DEFAULT_STIFFNESS[1]
    rot_damping_ratio: float = DEFAULT_DAMPING_RATIO

    def __post_init__(self) -> None:
        for name in ("mass", "stiffness", "damping_ratio", "rot_inertia", "rot_stiffness"):
            check_range(getattr(self, name), field=name, low=0.0, low_inclusive=False)
        check_range(self.rot_damping_ratio, field="rot_damping_ratio", low=0.0, low_inclusive=False)

    @property
    def damping(self) -> float:
        """D = 2 zeta sqrt(K M) [N s/m]."""
        return 2.0 * self.damping_ratio * math.sqrt(self.stiffness * self.mass)

    @property
    def rot_damping(self) -> float:
        """Rotational D [N m s/rad]."""
        return 2.0 * self.rot_damping_ratio * math.sqrt(self.rot_stiffness * self.rot_inertia)


@dataclass(frozen=True)
class Start:
    """Start the session, or resume it after a pause."""

    t_wall: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class Pause:
    t_wall: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class EStop:
    """Stop both arms now (hold position), and stay stopped until a reset."""

    t_wall: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class Reset:
    t_wall: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class SwitchArm:
    arm: str
    t_wall: float = field(default_factory=time.monotonic)


@dataclass(frozen=True)
class SetImpedance:
    params: ImpedanceParams
    t_wall: float = field(default_factory=time.monotonic)


Command = Start | Pause | EStop | Reset | SwitchArm | SetImpedance


class CommandQueue:
    """Commands from the operator, first in first out, safe from any thread.

    `drain()` never blocks; `subscribe(fn)` also calls `fn(command)` in the producing thread
    (keep it short: it runs inside the web server's callback).
    """

    def __init__(self) -> None:
        self._q: queue.SimpleQueue[Command] = queue.SimpleQueue()
        self.estop = threading.Event()
        self._subscribers: list[Callable[[Command], None]] = []

    def put(self, command: Command) -> None:
        if isinstance(command, EStop):
            self.estop.set()
        elif isinstance(command, Reset):
            self.estop.clear()
        self._q.put(command)
        for fn in tuple(self._subscribers):
            fn(command)

    def drain(self) -> list[Command]:
        """Every queued command, oldest first; empty when none."""
        out: list[Command] = []
        while True:
            try:
                out.append(self._q.get_nowait())
            except queue.Empty:
                return out

    def get(self, timeout: float | None = None) -> Command | None:
        """The oldest command, waiting up to `timeout` [s]; None if none came."""
        try:
            return self._q.get(timeout=timeout)
        except queue.Empty:
            return None

    def subscribe(self, fn: Callable[[Command], None]) -> None:
        self._subscribers.append(fn)


# Slider ranges: (key, label, low, high, step)
IMPEDANCE_SLIDERS: tuple[tuple[str, str, float, float, float], ...] = (
    ("mass", "M [kg]", 1.0, 50.0, 0.5),
    ("stiffness", "K [N/m]", 100.0, 5000.0, 50.0),
    ("damping_ratio", "ζ", 0.3, 3.0, 0.05),
    ("rot_inertia", "M rot [kg m²]", 0.1, 5.0, 0.05),
    ("rot_stiffness", "K rot [N m/rad]", 5.0, 200.0, 1.0),
    ("rot_damping_ratio", "ζ rot", 0.3, 3.0, 0.05),
)


class Controls:
    """The control widgets; each operator action becomes one command on `commands`."""

    def __init__(
        self,
        gui: GuiBackend,
        commands: CommandQueue,
        *,
        arms: Sequence[str],
        active_arm: str | None = None,
        impedance: ImpedanceParams | None = None,
    ) -> None:
        self.commands = commands
        self.gui = gui
        self.arms = tuple(arms)
        self.impedance = impedance or ImpedanceParams()
        self._lock = threading.Lock()
        self._syncing = False
        self._shown_arm = active_arm if active_arm in self.arms else (arms[0] if arms else None)
        put = commands.put
        with gui.folder("Controls"):
            gui.add_button("controls/start", "Start", on_click=lambda: put(Start()), color="green")
            gui.add_button("controls/pause", "Pause", on_click=lambda: put(Pause()))
            gui.add_button("controls/estop", "E-STOP", on_click=lambda: put(EStop()), color="red")
            gui.add_button("controls/reset", "Reset", on_click=lambda: put(Reset()))
            if arms:
                gui.add_dropdown(
                    "controls/arm",
                    "Active arm",
                    options=tuple(arms),
                    value=self._shown_arm or arms[0],
                    on_change=self._on_arm,
                )
        with gui.folder("Impedance"):
            for key, label, low, high, step in IMPEDANCE_SLIDERS:
                value = min(high, max(low, float(getattr(self.impedance, key))))
                gui.add_slider(
                    f"impedance/{key}",
                    label,
                    low=low,
                    high=high,
                    step=step,
                    value=value,
                    on_change=self._impedance_setter(key),
                )

    def _on_arm(self, arm: str) -> None:
        if not self._syncing:
            self.commands.put(SwitchArm(arm))

    def show_active_arm(self, arm: str | None) -> None:
        """Make the dropdown show the session's active arm, without sending a command."""
        if arm is None or arm not in self.arms or arm == self._shown_arm:
            return
        self._syncing = True  # viser calls the update callback synchronously on assignment
        try:
            self.gui.set("controls/arm", value=arm)
        finally:
            self._syncing = False
        self._shown_arm = arm

    def _impedance_setter(self, key: str) -> Callable[[float], None]:
        def on_change(value: float) -> None:
            with self._lock:  # two sliders moved at once must not lose either change
                self.impedance = replace(self.impedance, **{key: float(value)})
                params = self.impedance
            self.commands.put(SetImpedance(params))

        return on_change
