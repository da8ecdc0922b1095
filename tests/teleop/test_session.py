"""The fix-and-disassemble session in the simulated cell, end to end."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.session_config import SessionConfig
from unsnap.teleop.view import HandCommand


@pytest.fixture(scope="module")
def proposed():
    s = build_session(SessionConfig(timeout=25.0), seed=1, record=True)
    phases = []
    modes = set()

    def watch(tick):
        if not phases or phases[-1] is not tick.phase:
            phases.append(tick.phase)
        if tick.phase is Phase.PULL:
            modes.add(str(tick.arms[s.config.disassembly_arm].mode))

    s.subscribe(watch)
    return s, s.run(), phases, modes


@pytest.mark.slow
def test_proposed_method_takes_the_cover_off_in_order(proposed):
    s, r, phases, modes = proposed
    assert r.success and r.failure is None, (r.summary(), r.notes)
    order = [
        Phase.FIXATION_GRASP,
        Phase.FIXATION_LOCKED,
        Phase.DISASSEMBLY_APPROACH,
        Phase.DISASSEMBLY_GRASP,
        Phase.PULL,
        Phase.RELEASED,
        Phase.DONE,
    ]
    assert [tr.dst for tr in r.phase_log.transitions] == order
    assert [p for p in phases if p in order] == [p for p in order if p is not Phase.FIXATION_LOCKED]
    assert modes == {"hybrid"}
    # The hooks really let go (ground truth of the snap-fit law), none was damaged.
    assert set(s.hook_truth().states.values()) == {"released"}
    # The cover is off its seat and in the right gripper.
    rel = np.linalg.inv(s.cell.T_world_body("housing")) @ s.cell.T_world_body("front_cover")
    assert np.linalg.norm(rel[:3, 3] - s._p_seat[:3, 3]) > s.config.release_distance


@pytest.mark.slow
def test_proposed_method_stays_within_the_mount_rating_and_holds_the_housing(proposed):
    s, r, _, _ = proposed
    lim = s.config.monitors.mount_force_limit
    assert max(r.peak_mount_force.values()) < lim
    # Locked by the fixation arm, the housing barely moves while the cover comes off.
    assert r.deviation.max() < 0.01
    assert r.disassembly_time < r.duration


@pytest.mark.slow
def test_the_episode_records_observations_actions_and_truth(proposed, tmp_path):
    from unsnap.teleop.recorder import load_episode

    s, r, _, _ = proposed
    path = s.recorder.save(tmp_path / "ep", {**s.record_meta(), **r.summary()})
    ep = load_episode(path)
    assert ep.meta["success"] is True and ep.meta["method"] == "proposed"
    n = ep.n
    assert n > 100
    assert ep.series["obs/right/q"].shape == (n, 7)
    assert ep.series["action/right/q_cmd"].shape == (n, 7)
    assert ep.series["truth/front_cover/pose"].shape == (n, 7)
    np.testing.assert_allclose(np.diff(ep.series["t"]), s.config.record_period, atol=1e-6)


class _LosesHand:
    """Wraps an operator source; from `t_lost` on, the hand is lost (no pose)."""

    def __init__(self, inner, t_lost):
        self.inner, self.t_lost = inner, t_lost

    def act(self, view):
        cmd = self.inner.act(view)
        if view.t >= self.t_lost:
            return HandCommand(view.t, None, False, arm=view.active_arm)
        return cmd


@pytest.mark.slow
def test_a_lost_hand_makes_the_arm_hold_still_not_jump():
    s = build_session(SessionConfig(timeout=6.0), seed=2)
    s.operator = _LosesHand(s.operator, 1.0)
    while s.t < 1.3:
        s.tick()
    arm = s.active_arm
    T0 = s._tcp(arm)
    path = []
    while s.t < 3.0 and not s.phase.terminal:
        s.tick()
        path.append(s._tcp(arm)[:3, 3])
    drift = np.linalg.norm(np.array(path) - T0[:3, 3], axis=1)
    assert drift.max() < 0.01  # stops within its braking distance
    assert np.abs(np.diff(np.array(path), axis=0)).max() < 0.002  # no jump between ticks
    assert s._last_cmd[arm].status.holding


def test_estop_fails_the_session_and_holds():
    s = build_session(SessionConfig(timeout=5.0), seed=3)
    for _ in range(50):
        s.tick()
    s.estop()
    s.tick()
    assert s.phase is Phase.FAILED and s.log.failure is Failure.ESTOP
    q = s.cell.arms["left"].read_state().q.copy()
    s.cell.run_for(0.3)
    assert np.abs(s.cell.arms["left"].read_state().q - q).max() < 0.01


def test_session_config_is_validated():
    with pytest.raises(ConfigError, match="must differ"):
        SessionConfig(fixation_arm="left", disassembly_arm="left")
    with pytest.raises(ConfigError, match="control_period"):
        SessionConfig(control_period=1.0)
    assert SessionConfig(dual_arm=False, hybrid=False).method == "baseline"
    assert SessionConfig(dual_arm=False).method == "comparison"
    assert SessionConfig().method == "proposed"
    assert SessionConfig(affordance=False).method == "dual-no_affordance-hybrid"


def test_the_pull_starts_where_the_gripper_is_not_where_the_old_clutch_put_the_hand():
    """The grasp moves the arm on its own (align, close), so the hand's mapping of the
    approach no longer points at the gripper when the pull begins. The pull guide must
    start from the arm's command, or the first pull command points that offset away, into
    the seat for a grasp that ended in front of where the hand was (a generated cover: 5 mm
    into the housing, 188 N at the mount within 0.15 s)."""
    s = build_session(seed=0)
    arm = s.config.disassembly_arm
    while s.phase is not Phase.PULL and not s.phase.terminal:
        before = s.controllers[arm].T_world_cmd.copy()
        s.tick()
    assert s.phase is Phase.PULL, s.result().summary()
    guide = s._guide
    assert guide is not None
    np.testing.assert_allclose(guide._point0, before[:3, 3], atol=1e-12)
    # the first pull command moved at most a control tick's worth from there
    step = np.linalg.norm(s.controllers[arm].T_world_cmd[:3, 3] - before[:3, 3])
    assert step < 0.25 * s.backend.control_period + 1e-9, step
