"""Forced failures and bad operator input in whole simulated sessions (issue 7, "Must show").

- Forcing each failure (a very low mount limit, a target 2 m out of reach, an e-stop mid-pull)
  ends the session with that reason, and the robot then holds still.
- Bad and lost input mid-pull (the hand vanishing for 1 s, NaN poses for 0.5 s, a stalled
  camera for 0.5 s) makes the arm hold, then follow the hand again; the commanded TCP speed
  stays within the Cartesian limit over the whole run. Each fault is also begun at three
  other moments of the pull, and the cover still comes off.
- The proposed method takes the cover off for seeds 0..4.

The three input faults and the e-stop start from one session of seed 1 run up to the pull
and copied (`copy.deepcopy`) there, so the 8 s before the pull are simulated once; a copy
steps exactly like the original (checked on the ticks before each fault starts).
"""

from __future__ import annotations

import copy
import math
import types
from dataclasses import dataclass, field

import numpy as np
import pytest

from unsnap.control.cartesian_limiter import CartesianLimits
from unsnap.experiments.methods import PROPOSED
from unsnap.experiments.runner import run_trials
from unsnap.experiments.trial import TrialSpec
from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.session import Session, SessionResult
from unsnap.teleop.session_config import MonitorConfig, SessionConfig
from unsnap.teleop.tick import Tick
from unsnap.teleop.view import HandCommand, OperatorView

pytestmark = pytest.mark.slow

SEED = 1
HOLD_STILL_TIME = 0.3  # [s] of further simulation after the end
HOLD_STILL_JOINTS = 0.01  # [rad] largest joint change allowed over that time
HELD_TCP_DRIFT = 0.005  # [m] largest TCP motion while the arm holds
SPEED_MARGIN = 1.05  # the command may exceed the Cartesian speed limit by this factor at most
FAULT_DELAY = 0.2  # [s] after the pull starts


# ---------------------------------------------------------------------- instruments


@dataclass
class _Trace:
    """A Tick subscriber: per arm the commanded TCP position and the status flags; for the
    disassembly arm also the measured TCP and the operator target it maps the hand to (NaN
    when there is none). Deep-copied with the session, so a branch keeps the history
    before it."""

    arm: str
    t: list[float] = field(default_factory=list)
    cmd: dict[str, list[np.ndarray]] = field(default_factory=dict)
    holding: list[bool] = field(default_factory=list)
    stale_or_rejected: list[bool] = field(default_factory=list)
    tcp: list[np.ndarray] = field(default_factory=list)
    target: list[np.ndarray] = field(default_factory=list)
    phase: list[Phase] = field(default_factory=list)

    def __call__(self, tick: Tick) -> None:
        arm = self.arm
        self.t.append(tick.t)
        for name, a in tick.arms.items():
            self.cmd.setdefault(name, []).append(a.command.T_world_cmd[:3, 3].copy())
        st = tick.arms[arm].command.status
        self.holding.append(st.holding)
        self.stale_or_rejected.append(st.target_stale or st.target_rejected)
        self.tcp.append(tick.arms[arm].T_world_tcp[:3, 3].copy())
        T = tick.hand_target
        if T is not None and tick.active_arm == arm:
            self.target.append(T[:3, 3].copy())
        else:
            self.target.append(np.full(3, np.nan))
        self.phase.append(tick.phase)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        return (
            np.array(self.t),
            np.array(self.holding),
            np.array(self.stale_or_rejected),
            np.array(self.tcp),
            np.array(self.target),
        )

    def peak_command_speed(self, dt: float) -> dict[str, float]:
        """[m/s] largest finite-difference speed of each arm's commanded TCP position."""
        out = {}
        for name, ps in self.cmd.items():
            p = np.array(ps)
            out[name] = float((np.linalg.norm(np.diff(p, axis=0), axis=1) / dt).max())
        return out


def _trace(s: Session) -> _Trace:
    (trace,) = (f for f in s.subscribers if isinstance(f, _Trace))
    return trace


