"""Feed a running `Session` to the browser viewer (viz/) and its controls back to the
session. The session never waits for the viewer: frames are built only when the viewer is
due (its own rate), and the viewer draws them in its own thread.

Controls, each handled by `SessionViewer.handle` (what a click ends in) in the session's
thread, at the end of a tick:
- E-STOP: the session's e-stop (every arm holds, the session fails as "operator e-stop").
- Pause / Resume (`pausable`): the session thread waits inside the tick's callback, so the
  simulation is not stepped at all while paused: session time stops and the arms stand
  exactly where they were (stepping it with the arms holding would still let contacts and
  the gripped part settle, and the monitors' clocks run). Only for a driver that ticks as
  fast as it can (`unsnap demo`); a driver paced by the wall clock would catch up after it.
- Reset (`rebuild`): the session ends and `run` starts the one `rebuild()` returns.
- Impedance sliders (`tunable`): the pulling arm's admittance K, D, M, clamped to
  `controls.IMPEDANCE_RANGE` (a note says what was asked and what runs); each change is
  kept in `impedance_changes` (session time, arm, gains) for the episode's metadata.
- Active arm: never shown; the session's phase decides which arm the hand drives
  (fixation arm until it has locked, then the pulling arm), and the HUD says which.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from unsnap.geometry.se3 import transform_inverse
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.result import SessionResult
from unsnap.teleop.session import T_FLANGE_TCP, Session
from unsnap.teleop.tick import Tick
from unsnap.viz.controls import (
    ESTOP,
    IMPEDANCE,
    PAUSE,
    RESET,
    Command,
    EStop,
    ImpedanceParams,
    Pause,
    Reset,
    SetImpedance,
    Start,
    SwitchArm,
    clamp_impedance,
)
from unsnap.viz.frame import (
    ArmStatus,
    BodyPoses,
    DirectionView,
    GraspCandidates,
    HandView,
    ViewerFrame,
)

# Session notes that are information, not warnings.
_INFO_NOTE = re.compile(r"candidates reachable$")
RESET_NOTE = "reset by the operator"
PAUSE_POLL_S = 0.05  # [s] how often a paused session looks for the next command


@dataclass(frozen=True)
class ImpedanceChange:
    """One operator change of the admittance: session time t [s], the arm, and the gains
    applied per axis (x, y, z, rx, ry, rz): mass [kg, kg m^2], damping [N s/m, N m s/rad],
    stiffness [N/m, N m/rad]."""

    t: float
    arm: str
    mass: tuple[float, ...]
    damping: tuple[float, ...]
    stiffness: tuple[float, ...]

    def as_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "arm": self.arm,
            "mass": list(self.mass),
            "damping": list(self.damping),
            "stiffness": list(self.stiffness),
        }


def gains_of(p: ImpedanceParams) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(mass, damping, stiffness), 6 values each, of `p` (the same values on x, y, z)."""
    return (
        (p.mass,) * 3 + (p.rot_inertia,) * 3,
        (p.damping,) * 3 + (p.rot_damping,) * 3,
        (p.stiffness,) * 3 + (p.rot_stiffness,) * 3,
    )


def result_line(session: Session) -> str | None:
    """The banner's text once `session` has ended; None while it runs."""
    if not session.phase.terminal:
        return None
    log = session.log
    if log.failure is None:
        rel = log.time_of(Phase.RELEASED)
        off = "" if rel is None else f", released at {rel:.2f} s"
        return f"SUCCESS: {session.config.target_part} taken off{off}"
    note = log.transitions[-1].note if log.transitions else ""
    why = f" ({note})" if note and note != log.failure.value else ""
    return f"FAILED at {session.t:.2f} s: {log.failure.value}{why}"


