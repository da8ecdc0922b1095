"""The session on a backend that knows only what hardware knows (issue 10), and the
wall-clock pacer of `HardwareBackend`.

A `SimBackend` without ground truth hides the simulator behind the Robot/Gripper contract:
the session sees joints, wrist wrenches and gripper readings, and the parts at their start
poses; the snap-fits still act in the physics, unseen. The session must then find the
release from the pulling arm's motion and the wrist force, the mount load from the wrist
sensor, and a slip from the gripper's fingers.
"""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
import pytest

from unsnap.errors import ConfigError, HardwareError
from unsnap.experiments.methods import PROPOSED
from unsnap.robots.cell import ArmMount
from unsnap.teleop.backend import HardwareBackend, SimBackend
from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Failure, Phase

SEED = 1


def _run(ground_truth: bool, seed: int = SEED):
    s = build_session(PROPOSED.session_config(timeout=20.0), seed=seed, ground_truth=ground_truth)
    return s, s.run()


@pytest.fixture(scope="module")
def runs():
    return {gt: _run(gt) for gt in (True, False)}


@pytest.mark.slow
def test_without_ground_truth_the_proposed_method_still_takes_the_cover_off(runs):
    s, r = runs[False]
    assert isinstance(s.backend, SimBackend) and not s.backend.tracks_parts
    assert s.hook_truth is None
    assert r.success, (r.summary(), r.notes)
    # It saw no part poses and no hooks: no deviation samples, no snap-fit force.
    assert len(r.deviation) == 0 and math.isnan(r.peak_hook_force)
    # The mount load came from the wrist sensors, and stayed under the rating.
    assert 20.0 < r.peak_mount_force["right"] < s.config.monitors.mount_force_limit


@pytest.mark.slow
def test_the_release_is_found_from_motion_and_force_close_to_the_truth(runs):
    # Ground truth: the cover 30 mm off its seat with every hook free. Without it: the grasp
    # carried 30 mm from where the pull began and the wrist force fallen to 30 % of its peak.
    _, truth = runs[True]
    _, blind = runs[False]
    t_truth = truth.phase_log.time_of(Phase.RELEASED)
    t_blind = blind.phase_log.time_of(Phase.RELEASED)
    assert t_truth is not None and t_blind is not None
    assert abs(t_blind - t_truth) < 0.5, (t_truth, t_blind)


def _blind_until(phase: Phase):
    """A session without ground truth (seed SEED) ticked to its first tick in `phase`."""
    s = build_session(PROPOSED.session_config(timeout=20.0), seed=SEED, ground_truth=False)
    while s.phase is not phase:
        assert not s.phase.terminal, s.result().summary()
        s.tick()
    return s


def _at_pull():
    return _blind_until(Phase.PULL)


def test_fingers_closing_past_the_grasp_are_a_slip_without_tracking(monkeypatch):
    # Mid-pull the right gripper starts reading 3 mm narrower than where the grasp settled:
    # what a Hand-E reports when the part slides out from between its fingers (they close
    # on under their force setting). The session has no part pose to see it by.
    s = _at_pull()
    for _ in range(50):
        s.tick()
    assert s.phase is Phase.PULL  # 0.1 s of pulling: no false slip from pads creeping
    g = s.backend.grippers["right"]
    real = g.read_state
    monkeypatch.setattr(g, "read_state", lambda: replace(real(), width=real().width - 0.003))
    s.tick()
    assert s.log.failure is Failure.SLIPPED, s.result().summary()
    note = s.log.transitions[-1].note
    m = re.fullmatch(
        r"front_cover lost by the right gripper: it closed by ([0-9.]+) mm since the grasp", note
    )
    assert m is not None, note
    assert 2.5 < float(m.group(1)) < 3.5  # the 3 mm, less what the pads crept meanwhile


def test_a_stale_arm_mid_pull_ends_in_a_hardware_fault_with_the_other_arm_holding(
    monkeypatch,
):
    # The pulling arm's state stream goes stale (what IiwaFRI raises when FRI stops
    # answering): the session fails with the device's own message, and the fixation arm,
    # still answering, holds still.
    s = _at_pull()
    arm = s.backend.arms["right"]

    def stale():
        raise HardwareError("right: FRI state is 0.120 s old (limit 0.05 s)")

    monkeypatch.setattr(arm, "read_state", stale)
    monkeypatch.setattr(arm, "hold", stale)
    s.tick()
    assert s.phase is Phase.FAILED and s.log.failure is Failure.HARDWARE_FAULT
    assert s.log.transitions[-1].note == "right: FRI state is 0.120 s old (limit 0.05 s)"
    assert any("right: could not hold" in n for n in s.notes)
    q0 = s.backend.arms["left"].read_state().q.copy()
    s.cell.run_for(0.3)
    assert np.abs(s.backend.arms["left"].read_state().q - q0).max() < 0.01