def _pull_start(s: Session) -> float:
    t = s.log.time_of(Phase.PULL)
    assert t is not None, s.result().summary()
    return t


def _speed_limit(s: Session) -> float:
    limits = {c.safety.limiter.limits.linear_speed for c in s.controllers.values()}
    assert limits == {CartesianLimits().linear_speed}, limits  # 0.25 m/s
    return limits.pop()


def _branch(s: Session) -> Session:
    """An independent copy of a session in the middle of its run. A plain deepcopy shares
    functions; the hook-truth closure is rebuilt over the copy's own snap-fit laws."""
    memo: dict[int, object] = {}
    c = copy.deepcopy(s, memo)
    f = s.hook_truth
    if isinstance(f, types.FunctionType) and f.__closure__:
        cells = tuple(types.CellType(copy.deepcopy(x.cell_contents, memo)) for x in f.__closure__)
        c.hook_truth = types.FunctionType(
            f.__code__, f.__globals__, f.__name__, f.__defaults__, cells
        )
        for a, b in zip(f.__closure__, cells, strict=True):
            assert a.cell_contents is not b.cell_contents
    assert c.cell.data is not s.cell.data and c.operator is not s.operator
    return c


def _run_to_end(s: Session, limit: float = 30.0) -> SessionResult:
    while not s.phase.terminal and s.t < limit:
        s.tick()
    return s.result()


def _joint_motion_after(s: Session) -> dict[str, float]:
    """[rad] largest joint change of each arm over HOLD_STILL_TIME of simulation after the
    session ended (nothing commands the arms any more)."""
    assert s.phase.terminal
    q0 = {a: s.cell.arms[a].read_state().q.copy() for a in s.arm_names}
    s.cell.run_for(HOLD_STILL_TIME)
    return {a: float(np.abs(s.cell.arms[a].read_state().q - q0[a]).max()) for a in s.arm_names}


# ---------------------------------------------------------------------- operator wrappers


class _Fault:
    """Passes the simulated operator through (it is asked every tick, so its hand keeps
    moving as a person's would), except for `t_on <= t < t_off`, when the tracker
    - "vanish": loses the hand (no pose),
    - "nan": reports a pose full of NaN,
    - "stall": repeats its last report before the fault, timestamp and all."""

    def __init__(self, inner: object, kind: str, t_on: float, duration: float):
        assert kind in ("vanish", "nan", "stall")
        self.inner, self.kind, self.t_on, self.t_off = inner, kind, t_on, t_on + duration
        self.last: HandCommand | None = None
        self.frozen: HandCommand | None = None

    def act(self, view: OperatorView) -> HandCommand:
        cmd = self.inner.act(view)  # type: ignore[attr-defined]
        if not self.t_on <= view.t < self.t_off:
            self.last = cmd
            return cmd
        if self.kind == "vanish":
            return HandCommand(view.t, None, False, arm=view.active_arm)
        if self.kind == "nan":
            return HandCommand(cmd.t, np.full((4, 4), np.nan), cmd.grip_closed, arm=cmd.arm)
        if self.frozen is None:
            assert self.last is not None
            self.frozen = self.last
        return self.frozen


class _FarTarget:
    """From `t_on` on, the hand's pose displaced by `offset` (3,) [m]: the target the
    active gripper is sent lies 2 m beyond where the operator's hand is."""

    def __init__(self, inner: object, t_on: float, offset: np.ndarray):
        self.inner, self.t_on, self.offset = inner, t_on, np.asarray(offset, dtype=float)

    def act(self, view: OperatorView) -> HandCommand:
        cmd = self.inner.act(view)  # type: ignore[attr-defined]
        if view.t < self.t_on or cmd.T_world_target is None:
            return cmd
        T = cmd.T_world_target.copy()
        T[:3, 3] += self.offset
        return HandCommand(cmd.t, T, cmd.grip_closed, arm=cmd.arm)


# ---------------------------------------------------------------------- forced failures


@dataclass
class _Ended:
    session: Session
    result: SessionResult
    joint_motion: dict[str, float]  # [rad] per arm, over HOLD_STILL_TIME after the end