class SessionViewer:
    """Draw `session` in `viewer` (a `unsnap.viz.viewer.Viewer`); call `attach()` once.

    pausable: show and handle Pause / Resume (see the module docstring); rebuild: show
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
        rebuild: Callable[[], Session] | None = None,
        tunable: bool | None = None,
    ):
        self.viewer = viewer
        self.pausable = pausable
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
        c = session.config
        self.tunable = (c.hybrid and not c.autotune) if self._tunable is None else self._tunable
        self._grasps: dict[str, GraspCandidates] = {}
        for part, a in session.affordances.items():
            n = len(a.quality)
            opening = a.opening if a.opening is not None else np.full(n, 0.01)
            arm = c.fixation_arm if part == c.fixation_part else c.disassembly_arm
            self._grasps[part] = GraspCandidates(
                part, a.T_part_gripper, opening, a.quality, arm=arm
            )
        self._directions = self._arrows()

    def _arrows(self) -> tuple[DirectionView, ...]:
        c = self.session.config
        a = self.session.affordances[c.target_part]
        if not a.arrows:
            return ()
        steps = np.array([ar.direction * ar.length for ar in a.arrows])
        return (
            DirectionView(
                mate=f"{c.target_part} pull",
                part=c.target_part,
                origin=a.arrows[0].start,
                steps=steps[:2],
                kind="diagonal" if len(steps) >= 2 else "horizontal",
                peak_force=float(a.peak_force),
            ),
        )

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

    def running_impedance(self) -> ImpedanceParams:
        """The pulling arm's admittance now, as slider values (x and rx axes)."""
        arm = self.session.config.disassembly_arm
        M, D, K = self.session.controllers[arm].admittance.gains
        return ImpedanceParams(
            mass=float(M[0]),
            stiffness=float(K[0]),
            damping_ratio=float(D[0] / (2.0 * math.sqrt(K[0] * M[0]))),
            rot_inertia=float(M[3]),
            rot_stiffness=float(K[3]),
            rot_damping_ratio=float(D[3] / (2.0 * math.sqrt(K[3] * M[3]))),
        )

    def _gains_note(self) -> str:
        arm = self.session.config.disassembly_arm
        M, D, K = self.session.controllers[arm].admittance.gains
        return (
            f"{arm} arm runs K {K[0]:.0f} N/m, D {D[0]:.0f} N s/m, M {M[0]:.1f} kg; "
            f"rot K {K[3]:.1f}, D {D[3]:.1f}, M {M[3]:.2f}"
        )

    # ------------------------------------------------------------ commands

    def handle(self, cmd: Command) -> None:
        """Apply one operator command to the session (the session's thread only)."""
        s = self.session
        if isinstance(cmd, EStop):
            s.estop()
            self.paused = False  # the next tick ends the session
        elif isinstance(cmd, Pause):
            self.paused = self.pausable and not s.phase.terminal
        elif isinstance(cmd, Start):
            self.paused = False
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
        s = self.session
        arm = s.config.disassembly_arm
        applied, notes = clamp_impedance(params)
        M, D, K = gains_of(applied)
        s.controllers[arm].admittance.set_gains(M, D, K)
        change = ImpedanceChange(t=s.t, arm=arm, mass=M, damping=D, stiffness=K)
        self.impedance_changes.append(change)
        self._notes = [
            f"t={s.t:.2f}s {arm}: K {K[0]:.0f} N/m, D {D[0]:.0f} N s/m, M {M[0]:.1f} kg set"
        ]
        note = self._gains_note()
        if notes:
            note = "⚠ " + "; ".join(notes) + "  \n" + note
        self.viewer.controls.show_impedance(applied, note)
        return change

    def _on_tick(self, tick: Tick) -> None:
        session = self.session
        for cmd in self.viewer.commands.drain():
            self.handle(cmd)
        if self.viewer.commands.estop.is_set() and not self.reset_requested:
            session.estop()
            self.paused = False
        if self.paused:
            self._hold_paused()
        if self.viewer.due() or session.phase.terminal:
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
    ) -> tuple[Session, SessionResult]:
        """Run the session to its end; a Reset (before the end, or within `linger` [s] of
        wall time after it) goes on with a new session. `on_end(session, result)` is called
        when a session ends by itself, before the linger. Returns the last session and its
        result (wall time without the pauses)."""
        while True:
            paused0 = self.paused_seconds
            result = self.session.run()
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
        s = self.session
        c = s.config
        arms = []
        for name in s.arm_names:
            cmd = s._last_cmd.get(name)
            w = s.last_wrenches.get(name, np.zeros(6))
            arms.append(
                ArmStatus(
                    name=name,
                    wrench=w,
                    force_limit=c.monitors.mount_force_limit,
                    torque_limit=c.monitors.mount_torque_limit,
                    mode=str(cmd.status.mode).upper() if cmd is not None else "",
                    gripper_width=s.cell.grippers[name].read_state().width,
                )
            )
        grasps = []
        active_part = s._part_for(s.active_arm)
        for part, g in self._grasps.items():
            in_reach = None
            if part == active_part and s._selector is not None and s._selector.current is not None:
                in_reach = s._selector.current.index
            chosen = None
            held = next((h for h in s._held.values() if h.part == part), None) or (
                s._grasp if s._grasp is not None and s._grasp.part == part else None
            )
            if held is not None:
                T_part = transform_inverse(s._T_part0[part])
                T = T_part @ held.T_world_tcp @ transform_inverse(T_FLANGE_TCP)
                d = np.linalg.norm(g.T_part_gripper[:, :3, 3] - T[:3, 3], axis=1)
                chosen = int(np.argmin(d)) if len(d) else None
            grasps.append(replace(g, in_reach=in_reach, chosen=chosen))
        hooks: dict[str, bool] = {}
        if s.hook_truth is not None:
            hooks = {k: v == "engaged" for k, v in s.hook_truth().states.items()}
        hand = None
        if s.last_hand is not None:
            T_hand = s.last_hand.T_world_target if s.last_hand.valid else None
            hand = HandView(T_world_hand=T_hand, grip=float(s.last_hand.grip_closed), target=T_hand)
        notes = tuple(n for n in s.notes if _INFO_NOTE.search(n)) + tuple(self._notes)
        warnings = tuple(n for n in s.notes if not _INFO_NOTE.search(n))[-3:]
        result = None if self.reset_requested else result_line(s)
        return ViewerFrame(
            t=s.t,
            phase=s.phase.value,
            bodies=BodyPoses.capture(s.cell.data),
            arms=tuple(arms),
            active_arm=s.active_arm,
            hand=hand,
            grasps=tuple(grasps),
            directions=self._directions,
            hooks_engaged=hooks,
            warnings=warnings,
            notes=notes,
            paused=self.paused,
            result=result,
        )
