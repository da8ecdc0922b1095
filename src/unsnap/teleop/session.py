"""The fix-and-disassemble session: the one place that knows the whole chain (DESIGN §1).

Per control tick: read both arms, compensate and rotate the wrist wrenches, show the
operator the scene (`OperatorView`) and take the hand command, run the phase logic
(approach -> snap to a grasp candidate -> align and grasp -> lock / pull), tick each arm's
controller, send the joint commands, advance the simulation and run the monitors (slip,
mount overload, range of motion, snap-fit damage, timeout, e-stop: teleop/monitors.py).
Every piece it calls lives in its own module (the grasp staging in teleop/grasping.py);
this file only sequences them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, Protocol, TypeVar

import numpy as np

from unsnap.affordance.selection import GraspSelector
from unsnap.control.arm_controller import ArmCommand, ArmController, ArmControllerConfig
from unsnap.control.impedance_tuner import TunerConfig
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.control.modes import ArmMode
from unsnap.control.wrench_guard import GuardAction
from unsnap.errors import ConfigError, HardwareError
from unsnap.geometry.se3 import F64, matrix_to_quat, pose_deviation, transform_inverse
from unsnap.models.hande import HANDE
from unsnap.robots.base import ArmState
from unsnap.robots.cell import CellBackend
from unsnap.robots.ft import ToolLoadCompensation
from unsnap.robots.sim.sim import SimCell
from unsnap.teleop.backend import SimBackend
from unsnap.teleop.grasping import Grasp, backed_off, preshape
from unsnap.teleop.mapping import Clutch
from unsnap.teleop.monitors import HookTruth, Monitors, Verdict
from unsnap.teleop.phases import Failure, Phase, PhaseLog
from unsnap.teleop.pull_guide import PullGuide
from unsnap.teleop.recorder import EpisodeRecorder
from unsnap.teleop.result import SessionResult
from unsnap.teleop.session_config import SessionConfig
from unsnap.teleop.tick import ArmTick, GroundTruth, Selection, Tick
from unsnap.teleop.tick_recorder import TickRecorder
from unsnap.teleop.view import Arrow, Candidate, HandCommand, OperatorView

T_FLANGE_TCP = HANDE.T_flange_tcp()
# Release without part tracking: the wrist force has fallen to this fraction of the pull's
# peak, or below the floor [N] (what a released part in the fingers leaves: its swing).
RELEASE_FORCE_FRACTION = 0.3
RELEASE_FORCE_FLOOR = 5.0
T_TCP_FLANGE = transform_inverse(T_FLANGE_TCP)
Subscriber = TypeVar("Subscriber", bound=Callable[[Tick], None])


class OperatorSource(Protocol):
    def act(self, view: OperatorView) -> HandCommand: ...


@dataclass(frozen=True)
class PartAffordance:
    """What the system knows and shows about one part, in the part's own frame.

    body: the part's body in the simulator; T_part_gripper: (n, 4, 4) grasp candidates
    (gripper flange poses) best first; quality: (n,); arrows: disassembly arrows in the part
    frame; peak_force: the affordance's expected peak pull force [N] (nan if unknown).
    """

    body: str
    T_part_gripper: F64
    quality: F64
    arrows: tuple[Arrow, ...] = ()
    peak_force: float = math.nan
    opening: F64 | None = None  # (n,) [m] jaw opening the candidate was checked at


class Session:
    """One fix-and-disassemble run on a `CellBackend` (a `SimCell` is wrapped in a
    `SimBackend` with ground truth), driven by an operator source.

    Each tick ends in a `Tick` record (teleop/tick.py), returned by `tick()`, kept as
    `last_tick` and handed to every subscriber (`subscribe(fn)`), in the order they
    subscribed, in the session's thread."""

    def __init__(
        self,
        cell: SimCell | CellBackend,
        operator: OperatorSource,
        affordances: dict[str, PartAffordance],
        config: SessionConfig | None = None,
        *,
        controller: ArmControllerConfig | None = None,
        hook_truth: Callable[[], HookTruth] | None = None,
        recorder: EpisodeRecorder | None = None,
        seed: int | None = None,
    ):
        self.config = cfg = config or SessionConfig()
        self._paused = False
        self._t_paused = 0.0  # [s] session time when the pause began
        backend: CellBackend = (
            SimBackend(cell, cfg.control_period) if isinstance(cell, SimCell) else cell
        )
        self.backend = backend
        self.operator = operator
        self.seed = seed
        self.hook_truth = hook_truth
        self.recorder = recorder
        self._subscribers: list[Callable[[Tick], None]] = []
        self.last_tick: Tick | None = None
        self._known: dict[str, F64] = {}  # part -> the pose last read from the backend
        self._last_hooks: HookTruth | None = None
        self._chosen: dict[str, int] = {}  # arm -> the candidate its grasp started from
        self._notes_seen: tuple[str, ...] = ()
        self._published_transitions = 0
        self._verdict: Verdict | None = None
        self._selection = Selection()
        for role, part in (("fixation_part", cfg.fixation_part), ("target_part", cfg.target_part)):
            if part not in affordances:
                raise ConfigError(
                    f"no affordance for part {part!r}; have {sorted(affordances)}", field=role
                )
        self.affordances = affordances
        self._release_force = float(affordances[cfg.target_part].peak_force)
        arm_names = [m.name for m in backend.mounts]
        used = [cfg.fixation_arm, cfg.disassembly_arm] if cfg.dual_arm else [cfg.disassembly_arm]
        for a in used:
            if a not in arm_names:
                raise ConfigError(f"unknown arm {a!r}; the cell has {arm_names}", field="arms")
        self.arm_names = arm_names
        dt = backend.control_period

        base = controller or ArmControllerConfig()
        if controller is None:
            # The controller's guard protects the same rating the monitor enforces.
            wrench = replace(
                base.safety.wrench,
                force_limit=cfg.monitors.mount_force_limit,
                torque_limit=cfg.monitors.mount_torque_limit,
            )
            base = replace(base, safety=replace(base.safety, wrench=wrench))
        self.controllers: dict[str, ArmController] = {}
        self._meas_kin: dict[str, ArmKinematics] = {}
        self.compensation: dict[str, ToolLoadCompensation] = {}
        for mount in backend.mounts:
            T_base = T_world_base_from_mount(mount.base_pos, mount.base_yaw)
            ccfg = base
            if mount.name == cfg.disassembly_arm and not cfg.hybrid:
                # The paper's position-control baseline: the mount wrench is only watched.
                wrench = replace(base.safety.wrench, action=GuardAction.MONITOR)
                ccfg = replace(base, safety=replace(base.safety, wrench=wrench))
            if mount.name == cfg.disassembly_arm and cfg.autotune and ccfg.tuner is None:
                ccfg = replace(ccfg, tuner=TunerConfig())
            self.controllers[mount.name] = ArmController(
                ArmKinematics(T_base), ccfg, dt=dt, name=mount.name
            )
            self._meas_kin[mount.name] = ArmKinematics(T_base)
            self.compensation[mount.name] = ToolLoadCompensation(
                HANDE.total_mass, HANDE.center_of_mass.copy()
            )

        self.log = PhaseLog(Phase.FIXATION_APPROACH if cfg.dual_arm else Phase.DISASSEMBLY_APPROACH)
        self.active_arm = cfg.fixation_arm if cfg.dual_arm else cfg.disassembly_arm
        self.t0 = backend.t
        self._estop = False
        self._stopped = False
        self._asking_operator = False
        self._view_candidates: dict[str, tuple[Candidate, ...]] = {}
        self._view_arrows: tuple[Arrow, ...] = ()
        self._grasp: Grasp | None = None
        self._held: dict[str, Grasp] = {}
        self._selector: GraspSelector | None = None
        self._selector_part = ""
        self._in_reach_since: float | None = None
        self._in_reach_index: int | None = None
        self._attempts = 0
        self._clutch = Clutch()
        # what the clutch engages the hand to after a resume: the last tick's hand target
        self._resume_target: F64 | None = None
        self._released_at: float | None = None
        self._last_cmd: dict[str, ArmCommand] = {}
        self._hold_T: dict[str, F64] = {}
        self._p_seat = self._relative_pose(cfg.target_part)
        T0 = backend.part_pose(affordances[cfg.fixation_part].body)
        self._p0, self._q0 = T0[:3, 3].copy(), matrix_to_quat(T0[:3, :3])
        self._dev_t: list[float] = []
        self._dev: list[float] = []
        # The failure monitors and the peak loads they record (peak_force, ... below).
        self.monitors = Monitors(
            backend,
            arm_names=arm_names,
            compensation=self.compensation,
            kinematics=self._meas_kin,
            bodies={p: a.body for p, a in affordances.items()},
            with_hooks=hook_truth is not None,
        )
        self.last_hand: HandCommand | None = None
        # (6,) compensated external wrench per arm of the last tick [N, N m], world frame
        self.last_wrenches: dict[str, F64] = {}
        self.last_view: OperatorView | None = None
        self.notes: list[str] = []
        self._T_part0 = {p: backend.part_pose(a.body) for p, a in affordances.items()}
        self._known.update(self._T_part0)
        # Without part tracking: the release is seen as the pulling arm moving off with the
        # wrist force gone (the pull's peak force, and where the pull started).
        self._pull_peak = 0.0
        self._pull_start_p: F64 | None = None
        # The grasp's orientation the pull keeps (pull_orientation "hold"), else None.
        self._R_pull: F64 | None = None
        self._guide: PullGuide | None = None  # the pull along the arrows, once it started
        states0: dict[str, ArmState] = {}
        for name in arm_names:
            st = states0[name] = backend.arms[name].read_state()
            self._meas_kin[name].update(st.q)  # so view() is right before the first tick
            self.controllers[name].reset(st)
            self._hold_T[name] = self.controllers[name].T_world_cmd.copy()
        if cfg.reachable_only:
            self._keep_reachable(used)
        self._settled_tare_pending: set[str] = set()
        if recorder is not None:  # so a killed run's chunks say which arms, phases, rates
            recorder.add_start_meta(self.record_meta())
            self.subscribe(TickRecorder(recorder))  # the first subscriber: it samples Ticks
        self.last_tick = self._start_tick(states0)

    def _start_tick(self, states: dict[str, ArmState]) -> Tick:
        """The record of the cell before the first tick (no commands yet; not published):
        what a viewer shows until the session runs."""
        view = self.view()
        arms = {}
        for name in self.arm_names:
            st = states[name]
            g = self.backend.grippers[name].read_state()
            w = self.compensation[name].external_wrench_world(
                st.wrench_mount, self._meas_kin[name].T_world_ft()[:3, :3]
            )
            ctrl = self.controllers[name]
            arms[name] = ArmTick(
                name,
                st.q,
                view.T_world_tcp[name],
                ctrl.mode,
                g.width,
                g.force_limit,
                w,
                math.nan,
                None,
                ctrl.admittance.gains,
                st.dq,
                g.target_width,
                ctrl.tuner.output() if ctrl.tuner is not None else None,
            )
        measured = self.backend.tracks_parts
        poses = dict(self._known)
        return Tick(
            self.t,
            self.phase,
            arms,
            poses,
            measured,
            view,
            self._selection,
            None,
            None,
            self._release_force,
            truth=GroundTruth(self._true_poses()) if measured else None,
        )

    # ------------------------------------------------------------------ helpers

    def _keep_reachable(self, arms: list[str]) -> None:
        """Show each arm only the candidates of its part that its IK can reach."""
        from unsnap.teleop.reachability import reachable_mask

        for arm in arms:
            part = self._part_for(arm)
            a = self.affordances[part]
            T_tcp = self._candidates_world(part) @ T_FLANGE_TCP
            q = self.backend.arms[arm].read_state().q
            ctrl = self.controllers[arm]
            mask = reachable_mask(
                ctrl.kin,
                q,
                T_tcp,
                pregrasp_distance=self.config.pregrasp_distance,
                rom=ctrl.rom.config,
                control_period=ctrl.dt,
                limits=ctrl.safety.config.limits,
            )
            self.notes.append(
                f"{arm}: {int(mask.sum())} of {len(mask)} {part} candidates reachable"
            )
            if not mask.any():
                raise ConfigError(
                    f"the {arm} arm can reach none of the {len(mask)} grasp candidates on {part}",
                    field="affordances",
                )
            self.affordances = {
                **self.affordances,
                part: replace(a, T_part_gripper=a.T_part_gripper[mask], quality=a.quality[mask]),
            }

    @property
    def peak_force(self) -> dict[str, float]:
        """Largest mount force per arm so far [N]."""
        return self.monitors.peak_force

    @property
    def peak_torque(self) -> dict[str, float]:
        """Largest mount torque per arm so far [N m]."""
        return self.monitors.peak_torque

    @property
    def peak_by_phase(self) -> dict[tuple[str, str], float]:
        """(arm, phase value) -> largest mount force in that phase so far [N]."""
        return self.monitors.peak_by_phase

    @property
    def peak_hook(self) -> float:
        """Largest single snap-fit force so far [N] (nan without hook truth)."""
        return self.monitors.peak_hook

    @property
    def cell(self) -> SimCell:
        """The simulated cell under this session (a hardware session has none)."""
        if not isinstance(self.backend, SimBackend):
            raise ConfigError("this session runs on hardware: there is no simulated cell")
        return self.backend.cell

    @property
    def steps_per_tick(self) -> int:
        """Simulation steps per control tick (1 on hardware)."""
        return self.backend.steps_per_tick if isinstance(self.backend, SimBackend) else 1

    @property
    def t(self) -> float:
        """Session time [s]: the backend's since the start, less the pauses."""
        if self._paused:
            return self._t_paused
        return self.backend.t - self.t0

    @property
    def phase(self) -> Phase:
        return self.log.phase

    def subscribe(self, fn: Subscriber) -> Subscriber:
        """Call `fn(tick)` at the end of every tick from now on (and once more with the
        final record when the session ends outside a tick: an abort, a device fault).
        Returns `fn`."""
        self._subscribers.append(fn)
        return fn

    @property
    def subscribers(self) -> tuple[Callable[[Tick], None], ...]:
        return tuple(self._subscribers)

    def unsubscribe(self, fn: Callable[[Tick], None]) -> None:
        """Stop calling `fn` (unknown ones are ignored)."""
        if fn in self._subscribers:
            self._subscribers.remove(fn)

    def start_clock(self) -> None:
        """Session time starts now (before the first tick: on hardware, whose clock is the
        wall clock, once the operator is there)."""
        if self.log.transitions or self._last_cmd:
            raise ConfigError("the session has already ticked", field="start_clock")
        self.t0 = self.backend.t
        self.last_tick = self.last_tick._replace(t=self.t) if self.last_tick else None

    @property
    def paused(self) -> bool:
        return self._paused and not self.phase.terminal

    def pause(self) -> None:
        """Hold the session from the next tick on, until `resume()`: session time stops;
        each tick commands every arm to where its last command put it (the hardware keeps
        being commanded every period, so it holds and never jumps; the simulator is not
        stepped at all, the tick waits one control period instead), runs the monitors (an
        e-stop or an overload still ends the session) and publishes the last Tick again,
        marked paused, with the joints read now. The operator is not asked meanwhile (an
        operator source with a `hold(view)` method is told instead, to keep its link)."""
        if not self._paused and not self.phase.terminal:
            self._t_paused = self.t
            self._paused = True

    def resume(self) -> None:
        """Go on after `pause()`, session time from where it stopped. The operator's hand
        is re-anchored: the clutch engages again with the hand's pose at the resume paired
        with the target the hand had set when the pause began (not with the arm's held
        command, which lags a moving hand: anchoring there would offset every later
        target by that lag), and the pull guide counts the hand's motion from there, so a
        hand moved meanwhile moves nothing and a hand held still goes on as before."""
        if self._paused:
            self._paused = False
            self.t0 = self.backend.t - self._t_paused  # the time goes on from the pause
            last = self.last_tick  # its hand target: where the hand pointed at the pause
            engaged = last is not None and self._clutch.engaged
            self._resume_target = last.hand_target if last is not None and engaged else None
            self._clutch.release()
            if self._guide is not None:
                self._guide.reanchor()

    def estop(self) -> None:
        """Operator e-stop: every arm holds, the session ends as failed (reason ESTOP)."""
        self._estop = True

    def abort(self, reason: Failure, note: str = "") -> None:
        """End the session now as failed for `reason` (e.g. OPERATOR_LOST from a transport);
        every arm holds still. The subscribers get the final record at the next `tick()` or
        when `run()` returns, not from inside this call (it may come from a subscriber)."""
        self.log.fail(self.t, reason, note)
        if not self._stopped:
            self._hold_all()

    def set_admittance(self, arm: str, mass: Any, damping: Any, stiffness: Any) -> None:
        """Give `arm`'s admittance new per-axis gains (6,) each (`AdmittanceFilter.set_gains`:
        same ranges, the filter's state is kept); the next Ticks report them."""
        if arm not in self.controllers:
            raise ConfigError(f"unknown arm {arm!r}; the cell has {self.arm_names}", field="arm")
        self.controllers[arm].admittance.set_gains(mass, damping, stiffness)

    def _relative_pose(self, part: str) -> F64:
        """The target part's pose in the fixation part's frame (its seat), as the backend
        knows them (nominal poses when nothing tracks the parts)."""
        fix = self.config.fixation_part
        return transform_inverse(self._read_part(fix)) @ self._read_part(part)

    def _read_part(self, part: str) -> F64:
        """(4, 4) the backend's pose of `part` (an affordance's part, or a body name), kept
        as what the session knows of it (the Tick's part poses)."""
        a = self.affordances.get(part)
        T = self.backend.part_pose(a.body if a is not None else part)
        if a is not None:
            self._known[part] = T
        return T

    def _candidates_world(self, part: str) -> F64:
        """(n, 4, 4) gripper (flange) candidates where the system believes the part is: its
        pose at the start of the session (there is no object tracking)."""
        a = self.affordances[part]
        return np.einsum("ij,njk->nik", self._T_part0[part], a.T_part_gripper)

    def _arrows_world(self, part: str) -> tuple[Arrow, ...]:
        T = self._T_part0[part]
        R, p = T[:3, :3], T[:3, 3]
        return tuple(
            Arrow(R @ a.start + p, R @ a.direction, a.length) for a in self.affordances[part].arrows
        )

    def _true_poses(self) -> dict[str, F64]:
        """part -> (4, 4) the simulator's pose of every part now (the Tick's ground truth)."""
        return {p: self.backend.part_pose(a.body) for p, a in self.affordances.items()}

    def _part_for(self, arm: str) -> str:
        c = self.config
        return c.fixation_part if (c.dual_arm and arm == c.fixation_arm) else c.target_part

    def _tcp(self, arm: str) -> F64:
        """Measured TCP pose from the controller's own kinematics of the measured joints."""
        kin = self._meas_kin[arm]
        return kin.T_world_tcp()

    # ------------------------------------------------------------------ the view

    def view(self) -> OperatorView:
        c = self.config
        tcp = {name: self._tcp(name) for name in self.arm_names}
        cands: tuple[Candidate, ...] = ()
        arrows: tuple[Arrow, ...] = ()
        part = self._part_for(self.active_arm)
        # Without the affordance the operator still sees the part; the operator model uses
        # the feasible grasps only through much larger aiming errors (teleop/operator.py).
        # Candidates and arrows sit where the part was at the start: built once.
        cands = self._view_candidates.get(part) or ()
        if not cands:
            Tk = self._candidates_world(part)
            q = self.affordances[part].quality
            cands = tuple(Candidate(Tk[i] @ T_FLANGE_TCP, float(q[i])) for i in range(len(Tk)))
            self._view_candidates[part] = cands
        if c.affordance and self.phase in (Phase.PULL, Phase.DISASSEMBLY_GRASP, Phase.RELEASED):
            arrows = self._view_arrows or self._arrows_world(c.target_part)
            self._view_arrows = arrows
        return OperatorView(
            t=self.t,
            phase=self.phase,
            active_arm=self.active_arm,
            T_world_tcp=tcp,
            candidates=cands,
            arrows=arrows,
            affordance_shown=c.affordance,
            part_released=self._released_at is not None,
        )

    # ------------------------------------------------------------------ phase logic

    def _start_grasp(self, arm: str, T_world_tcp: F64, how: str, index: int | None = None) -> None:
        part = self._part_for(arm)
        T = T_world_tcp.copy()
        if index is not None:
            # A planned candidate: stop a little short of its depth, pre-shape the jaws.
            T = backed_off(T_world_tcp, self.config.insert_backoff)
            a = self.affordances[part]
            if a.opening is not None:
                preshape(self.backend.grippers[arm], float(a.opening[index]))
        self._grasp = Grasp(arm, part, T, t_stage=self.t)
        if index is not None:
            self._chosen[arm] = index
        else:
            self._chosen.pop(arm, None)
        self._attempts += 1
        dst = (
            Phase.FIXATION_GRASP
            if self.phase is Phase.FIXATION_APPROACH
            else Phase.DISASSEMBLY_GRASP
        )
        self.log.go(self.t, dst, f"{arm} -> {part} ({how})")
        if how == "hand":  # no alignment: close where the hand is
            self._grasp.close(self.backend.grippers[arm], self.config.grip_speed)

    def _approach(self, hand: HandCommand, T_target: F64 | None) -> None:
        c = self.config
        arm = self.active_arm
        if c.affordance:
            part = self._part_for(arm)
            if self._selector is None or self._selector_part != part:
                self._selector = GraspSelector(
                    self._candidates_world(part),
                    tcp_offset=HANDE.tcp_offset,
                    quality=self.affordances[part].quality,
                    config=c.selection,
                )
                self._selector_part = part
                self._in_reach_since = None
            sel = self._selector.update(T_target @ T_TCP_FLANGE) if T_target is not None else None
            if sel is None:
                self._in_reach_since, self._in_reach_index = None, None
                return
            if self._in_reach_index != sel.index:
                self._in_reach_since, self._in_reach_index = self.t, sel.index
            if self.t - (self._in_reach_since or self.t) >= c.snap_dwell:
                self._start_grasp(
                    arm, sel.T_world_gripper @ T_FLANGE_TCP, f"candidate {sel.index}", sel.index
                )
        elif hand.grip_closed and T_target is not None:
            self._start_grasp(arm, self.controllers[arm].T_world_cmd, "hand")

    def _advance_grasp(self) -> None:
        g = self._grasp
        assert g is not None
        now = self.t
        step = g.advance(now, self._tcp(g.arm), self.backend.grippers[g.arm], self.config)
        if step is None:
            return
        if step.failure:
            self._grasp_failed(step.failure)
        elif step.settled:
            self._hold_grasp(g, now)

    def _hold_grasp(self, g: Grasp, now: float) -> None:
        """A settled grasp: keep where it sits on the part, then lock the fixation arm or
        start the pull."""
        c = self.config
        body = self.affordances[g.part].body
        g.T_part_tcp = self.backend.grasp_pose(g.arm, body)
        g.width = self.backend.grippers[g.arm].read_state().width
        self._held[g.arm] = g
        self._grasp = None
        if self.phase is Phase.FIXATION_GRASP:
            self.controllers[g.arm].set_mode(ArmMode.LOCKED)
            self.log.go(now, Phase.FIXATION_LOCKED, f"{g.arm} locked on {g.part}")
            self.active_arm = c.disassembly_arm
            self._selector = None
            self._attempts = 0
            self.log.go(now, Phase.DISASSEMBLY_APPROACH)
        else:
            # Tare with the part in the hand: from now on the wrench is the pull alone.
            self._tare(g.arm)
            self._pull_start_p = self._tcp(g.arm)[:3, 3].copy()
            if c.pull_orientation == "hold":
                self._R_pull = self.controllers[g.arm].T_world_cmd[:3, :3].copy()
            arrows = self._arrows_world(c.target_part) if c.autotune else ()
            if arrows:
                # The release direction the hooks let go along: the first arrow's.
                self.controllers[g.arm].tune_pull(
                    direction=arrows[0].direction,
                    release_force=self.affordances[c.target_part].peak_force,
                    mount_rating=c.monitors.mount_force_limit,
                )
            self.controllers[g.arm].set_mode(ArmMode.HYBRID if c.hybrid else ArmMode.POSITION)
            self._clutch.release()
            self.log.go(now, Phase.PULL, "hybrid" if c.hybrid else "position")

    def _grasp_failed(self, why: str) -> None:
        g = self._grasp
        assert g is not None
        self.backend.grippers[g.arm].open()
        self._grasp = None
        self._chosen.pop(g.arm, None)
        self.notes.append(
            f"t={self.t:.2f}s grasp attempt {self._attempts} on {g.part} failed: {why}"
        )
        if self._attempts >= self.config.grasp_attempts:
            self.log.fail(
                self.t,
                Failure.TIMEOUT,
                f"no grasp on {g.part} after {self._attempts} attempts ({why})",
            )
            return
        back = (
            Phase.FIXATION_APPROACH
            if self.phase is Phase.FIXATION_GRASP
            else Phase.DISASSEMBLY_APPROACH
        )
        self.log.go(self.t, back, f"retry: {why}")
        self._in_reach_since = self._in_reach_index = None
        if self._selector is not None:
            self._selector.reset()

    def _pulling(self) -> bool:
        return self.phase in (Phase.PULL, Phase.RELEASED, Phase.DONE)

    def _guided(self, arm: str, T_hand: F64) -> F64:
        """The pulling arm's target from the clutched hand pose: along the arrows (the pull
        guide) and at the grasp's orientation, as the configuration asks."""
        c = self.config
        T = T_hand.copy()
        if self._R_pull is not None:
            T[:3, :3] = self._R_pull
        if not (c.pull_guide and c.affordance):
            return T
        p_tcp = self._tcp(arm)[:3, 3]
        if self._guide is None:
            arrows = self._view_arrows or self._arrows_world(c.target_part)
            if not arrows:
                return T
            self._guide = PullGuide(arrows, T_hand[:3, 3], p_tcp)
        T[:3, 3] = self._guide.point(T_hand[:3, 3], p_tcp, self.t)
        return T

    def _tare(self, arm: str) -> None:
        st = self.backend.arms[arm].read_state()
        self._meas_kin[arm].update(st.q)
        self.compensation[arm].tare(st.wrench_mount, self._meas_kin[arm].T_world_ft()[:3, :3])

    def _released(self) -> tuple[bool, float]:
        """(is the target part off, how far it has moved [m]). Tracked parts: off its seat
        by release_distance (and no hook engaged, where the hooks are known). Untracked
        (hardware): the pulling arm has carried the grasp release_distance from where the
        pull started and the wrist force has fallen to RELEASE_FORCE_FRACTION of the pull's
        peak (or RELEASE_FORCE_FLOOR): the hooks let go."""
        c = self.config
        if self.backend.tracks_parts:
            rel = self._relative_pose(c.target_part)
            moved = float(np.linalg.norm(rel[:3, 3] - self._p_seat[:3, 3]))
            hooks_free = True
            if self.hook_truth is not None:
                states = self._read_hooks().states
                hooks_free = all(s != "engaged" for s in states.values())
            return moved > c.release_distance and hooks_free, moved
        arm = c.disassembly_arm
        w = self.last_wrenches.get(arm)
        if w is None or self._pull_start_p is None:
            return False, 0.0
        f = float(np.linalg.norm(w[:3]))
        self._pull_peak = max(self._pull_peak, f)
        moved = float(np.linalg.norm(self._tcp(arm)[:3, 3] - self._pull_start_p))
        slack = f <= max(RELEASE_FORCE_FRACTION * self._pull_peak, RELEASE_FORCE_FLOOR)
        return moved > c.release_distance and slack, moved

    def _check_release(self) -> None:
        c = self.config
        off, moved = self._released()
        if self._released_at is None and off:
            self._released_at = self.t
            self.log.go(self.t, Phase.RELEASED, f"{c.target_part} off by {moved * 1000:.0f} mm")
            # The part is free: nothing left to comply with. Hold it rigidly (a compliant
            # arm carrying a swinging cover only invites oscillation).
            self.controllers[c.disassembly_arm].set_mode(ArmMode.POSITION)
        if self._released_at is not None and self.t - self._released_at >= c.done_after_release:
            self.log.go(self.t, Phase.DONE)

    # ------------------------------------------------------------------ monitors

    def _monitor(self, commands: dict[str, ArmCommand]) -> None:
        now = self.t
        verdict = self.monitors.check(
            now,
            self.phase,
            config=self.config,
            commands=commands,
            held=self._held,
            estop=self._estop,
            hook_truth=self._read_hooks if self.hook_truth is not None else None,
        )
        if verdict is not None:
            self.log.fail(now, verdict.failure, verdict.note)

    def _read_hooks(self) -> HookTruth:
        assert self.hook_truth is not None
        h = self._last_hooks = self.hook_truth()
        return h

    # ------------------------------------------------------------------ the tick

    def tick(self) -> Tick | None:
        """One control tick; returns its `Tick` (on an ended session: the last one, None if
        it never ticked). A device that fails (stale, disconnected, faulted) ends the
        session as HARDWARE_FAULT with every arm that still answers holding still."""
        if self.phase.terminal:
            self._publish_final()
            return self.last_tick
        try:
            if self._paused:
                self._hold_tick()
            else:
                self._tick()
        except HardwareError as e:
            if self._asking_operator:
                self._asking_operator = False
                raise
            self.log.fail(self.t, Failure.HARDWARE_FAULT, str(e))
            self._hold_all()
            self._publish_final()
        return self.last_tick

    def _publish(self, tick: Tick) -> None:
        self.last_tick = tick
        self._published_transitions = len(self.log.transitions)
        for fn in tuple(self._subscribers):
            fn(tick)

    def _publish_final(self) -> None:
        """An ended session whose last record does not say so (an abort, a device fault
        between ticks): the last record again, with the end."""
        last = self.last_tick
        if last is None or last.phase is self.phase:
            return
        self._publish(
            last._replace(
                phase=self.phase,
                verdict=self._failure_verdict(),
                notes=self._notes_tuple(),
                transitions=tuple(self.log.transitions[self._published_transitions :]),
                paused=False,
            )
        )

    def _failure_verdict(self) -> Verdict | None:
        if self._verdict is None and self.log.failure is not None:
            tr = self.log.transitions
            self._verdict = Verdict(self.log.failure, tr[-1].note if tr else "")
        return self._verdict

    def _notes_tuple(self) -> tuple[str, ...]:
        if len(self._notes_seen) != len(self.notes):
            self._notes_seen = tuple(self.notes)
        return self._notes_seen

    def _make_tick(
        self,
        now: float,
        states: dict[str, ArmState],
        wrenches: dict[str, F64],
        commands: dict[str, ArmCommand],
        view: OperatorView,
        hand: HandCommand,
        target: F64 | None,
        true_poses: dict[str, F64] | None,
    ) -> Tick:
        """This tick's record, from what the tick already read and computed."""
        grip = self.monitors.grippers
        force = self.monitors.force
        arms = {}
        for name in self.arm_names:
            cmd = commands[name]
            g = grip.get(name)
            ctrl = self.controllers[name]
            tuning = cmd.tuning
            if tuning is None and ctrl.tuner is not None:
                tuning = ctrl.tuner.output()  # the tuner's gains, also before it runs
            arms[name] = ArmTick(
                name,
                states[name].q,
                view.T_world_tcp[name],
                cmd.status.mode,
                g.width if g is not None else math.nan,
                g.force_limit if g is not None else math.nan,
                wrenches[name],
                force[name],
                cmd,
                ctrl.admittance.gains,
                states[name].dq,
                g.target_width if g is not None else math.nan,
                tuning,
            )
        sel = self._selector
        in_reach = None
        if (
            sel is not None
            and sel.current is not None
            and self._selector_part == self._part_for(self.active_arm)
        ):
            in_reach = sel.current.index
        chosen = self._chosen.get(self.active_arm)
        if self._selection != (in_reach, chosen):
            self._selection = Selection(in_reach, chosen)
        poses = dict(self._known)
        measured = self.backend.tracks_parts
        truth = GroundTruth(true_poses, self._last_hooks) if true_poses is not None else None
        n = self._published_transitions
        return Tick(
            now,
            self.phase,
            arms,
            poses,
            measured,
            view,
            self._selection,
            hand,
            target if self._clutch.engaged else None,
            self._release_force,
            self._released_at,
            self._failure_verdict() if self.phase is Phase.FAILED else None,
            self._notes_tuple(),
            truth,
            tuple(self.log.transitions[n:]) if len(self.log.transitions) > n else (),
        )

    def _hold_all(self) -> None:
        """Every arm stops where it is now (a failing one is skipped: its own adapter
        stops it when its stream ends)."""
        self._stopped = True
        for name in self.arm_names:
            try:
                self.backend.arms[name].hold()
            except HardwareError as e:
                self.notes.append(f"t={self.t:.2f}s {name}: could not hold: {e}")

    def _hold_tick(self) -> None:
        """One tick of a paused session (`pause`)."""
        last = self.last_tick
        assert last is not None
        arms = dict(last.arms)
        sim = isinstance(self.backend, SimBackend)
        for name in self.arm_names:
            st = self.backend.arms[name].read_state()
            kin = self._meas_kin[name]
            kin.update(st.q)
            if not sim:
                cmd = self._last_cmd.get(name)
                self.backend.arms[name].send_joint_command(cmd.q if cmd is not None else st.q)
            arms[name] = arms[name]._replace(
                q=st.q,
                dq=st.dq,
                T_world_tcp=kin.T_world_tcp(),
                gains=self.controllers[name].admittance.gains,  # an operator may set them
            )
        hold = getattr(self.operator, "hold", None)
        if hold is not None:
            self._asking_operator = True
            hold(self.last_view or self.view())
            self._asking_operator = False
        if sim:
            time.sleep(self.backend.control_period)
        else:
            self.backend.advance()
        if self._last_cmd:
            self._monitor(self._last_cmd)
        if self.phase.terminal and not self._stopped:
            self._hold_all()
        n = self._published_transitions
        self._publish(
            last._replace(
                t=self.t,
                arms=arms,
                phase=self.phase,
                verdict=self._failure_verdict() if self.phase is Phase.FAILED else None,
                notes=self._notes_tuple(),
                transitions=tuple(self.log.transitions[n:]),
                paused=not self.phase.terminal,
            )
        )

    def _tick(self) -> None:
        c = self.config
        now = self.t
        # the simulator's part poses at the tick's start, with the arms (the ground truth)
        true_poses = self._true_poses() if self.backend.tracks_parts else None
        states: dict[str, ArmState] = {}
        wrenches: dict[str, F64] = {}
        for name in self.arm_names:
            st = self.backend.arms[name].read_state()
            states[name] = st
            kin = self._meas_kin[name]
            kin.update(st.q)
            wrenches[name] = self.compensation[name].external_wrench_world(
                st.wrench_mount, kin.T_world_ft()[:3, :3]
            )
        self.last_wrenches = wrenches
        view = self.view()
        self.last_view = view
        self._asking_operator = True  # its errors are the caller's (a transport's), not a device's
        hand = self.operator.act(view)
        self._asking_operator = False
        self.last_hand = hand
        T_hand = (
            hand.T_world_target
            if hand.valid and (not hand.arm or hand.arm == self.active_arm)
            else None
        )

        # Phase logic -> the target of each arm.
        targets: dict[str, tuple[F64 | None, float]] = {}
        ph = self.phase
        T_active: F64 | None = None
        if T_hand is not None:
            if not self._clutch.engaged:
                anchor = self._resume_target
                if anchor is None:
                    anchor = self.controllers[self.active_arm].T_world_cmd
                self._clutch.engage(T_hand, anchor)
            self._resume_target = None
            T_active = self._clutch.map(T_hand)
        if ph in (Phase.FIXATION_APPROACH, Phase.DISASSEMBLY_APPROACH):
            self._approach(hand, T_active)
        elif ph in (Phase.FIXATION_GRASP, Phase.DISASSEMBLY_GRASP) and self._grasp is not None:
            self._advance_grasp()
        elif ph in (Phase.PULL, Phase.RELEASED):
            self._check_release()
        if self.phase is not ph and self.phase in (Phase.DISASSEMBLY_APPROACH, Phase.PULL):
            self._clutch.release()  # re-engage on the next hand pose for the new motion
            self._resume_target = None  # ... at the arm's command, as for any new motion
        if T_active is not None and not self._clutch.engaged:
            # The hand pose was mapped through the clutch that was just released (the last
            # motion's, before the grasp moved the arm on its own): this tick the active
            # arm holds its command, and the pull guide starts from it, not from there.
            T_active = self.controllers[self.active_arm].T_world_cmd.copy()
        for name in self.arm_names:
            if self._grasp is not None and name == self._grasp.arm:
                targets[name] = (self._grasp.target(c.pregrasp_distance), now)
            elif name == self.active_arm and self.phase in (
                Phase.FIXATION_APPROACH,
                Phase.DISASSEMBLY_APPROACH,
                Phase.PULL,
                Phase.RELEASED,
                Phase.DONE,
            ):
                T_goal = T_active
                if T_goal is not None and name == c.disassembly_arm and self._pulling():
                    T_goal = self._guided(name, T_goal)
                targets[name] = (T_goal, hand.t if T_goal is not None else now)
            elif name in self._held:
                targets[name] = (self.controllers[name].T_world_cmd, now)
            else:
                targets[name] = (self._hold_T[name], now)

        commands: dict[str, ArmCommand] = {}
        for name in self.arm_names:
            T, stamp = targets[name]
            cmd = self.controllers[name].tick(
                now, T, states[name], wrenches[name], target_time=stamp
            )
            self.backend.arms[name].send_joint_command(cmd.q)
            commands[name] = cmd
        self._last_cmd = commands
        self.backend.advance()
        self._monitor(commands)
        if self.backend.tracks_parts and (
            not self._dev_t or now - self._dev_t[-1] >= c.record_period - 1e-9
        ):
            T = self._read_part(c.fixation_part)
            self._dev_t.append(now)
            self._dev.append(
                pose_deviation(self._p0, self._q0, T[:3, 3], matrix_to_quat(T[:3, :3]))
            )
        if self.phase.terminal and not self._stopped:
            # The session is over (done or failed): every arm stops where it is now, rather
            # than running out its last commanded motion.
            self._hold_all()
        self._publish(
            self._make_tick(now, states, wrenches, commands, view, hand, T_active, true_poses)
        )

    # ------------------------------------------------------------------ running

    def run(self, *, max_ticks: int | None = None) -> SessionResult:
        wall0 = time.perf_counter()
        n = 0
        while not self.phase.terminal and (max_ticks is None or n < max_ticks):
            self.tick()
            n += 1
        self._publish_final()
        return self.result(time.perf_counter() - wall0)

    def result(self, wall_time: float = 0.0) -> SessionResult:
        rel = self.log.time_of(Phase.RELEASED)
        return SessionResult(
            method=self.config.method,
            seed=self.seed,
            success=self.phase is Phase.DONE,
            failure=self.log.failure,
            phase_log=self.log,
            duration=self.t,
            disassembly_time=math.nan if rel is None else rel,
            peak_mount_force=dict(self.peak_force),
            peak_mount_torque=dict(self.peak_torque),
            peak_hook_force=self.peak_hook,
            deviation_t=np.array(self._dev_t),
            deviation=np.array(self._dev),
            wall_time=wall_time,
            peak_force_by_phase={f"{a}/{p}": v for (a, p), v in self.peak_by_phase.items()},
            notes=list(self.notes),
            peak_release_force=self.monitors.peak_release,
        )

    def record_meta(self) -> dict[str, Any]:
        c = self.config
        return {
            "method": c.method,
            "seed": self.seed,
            "control_period_s": self.backend.control_period,
            "arms": self.arm_names,
            "fixation_arm": c.fixation_arm if c.dual_arm else None,
            "disassembly_arm": c.disassembly_arm,
            "phases": [p.value for p in Phase],
        }