def _end(s: Session) -> _Ended:
    r = _run_to_end(s)
    return _Ended(s, r, _joint_motion_after(s))


TORQUE_LIMIT = 0.2  # [N m]


@pytest.fixture(scope="module")
def mount_overload() -> _Ended:
    # 0.2 N m: far below the 25 N m rating, below what the grippers' own motion and grasps
    # put on a mount. (A force limit below the affordance's predicted pull is refused
    # before the session starts: teleop.fit.)
    cfg = SessionConfig(timeout=10.0, monitors=MonitorConfig(mount_torque_limit=TORQUE_LIMIT))
    return _end(build_session(cfg, seed=SEED))


def _far_target_session(direction: str) -> _Ended:
    s = build_session(SessionConfig(timeout=10.0), seed=SEED)
    arm = s.active_arm
    base = s.controllers[arm].kin.T_world_base[:3, 3]
    if direction == "outward":  # horizontally away from the arm's base: beyond its reach
        d = s._tcp(arm)[:3, 3] - base
    else:  # "sideways": away from the other arm
        other = next(a for a in s.arm_names if a != arm)
        d = base - s.controllers[other].kin.T_world_base[:3, 3]
    d[2] = 0.0
    s.operator = _FarTarget(s.operator, 0.3, 2.0 * d / np.linalg.norm(d))
    return _end(s)


@pytest.fixture(scope="module", params=["outward", "sideways"])
def out_of_reach(request: pytest.FixtureRequest) -> _Ended:
    return _far_target_session(request.param)


def test_a_very_low_mount_limit_ends_in_mount_overload(mount_overload):
    r = mount_overload.result
    assert r.failure is Failure.MOUNT_OVERLOAD, (r.summary(), r.notes)
    last = r.phase_log.transitions[-1]
    assert last.dst is Phase.FAILED
    arm = last.note.split(":")[0]
    assert arm in mount_overload.session.arm_names
    assert r.peak_mount_torque[arm] > TORQUE_LIMIT
    assert max(r.peak_mount_force.values()) < MonitorConfig().mount_force_limit
    assert max(r.peak_mount_torque.values()) < MonitorConfig().mount_torque_limit


def test_the_robot_holds_still_after_a_mount_overload(mount_overload):
    moved = mount_overload.joint_motion
    assert max(moved.values()) < HOLD_STILL_JOINTS, moved


def test_a_target_out_of_reach_ends_in_range_of_motion(out_of_reach):
    s, r = out_of_reach.session, out_of_reach.result
    assert r.failure is Failure.RANGE_OF_MOTION, (r.summary(), r.notes)
    arm = s.active_arm
    assert r.phase_log.transitions[-1].note.startswith(arm)
    st = s._last_cmd[arm].status
    assert st.range_of_motion_exceeded and (st.joint_limited or st.damped)
    # It stopped at its limit: the target was 2 m away, the gripper came well short of it.
    target = s._clutch.map(s.last_hand.T_world_target)
    assert np.linalg.norm(s._tcp(arm)[:3, 3] - target[:3, 3]) > 1.0


def test_the_robot_holds_still_after_range_of_motion(out_of_reach):
    moved = out_of_reach.joint_motion
    assert max(moved.values()) < HOLD_STILL_JOINTS, moved


# ---------------------------------------------------------------------- mid-pull branches


@pytest.fixture(scope="module")
def at_pull() -> tuple[Session, dict[str, Session]]:
    """Seed 1 run up to the first tick of the pull, and independent copies of it there
    (the original is left to run on undisturbed)."""
    s = build_session(SessionConfig(timeout=25.0), seed=SEED)
    s.subscribe(_Trace(s.config.disassembly_arm))
    while s.phase is not Phase.PULL:
        assert not s.phase.terminal, s.result().summary()
        s.tick()
    # "pristine" is never run: more copies are made from it.
    branches = {k: _branch(s) for k in ("vanish", "nan", "stall", "estop", "pristine")}
    return s, branches


