"""The simulated operator: minimum-jerk reaches, latency, noise, arrows, seeds."""

import math
from dataclasses import replace

import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import make_transform
from unsnap.teleop.operator import OperatorConfig, SimulatedOperator
from unsnap.teleop.phases import Phase
from unsnap.teleop.trajectory import MinJerkReach, min_jerk, min_jerk_peak_speed
from unsnap.teleop.view import Arrow, Candidate, OperatorView

QUIET = OperatorConfig(
    noise_pos=0.0,
    noise_rot=0.0,
    jump_rate=0.0,
    latency=0.0,
    aim_error_pos=(0.0, 0.0),
    aim_error_rot=(0.0, 0.0),
    follow_error=(0.0, 0.0),
    pull_speed_variation=0.0,
)


def test_min_jerk_profile_endpoints_and_peak_speed():
    assert min_jerk(0.0) == 0.0 and min_jerk(1.0) == 1.0 and min_jerk(0.5) == pytest.approx(0.5)
    h = 1e-6
    assert (min_jerk(h) - min_jerk(0)) / h == pytest.approx(0.0, abs=1e-6)
    T0, T1 = make_transform(p=(0, 0, 0)), make_transform(p=(0.3, 0, 0))
    reach = MinJerkReach(T0, T1, 0.0, 1.2)
    ts = np.linspace(0, 1.2, 2401)
    xs = np.array([reach(t)[0, 3] for t in ts])
    v = np.diff(xs) / np.diff(ts)
    assert v.max() == pytest.approx(min_jerk_peak_speed(0.3, 1.2), rel=1e-3)
    assert np.all(v >= -1e-12)  # monotone, no overshoot


def _view(t, phase, tcp, **kw):
    return OperatorView(t=t, phase=phase, active_arm="right", T_world_tcp={"right": tcp}, **kw)


def test_reaches_the_best_nearby_candidate_and_holds():
    tcp = make_transform(p=(0.5, -0.4, 0.6))
    goal = make_transform(p=(0.3, -0.2, 0.5))
    worse = Candidate(make_transform(p=(0.31, -0.2, 0.5)), 0.2)
    op = SimulatedOperator(QUIET, seed=1)
    cands = (Candidate(goal, 0.9), worse)
    for k in range(200):
        obs = op.act(_view(k * 0.02, Phase.DISASSEMBLY_APPROACH, tcp, candidates=cands))
    np.testing.assert_allclose(obs.T_world_target[:3, 3], goal[:3, 3], atol=1e-9)


def test_observations_lag_intent_by_the_latency_and_come_at_the_frame_rate():
    cfg = replace(QUIET, latency=0.1, rate=30.0)
    op = SimulatedOperator(cfg, seed=2)
    tcp = make_transform(p=(0.5, -0.4, 0.6))
    cands = (Candidate(make_transform(p=(0.2, -0.2, 0.5)), 0.9),)
    seen, intents = [], {}
    for k in range(2000):
        t = k * 0.001
        obs = op.act(_view(t, Phase.DISASSEMBLY_APPROACH, tcp, candidates=cands))
        intents[round(op._last_obs_t, 6)] = op.intent
        if obs.valid:
            seen.append((t, obs.t))
    assert seen, "no observation in 2 s"
    first_valid = seen[0][0]
    assert 0.1 <= first_valid <= 0.1 + 1 / 30 + 1e-3
    stamps = sorted({s for _, s in seen})
    assert np.median(np.diff(stamps)) == pytest.approx(1 / 30, rel=0.05)
    lags = [t - s for t, s in seen]
    assert min(lags) >= 0.1 - 1e-9 and max(lags) <= 0.1 + 2 / 30


def test_tracking_noise_has_the_configured_spread():
    cfg = replace(QUIET, noise_pos=0.003)
    op = SimulatedOperator(cfg, seed=3)
    tcp = make_transform(p=(0.5, -0.4, 0.6))
    pts = []
    for k in range(3000):
        obs = op.act(_view(k / 30, Phase.FIXATION_LOCKED, tcp))
        pts.append(obs.T_world_target[:3, 3])
    sd = np.std(np.array(pts), axis=0)
    np.testing.assert_allclose(sd, 0.003, rtol=0.2)


