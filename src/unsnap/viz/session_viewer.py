"""Feed a running `Session` to the browser viewer (viz/) and its controls back to the
session. The session never waits for the viewer: frames are built only when the viewer is
due (its own rate), and the viewer draws them in its own thread.

Frames are made from the session's `Tick` records only (`frame_of`): the arms from the
joint angles, posed by the viewer's own kinematics of its model; the parts at the poses the
session knows (measured in the simulator, nominal on hardware); the candidates, selection,
arrows and hand target of the operator's view; the monitors' verdict. Nothing reads the
session's internals or the simulator, so the simulated cell, the real one (`unsnap teleop
--robot iiwa`) and a remote one draw the same way. The session's ground truth (hook states)
is not drawn: the hooks show released once the session has seen the part come off.

Controls, each handled by `SessionViewer.handle` (what a click ends in) in the session's
thread, at the end of a tick:
- E-STOP: the session's e-stop (every arm holds, the session fails as "operator e-stop").
- Pause / Resume (`pausable`): for a driver that ticks as fast as it can (`unsnap demo`),
  the session thread waits inside the tick's callback, so the simulation is not stepped at
  all while paused: session time stops and the arms stand exactly where they were
  (stepping it with the arms holding would still let contacts and the gripped part settle,
  and the monitors' clocks run). With `holds` (a driver paced by the wall clock, `unsnap
  teleop`, the simulated cell or the hardware): `Session.pause` / `resume`, the session
  goes on ticking with session time stopped and every arm commanded to hold (the hardware
  keeps being commanded; nothing jumps), and on Resume the hand is re-anchored where the
  arm holds.
- Reset (`rebuild`): the session ends and `run` starts the one `rebuild()` returns.
- Impedance sliders (`tunable`): the pulling arm's admittance K, D, M, clamped to
  `controls.IMPEDANCE_RANGE` (a note says what was asked and what runs); each change is
  kept in `impedance_changes` (session time, arm, gains) for the episode's metadata.
- Active arm: never shown; the session's phase decides which arm the hand drives
  (fixation arm until it has locked, then the pulling arm), and the HUD says which.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from unsnap.teleop.impedance import ImpedanceChange, ImpedanceParams, apply_impedance
from unsnap.teleop.phases import Failure
from unsnap.teleop.result import SessionResult
from unsnap.teleop.session import Session
from unsnap.teleop.tick import Tick
from unsnap.viz.controls import (
    ESTOP,
    IMPEDANCE,
    PAUSE,
    RESET,
    Command,
    EStop,
    Pause,
    Reset,
    SetImpedance,
    Start,
    SwitchArm,
    gains_note,
)
from unsnap.viz.frame import ViewerFrame
from unsnap.viz.tick_frames import TickFrames

RESET_NOTE = "reset by the operator"
PAUSE_POLL_S = 0.05  # [s] how often a paused session looks for the next command


class SessionViewer:
    """Draw `session` in `viewer` (a `unsnap.viz.viewer.Viewer`); call `attach()` once.

    pausable: show and handle Pause / Resume (see the module docstring; holds: through
    `Session.pause`, for a driver paced by the wall clock); rebuild: show
    Reset, which ends this session and makes `run` go on with `rebuild()`; tunable: show
    the impedance sliders (default: when the pulling arm is compliant, HYBRID, with gains
    the operator sets, not the impedance tuner's).
    """

    def __init__(
        self,
        session: Session,
        viewer: Any,
        *,
        pausable: bool = False,
        holds: bool = False,
        rebuild: Callable[[], Session] | None = None,
        tunable: bool | None = None,
    ):
        self.viewer = viewer
        self.pausable = pausable
        self.holds = holds
        self.rebuild = rebuild
        self.paused = False
        self.reset_requested = False
        self.paused_seconds = 0.0  # [s] wall time spent paused (all sessions)
        self.impedance_changes: list[ImpedanceChange] = []
        self._notes: list[str] = []
        self._tunable = tunable
        self._bind(session)

    def _bind(self, session: Session) -> None:
        self.session = session
        self.paused = False
        self.reset_requested = False
        c = session.config  # static settings: names, limits, what the controls may do
        self.tunable = (c.hybrid and not c.autotune) if self._tunable is None else self._tunable
        self._frames = TickFrames(
            target_part=c.target_part,
            force_limit=c.monitors.mount_force_limit,
            torque_limit=c.monitors.mount_torque_limit,
            hooks=tuple(h.mate for h in getattr(self.viewer.object, "hooks", ())),
        )
        self._tick: Tick | None = session.last_tick

    def shown_controls(self) -> tuple[str, ...]:
        """The control groups this driver handles (the others are hidden)."""
        return (
            ESTOP,
            *((PAUSE,) if self.pausable else ()),
            *((RESET,) if self.rebuild is not None else ()),
            *((IMPEDANCE,) if self.tunable else ()),
        )

    def attach(self) -> None:
        self.session.subscribe(self._on_tick)
        controls = self.viewer.controls
        controls.show(self.shown_controls())
        if self.tunable:  # the sliders start at what the controller runs
            controls.show_impedance(self.running_impedance(), self._gains_note())

    def _gains(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pulling arm's admittance (M, D, K) as the last Tick reports it."""
        tick = self._tick
        assert tick is not None, "the session has no record yet"
        gains = tick.arms[self.session.config.disassembly_arm].gains
        assert gains is not None, "a local session's Tick has the gains"
        return gains

    def running_impedance(self) -> ImpedanceParams:
        """The pulling arm's admittance now, as slider values (x and rx axes)."""
        return ImpedanceParams.from_gains(*self._gains())

    def _gains_note(self, gains: tuple[Any, Any, Any] | None = None) -> str:
        return gains_note(self.session.config.disassembly_arm, *(gains or self._gains()))

    # ------------------------------------------------------------ commands

    def handle(self, cmd: Command) -> None:
        """Apply one operator command to the session (the session's thread only)."""
        s = self.session
        if isinstance(cmd, EStop):
            s.estop()
            self.paused = False  # the next tick ends the session
        elif isinstance(cmd, Pause):
            if self.pausable and self.holds:
                s.pause()
            else:
                self.paused = self.pausable and not s.phase.terminal
        elif isinstance(cmd, Start):
            self.paused = False
            s.resume()
        elif isinstance(cmd, Reset):
            if self.rebuild is not None:
                self.reset_requested = True
                self.paused = False
                if not s.phase.terminal:
                    s.abort(Failure.ESTOP, RESET_NOTE)
        elif isinstance(cmd, SetImpedance):
            if self.tunable:
                self.set_impedance(cmd.params)
        elif isinstance(cmd, SwitchArm):
            pass  # not shown: the session's phase decides the active arm

    def set_impedance(self, params: ImpedanceParams) -> ImpedanceChange:
        """Give the pulling arm's admittance the gains of `params` (clamped to the range the
        sliders offer), move the sliders to what runs, and keep the change."""
        change = apply_impedance(self.session, params)
        self.impedance_changes.append(change)
        t, arm, (M, D, K) = change.t, change.arm, (change.mass, change.damping, change.stiffness)
        self._notes = [
            f"t={t:.2f}s {arm}: K {K[0]:.0f} N/m, D {D[0]:.0f} N s/m, M {M[0]:.1f} kg set"
        ]
        note = self._gains_note((np.array(M), np.array(D), np.array(K)))
        if change.notes:
            note = "⚠ " + "; ".join(change.notes) + "  \n" + note
        self.viewer.controls.show_impedance(change.applied, note)
        return change

    def _on_tick(self, tick: Tick) -> None:
        self._tick = tick
        for cmd in self.viewer.commands.drain():
            self.handle(cmd)
        if self.viewer.commands.estop.is_set() and not self.reset_requested:
            self.session.estop()
            self.paused = False
        if self.paused:
            self._hold_paused()
        if self.viewer.due() or tick.phase.terminal:
            self.viewer.submit(self.frame())

    def _hold_paused(self) -> None:
        """Wait here, in the session's thread, until Resume, E-STOP or Reset: nothing is
        stepped meanwhile."""
        t0 = time.monotonic()
        self.viewer.submit(self.frame())
        while self.paused:
            cmd = self.viewer.commands.get(timeout=PAUSE_POLL_S)
            if cmd is not None:
                self.handle(cmd)
            elif self.viewer.commands.estop.is_set():
                self.handle(EStop())
        self.paused_seconds += time.monotonic() - t0

    # ------------------------------------------------------------ running

    def run(
        self,
        *,
        linger: float = 0.0,
        on_end: Callable[[Session, SessionResult], None] | None = None,
        drive: Callable[[Session], SessionResult] | None = None,
    ) -> tuple[Session, SessionResult]:
        """Run the session to its end (`drive(session)`, default `Session.run`: a driver that
        ticks it until it ends); a Reset (before the end, or within `linger` [s] of wall
        time after it) goes on with a new session. `on_end(session, result)` is called when
        a session ends by itself, before the linger. Returns the last session and its
        result (wall time without the waits of a demo's pause)."""
        while True:
            paused0 = self.paused_seconds
            result = self.session.run() if drive is None else drive(self.session)
            result = replace(
                result, wall_time=max(result.wall_time - (self.paused_seconds - paused0), 0.0)
            )
            self.viewer.submit(self.frame())
            if not self.reset_requested and on_end is not None:
                on_end(self.session, result)
            if not self.reset_requested:
                end = time.monotonic() + linger
                while not self.reset_requested and (left := end - time.monotonic()) > 0:
                    cmd = self.viewer.commands.get(timeout=min(PAUSE_POLL_S, left))
                    if cmd is not None:
                        self.handle(cmd)
            if not self.reset_requested or self.rebuild is None:
                return self.session, result
            self._restart(self.rebuild())

    def _restart(self, session: Session) -> None:
        self.viewer.commands.drain()  # what was clicked for the old session
        self.viewer.commands.estop.clear()
        self._notes = []
        self._bind(session)
        self.attach()  # the sliders go back to the new controller's own gains
        self.viewer.submit(self.frame())

    def frame(self) -> ViewerFrame:
        """The frame of the last Tick this bridge got (before the first: the session's
        record of the cell as it found it)."""
        tick = self._tick
        assert tick is not None, "the session has no record yet"
        return self.frame_of(tick)

    def frame_of(self, tick: Tick) -> ViewerFrame:
        """What the viewer draws of `tick` (nothing else is read)."""
        return self._frames.frame(
            tick,
            paused=self.paused,
            notes=tuple(self._notes),
            ended=not self.reset_requested,
        )