@pytest.fixture(scope="module")
def undisturbed(at_pull) -> tuple[Session, SessionResult]:
    s, _ = at_pull
    return s, _run_to_end(s)


@dataclass
class _FaultRun:
    kind: str
    t_on: float
    t_off: float
    session: Session
    result: SessionResult
    trace: _Trace


def _fault_run(at_pull, undisturbed, kind: str, duration: float) -> _FaultRun:
    _, branches = at_pull
    s = branches[kind]
    t_on = _pull_start(s) + FAULT_DELAY
    s.operator = _Fault(s.operator, kind, t_on, duration)
    r = _run_to_end(s)
    tr = _trace(s)
    # The copy stepped exactly like the original until the fault began.
    ref = _trace(undisturbed[0])
    n = int(np.searchsorted(np.array(tr.t), t_on))
    assert n > 4000 and len(ref.t) >= n
    np.testing.assert_array_equal(np.array(tr.tcp[:n]), np.array(ref.tcp[:n]))
    np.testing.assert_array_equal(np.array(tr.cmd["left"][:n]), np.array(ref.cmd["left"][:n]))
    return _FaultRun(kind, t_on, t_on + duration, s, r, tr)


@pytest.fixture(scope="module")
def hand_vanishes(at_pull, undisturbed) -> _FaultRun:
    return _fault_run(at_pull, undisturbed, "vanish", 1.0)


@pytest.fixture(scope="module")
def nan_poses(at_pull, undisturbed) -> _FaultRun:
    return _fault_run(at_pull, undisturbed, "nan", 0.5)


@pytest.fixture(scope="module")
def stalled_camera(at_pull, undisturbed) -> _FaultRun:
    return _fault_run(at_pull, undisturbed, "stall", 0.5)


def _assert_holds(run: _FaultRun, start: float | None = None) -> None:
    """From `start` [s] (the fault's start) to the fault's end (or the session's end), every
    tick holds with the target flagged stale or rejected, and the TCP moves less than
    HELD_TCP_DRIFT."""
    t, holding, flagged, tcp, _ = run.trace.arrays()
    w = (t >= (run.t_on if start is None else start)) & (t < run.t_off)
    assert w.sum() >= 25, f"only {w.sum()} ticks of the fault were simulated"
    assert holding[w].all() and flagged[w].all()
    # Before the fault the arm was following the hand.
    before = (t >= run.t_on - 0.1) & (t < run.t_on)
    assert not holding[before].any()
    drift = np.linalg.norm(tcp[w] - tcp[w][0], axis=1).max()
    assert drift < HELD_TCP_DRIFT, f"TCP moved {drift * 1000:.1f} mm while holding"


def _assert_resumes(run: _FaultRun) -> None:
    """After the fault the arm follows the hand again: no hold from 50 ms after the fault
    ends on, and in the next 0.7 s (or until the cover comes off, if sooner: the hand kept
    moving while unseen, so the pull can finish soon after it is seen again) the TCP moves
    toward the hand's target by more than twice what it may drift while held."""
    t, holding, _, tcp, target = run.trace.arrays()
    t0, t1 = run.t_off + 0.05, run.t_off + 0.75
    released = run.result.disassembly_time
    if released is not None and math.isfinite(released):
        t1 = min(t1, released)
    after = (t >= t0) & (t < t1)
    assert after.sum() >= 50, (run.result.summary(), run.result.notes)
    assert not holding[after].any()
    i0, i1 = int(np.searchsorted(t, t0)), int(np.searchsorted(t, t1))
    toward = target[i0] - tcp[i0]
    progress = float((tcp[i1] - tcp[i0]) @ toward / np.linalg.norm(toward))
    assert progress > 2 * HELD_TCP_DRIFT, f"{progress * 1000:.1f} mm toward the hand"


def _assert_no_jump(run: _FaultRun) -> None:
    s = run.session
    peak = run.trace.peak_command_speed(s.steps_per_tick * s.cell.timestep)
    assert max(peak.values()) <= SPEED_MARGIN * _speed_limit(s), peak