def test_pull_follows_diagonal_arrows_in_order():
    # A stiff arm: the gripper is where the hand was a moment ago.
    tcp = make_transform(p=(0.2, -0.3, 0.5))
    a1 = Arrow(np.array([0.2, -0.3, 0.5]), np.array([0.0, -1.0, 0.0]), 0.01)
    d2 = np.array([0.0, -math.cos(0.6), math.sin(0.6)])
    a2 = Arrow(a1.tip, d2, 0.05)
    op = SimulatedOperator(QUIET, seed=4)
    path = []
    for k in range(60):
        obs = op.act(_view(k / 30, Phase.PULL, tcp, arrows=(a1, a2)))
        path.append(obs.T_world_target[:3, 3])
        tcp = obs.T_world_target.copy()
    path = np.array(path)
    s = np.linalg.norm(path - path[0], axis=1)
    first = path[(s > 1e-4) & (s < 0.009)]
    assert np.allclose(first[:, [0, 2]], [0.2, 0.5], atol=1e-9)  # straight out along -y
    late = path[-1] - path[np.argmax(s >= 0.0105)]
    np.testing.assert_allclose(late / np.linalg.norm(late), d2, atol=1e-6)


def test_the_hand_keeps_to_an_arrow_until_the_gripper_has_come_its_length():
    # The hooks hold and the compliant arm has not moved: an operator who watches the
    # gripper keeps pushing along the first arrow (the force builds in its direction)
    # rather than turning to the second one.
    tcp = make_transform(p=(0.2, -0.3, 0.5))
    d1 = np.array([0.0, -math.cos(0.8), math.sin(0.8)])
    a1 = Arrow(np.array([0.2, -0.3, 0.5]), d1, 0.01)
    a2 = Arrow(a1.tip, np.array([0.0, -1.0, 0.0]), 0.05)
    op = SimulatedOperator(QUIET, seed=4)
    for k in range(60):  # 2 s at 40 mm/s: the hand is 80 mm out, eight arrow lengths
        obs = op.act(_view(k / 30, Phase.PULL, tcp, arrows=(a1, a2)))
    out = obs.T_world_target[:3, 3] - tcp[:3, 3]
    assert np.linalg.norm(out) > 0.05
    np.testing.assert_allclose(out / np.linalg.norm(out), d1, atol=1e-9)
    # once the gripper comes the arrow's length, the hand turns to the next arrow
    moved = make_transform(p=tcp[:3, 3] + 0.0101 * d1)
    first = op.act(_view(2.0, Phase.PULL, moved, arrows=(a1, a2))).T_world_target[:3, 3]
    later = op.act(_view(2.5, Phase.PULL, moved, arrows=(a1, a2))).T_world_target[:3, 3]
    np.testing.assert_allclose((later - first) / np.linalg.norm(later - first), a2.direction)


def test_same_seed_same_behaviour_other_seed_differs():
    def run(seed):
        op = SimulatedOperator(OperatorConfig(jump_rate=2.0), seed=seed)
        tcp = make_transform(p=(0.5, -0.4, 0.6))
        cands = (Candidate(make_transform(p=(0.2, -0.2, 0.5)), 0.9),)
        obs = [
            op.act(_view(k / 30, Phase.DISASSEMBLY_APPROACH, tcp, candidates=cands))
            for k in range(120)
        ]
        return np.array([o.T_world_target for o in obs[10:]])

    np.testing.assert_array_equal(run(5), run(5))
    assert not np.allclose(run(5), run(6))


def test_fast_moves_make_the_target_jump():
    cfg = replace(QUIET, jump_rate=1.0)
    op = SimulatedOperator(cfg, seed=7)
    tcp = make_transform(p=(0.5, -0.4, 0.6))
    pts = np.array(
        [
            op.act(_view(k / 30, Phase.FIXATION_LOCKED, tcp)).T_world_target[:3, 3]
            for k in range(30 * 60)
        ]
    )
    dev = np.linalg.norm(pts - tcp[:3, 3], axis=1)
    jumped = dev > 0.09
    onsets = np.count_nonzero(jumped[1:] & ~jumped[:-1])
    assert 30 <= onsets <= 90  # about one a second over a minute


def test_config_is_validated():
    with pytest.raises(ConfigError, match=r"operator\.reach_speed"):
        OperatorConfig(reach_speed=-1.0)
