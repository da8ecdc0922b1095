"""Operator controls in the GUI panel, turned into commands on a thread-safe queue.

Buttons: resume (start), pause, e-stop, reset; a dropdown for the active arm; sliders for
the impedance (admittance) parameters. GUI callbacks run in the web server's threads and
only enqueue; the session drains `CommandQueue` at its own pace (never blocked by the
viewer). An e-stop also sets `CommandQueue.estop`, an event the control loop can poll in
nanoseconds. Every control is built, and `Controls.show` keeps visible only those that
the driver behind the page handles (a control that cannot work is not shown).
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from unsnap.teleop.impedance import IMPEDANCE_RANGE, ImpedanceParams
from unsnap.teleop.impedance import clamp_impedance as clamp_impedance  # re-exported
from unsnap.viz.backend import GuiBackend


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

# Control groups for `Controls.show`.
PAUSE, ESTOP, RESET, ARM, IMPEDANCE = "pause", "estop", "reset", "arm", "impedance"
ALL_CONTROLS = (PAUSE, ESTOP, RESET, ARM, IMPEDANCE)
IMPEDANCE_NOTE = "impedance/note"
ENDED = "controls/ended"  # the end-of-session window
CONTROLS_FOLDER, IMPEDANCE_FOLDER = "folder/controls", "folder/impedance"
ENDED_TITLE = "Session ended"


def ended_text(result: str, *, can_reset: bool) -> str:
    again = " Reset runs the session again." if can_reset else ""
    return (
        f"**{result}**\n\nThe session is over: the arms hold where they stopped.{again} "
        "When the viewer stops, this page loses its connection: the panel then says "
        '"Connecting..." and the controls are greyed out.'
    )


def gains_note(arm: str, M: Any, D: Any, K: Any) -> str:
    """What the sliders' note says `arm`'s admittance runs (gains (6,) each)."""
    return (
        f"{arm} arm runs K {K[0]:.0f} N/m, D {D[0]:.0f} N s/m, M {M[0]:.1f} kg; "
        f"rot K {K[3]:.1f}, D {D[3]:.1f}, M {M[3]:.2f}"
    )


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


# Sliders: (key, label, low, high, step); low/high are IMPEDANCE_RANGE's.
IMPEDANCE_SLIDERS: tuple[tuple[str, str, float, float, float], ...] = tuple(
    (key, label, *IMPEDANCE_RANGE[key], step)
    for key, label, step in (
        ("mass", "M [kg]", 0.5),
        ("stiffness", "K [N/m]", 50.0),
        ("damping_ratio", "ζ", 0.05),
        ("rot_inertia", "M rot [kg m²]", 0.05),
        ("rot_stiffness", "K rot [N m/rad]", 0.5),
        ("rot_damping_ratio", "ζ rot", 0.05),
    )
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
        # Set while this thread moves a widget itself: viser calls the update callback
        # synchronously on assignment, and that must not become an operator command (a
        # thread-local flag: an operator's change in a server thread meanwhile still counts).
        self._sync = threading.local()
        self._shown_arm = active_arm if active_arm in self.arms else (arms[0] if arms else None)
        put = commands.put
        with gui.folder("Controls", key=CONTROLS_FOLDER):
            gui.add_button("controls/start", "Resume", on_click=lambda: put(Start()), color="green")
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
        with gui.folder("Impedance", key=IMPEDANCE_FOLDER):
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
            gui.add_markdown(IMPEDANCE_NOTE, "")
        self.shown: tuple[str, ...] = ALL_CONTROLS
        self._paused_shown: bool | None = None  # what show_paused last showed
        self._ended: str | None = None  # the result the end window shows

    def _keys(self, group: str) -> tuple[str, ...]:
        if group == PAUSE:
            return ("controls/start", "controls/pause")
        if group == ARM:
            return ("controls/arm",) if self.arms else ()
        if group == IMPEDANCE:
            return (*(f"impedance/{k}" for k, *_ in IMPEDANCE_SLIDERS), IMPEDANCE_NOTE)
        return (f"controls/{group}",)

    def show(self, groups: Sequence[str]) -> None:
        """Keep visible only the control groups `groups` (of `ALL_CONTROLS`); the others
        are hidden. Pause shows as Pause (running); see `show_paused`."""
        unknown = set(groups) - set(ALL_CONTROLS)
        if unknown:
            raise ValueError(f"unknown controls {sorted(unknown)}; known: {ALL_CONTROLS}")
        self.shown = tuple(g for g in ALL_CONTROLS if g in groups)
        for g in ALL_CONTROLS:
            for key in self._keys(g):
                self.gui.set(key, visible=g in self.shown)
        # a folder with nothing shown in it is not shown either
        buttons = any(g in self.shown and self._keys(g) for g in (PAUSE, ESTOP, RESET, ARM))
        self.gui.set(CONTROLS_FOLDER, visible=buttons)
        self.gui.set(IMPEDANCE_FOLDER, visible=IMPEDANCE in self.shown)
        self._paused_shown = None
        self._ended = None
        self.gui.close_modal(ENDED)
        if PAUSE in self.shown:
            self.show_paused(False)

    def show_paused(self, paused: bool | None) -> None:
        """Show Resume while paused, Pause while running, neither with None (ended)."""
        if PAUSE not in self.shown or paused is self._paused_shown:
            return
        self.gui.set("controls/pause", visible=paused is False)
        self.gui.set("controls/start", visible=paused is True)
        self._paused_shown = paused

    def show_ended(self, result: str | None) -> None:
        """Open the end-of-session window over the page with `result` (with Reset where it
        is shown, and Close) and hide E-STOP and the sliders; None closes it and shows them
        again (a new session runs)."""
        if result == self._ended:
            return
        self._ended = result
        # An ended session has nothing to stop or tune: only Reset stays (where shown).
        for g in (ESTOP, IMPEDANCE):
            for key in self._keys(g):
                self.gui.set(key, visible=g in self.shown and result is None)
        if result is None:
            self.gui.close_modal(ENDED)
            return
        buttons: list[tuple[str, Callable[[], None]]] = []
        if RESET in self.shown:
            buttons.append(("Reset", lambda: self.commands.put(Reset())))
        buttons.append(("Close", lambda: self.gui.close_modal(ENDED)))
        self.gui.show_modal(
            ENDED, ENDED_TITLE, ended_text(result, can_reset=RESET in self.shown), buttons=buttons
        )

    def show_impedance(self, params: ImpedanceParams, note: str = "") -> None:
        """Move the sliders to `params` (what the controller runs), without sending a
        command, and show `note` under them."""
        with self._lock:
            self.impedance = params
        self._sync.on = True
        try:
            for key, *_ in IMPEDANCE_SLIDERS:
                self.gui.set(f"impedance/{key}", value=float(getattr(params, key)))
        finally:
            self._sync.on = False
        self.gui.set(IMPEDANCE_NOTE, content=note)

    def _on_arm(self, arm: str) -> None:
        if not self._syncing:
            self.commands.put(SwitchArm(arm))

    @property
    def _syncing(self) -> bool:
        return bool(getattr(self._sync, "on", False))

    def show_active_arm(self, arm: str | None) -> None:
        """Make the dropdown show the session's active arm, without sending a command."""
        if arm is None or arm not in self.arms or arm == self._shown_arm:
            return
        self._sync.on = True
        try:
            self.gui.set("controls/arm", value=arm)
        finally:
            self._sync.on = False
        self._shown_arm = arm

    def _impedance_setter(self, key: str) -> Callable[[float], None]:
        def on_change(value: float) -> None:
            if self._syncing:  # the session moved the slider (show_impedance)
                return
            with self._lock:  # two sliders moved at once must not lose either change
                self.impedance = replace(self.impedance, **{key: float(value)})
                params = self.impedance
            self.commands.put(SetImpedance(params))

        return on_change