def test_the_proposed_method_succeeds_seed_1(undisturbed):
    s, r = undisturbed
    assert r.success and r.failure is None, (r.summary(), r.notes)
    peak = _trace(s).peak_command_speed(s.steps_per_tick * s.cell.timestep)
    assert max(peak.values()) <= SPEED_MARGIN * _speed_limit(s), peak


def test_the_hand_vanishing_mid_pull_holds_then_resumes(hand_vanishes):
    _assert_holds(hand_vanishes)
    _assert_resumes(hand_vanishes)
    _assert_no_jump(hand_vanishes)
    r = hand_vanishes.result
    assert r.success, (r.summary(), r.notes)


def test_nan_poses_mid_pull_hold_then_resume(nan_poses):
    _assert_holds(nan_poses)
    _assert_resumes(nan_poses)
    _assert_no_jump(nan_poses)
    r = nan_poses.result
    assert r.success, (r.summary(), r.notes)


def test_a_stalled_camera_mid_pull_holds_without_a_jump(stalled_camera):
    # The frozen report is followed until it is older than the target timeout.
    s = stalled_camera.session
    timeout = s.controllers[s.config.disassembly_arm].config.safety.target_timeout
    assert isinstance(s.operator, _Fault)
    frozen = s.operator.frozen
    assert frozen is not None and frozen.t < stalled_camera.t_on
    _assert_holds(stalled_camera, start=frozen.t + timeout + 1e-9)
    _assert_no_jump(stalled_camera)


def test_a_stalled_camera_mid_pull_then_resumes(stalled_camera):
    r = stalled_camera.result
    assert not r.phase_log.failure, (r.summary(), r.notes)
    _assert_resumes(stalled_camera)


@pytest.mark.parametrize("kind", ["vanish", "nan", "stall"])
def test_each_input_fault_at_other_moments_of_the_pull_still_ends_in_success(at_pull, kind):
    # Not one lucky moment: the same fault begun 0.1, 0.3 and 0.5 s into the pull (from
    # copies of the session at the pull's first tick) still lets the cover come off, with
    # the mount below its rating and the command speed bounded.
    pristine = at_pull[1]["pristine"]
    assert pristine.phase is Phase.PULL
    for delay in (0.1, 0.3, 0.5):
        s = _branch(pristine)
        t_on = _pull_start(s) + delay
        s.operator = _Fault(s.operator, kind, t_on, 1.0 if kind == "vanish" else 0.5)
        r = _run_to_end(s)
        assert r.success, (kind, delay, r.summary(), r.notes)
        assert max(r.peak_mount_force.values()) < MonitorConfig().mount_force_limit
        peak = _trace(s).peak_command_speed(s.steps_per_tick * s.cell.timestep)
        assert max(peak.values()) <= SPEED_MARGIN * _speed_limit(s), (kind, delay, peak)


def test_an_estop_mid_pull_ends_the_session_and_holds(at_pull):
    _, branches = at_pull
    s = branches["estop"]
    while s.t < _pull_start(s) + 0.3:
        s.tick()
    assert s.phase is Phase.PULL
    s.estop()
    s.tick()
    assert s.phase is Phase.FAILED and s.log.failure is Failure.ESTOP
    moved = _joint_motion_after(s)
    assert max(moved.values()) < HOLD_STILL_JOINTS, moved


# ---------------------------------------------------------------------- seeds


OTHER_SEEDS = (0, 2, 3, 4)  # seed 1 is the undisturbed run above


@pytest.fixture(scope="module")
def other_seeds():
    specs = [TrialSpec(PROPOSED, seed, timeout=20.0, fiducial=None) for seed in OTHER_SEEDS]
    return {rec.seed: rec for rec in run_trials(specs, workers=2)}


@pytest.mark.parametrize("seed", OTHER_SEEDS)
def test_the_proposed_method_succeeds_on_other_seeds(other_seeds, seed):
    rec = other_seeds[seed]
    assert rec.success and rec.failure is None, (rec.failure, rec.failure_note, rec.notes)
    assert math.isfinite(rec.disassembly_time_s) and rec.disassembly_time_s < rec.duration_s