def test_an_abort_mid_reach_holds_every_arm():
    # A transport or the camera loop ends the session from outside (no further tick)
    # while the pulling arm reaches for the cover: it must stop, not run out its last
    # streamed motion.
    s = _blind_until(Phase.DISASSEMBLY_APPROACH)
    for _ in range(300):
        s.tick()
    assert np.abs(s.backend.arms["right"].read_state().dq).max() > 0.1  # moving
    s.abort(Failure.OPERATOR_LOST, "the camera stream ended")
    assert s.phase is Phase.FAILED
    q0 = {a: s.backend.arms[a].read_state().q.copy() for a in s.arm_names}
    s.cell.run_for(0.3)
    moved = {a: np.abs(s.backend.arms[a].read_state().q - q0[a]).max() for a in s.arm_names}
    assert max(moved.values()) < 0.01, moved


def test_a_gripper_fault_ends_in_a_hardware_fault(monkeypatch):
    s = _at_pull()
    g = s.backend.grippers["left"]
    real = g.read_state
    monkeypatch.setattr(g, "read_state", lambda: replace(real(), fault="gFLT 0x0A: overheat"))
    s.tick()
    assert s.log.failure is Failure.HARDWARE_FAULT
    assert s.log.transitions[-1].note == "left gripper: gFLT 0x0A: overheat"


# ---------------------------------------------------------------------- the pacer


class _Clock:
    def __init__(self) -> None:
        self.now = 100.0
        self.slept: list[float] = []

    def __call__(self) -> float:
        return self.now

    def sleep(self, dt: float) -> None:
        self.slept.append(dt)
        self.now += dt


def _backend(clock: _Clock, period: float = 0.004) -> HardwareBackend:
    cell = build_session(seed=0).cell  # real Robot/Gripper objects behind the contract
    return HardwareBackend(
        cell.arms,
        cell.grippers,
        cell.config.arms,
        {"front_cover": np.eye(4)},
        control_period=period,
        clock=clock,
        sleep=clock.sleep,
    )


def test_the_pacer_waits_for_each_period_boundary():
    clock = _Clock()
    b = _backend(clock)
    clock.now += 1.5  # set-up before the first tick (the session's reachability IK)
    b.advance()  # starts the schedule: not a late tick
    assert clock.slept == [] and b.stats.overruns == 0
    clock.now += 0.001  # the next tick's own work took 1 ms
    b.advance()
    assert clock.slept == [pytest.approx(0.003)]
    clock.now += 0.0035
    b.advance()
    assert clock.slept[-1] == pytest.approx(0.0005)
    assert b.t == pytest.approx(1.508)
    assert b.stats.ticks == 3 and b.stats.overruns == 0


def test_a_late_tick_restarts_the_schedule_without_a_burst_of_catch_up_ticks():
    clock = _Clock()
    b = _backend(clock)
    b.advance()
    clock.now += 0.05  # a 50 ms stall (12 periods)
    b.advance()
    assert clock.slept == [] and b.stats.overruns == 1
    assert b.stats.worst_lateness == pytest.approx(0.046)
    clock.now += 0.001
    b.advance()  # the next tick is one period after the late one, not at once
    assert clock.slept == [pytest.approx(0.003)]


def test_a_hardware_backend_refuses_mismatched_arms_and_unknown_parts():
    clock = _Clock()
    cell = build_session(seed=0).cell
    with pytest.raises(ConfigError, match="grippers"):
        HardwareBackend(
            cell.arms,
            {"left": cell.grippers["left"]},
            cell.config.arms,
            {},
            clock=clock,
            sleep=clock.sleep,
        )
    with pytest.raises(ConfigError, match="control_period"):
        HardwareBackend(
            cell.arms, cell.grippers, cell.config.arms, {}, control_period=0.5, clock=clock
        )
    b = _backend(clock)
    with pytest.raises(ConfigError, match="no pose for part 'housing'"):
        b.part_pose("housing")
    assert b.mount_load("left") is None and b.grasp_pose("left", "front_cover") is None
    assert [m.name for m in b.mounts] == ["left", "right"]
    assert isinstance(b.mounts[0], ArmMount)
