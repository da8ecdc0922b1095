"""Cartesian speed/acceleration limits: a target jump becomes a bounded motion that
arrives without overshoot; a target moving within the limits is followed exactly."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.control.cartesian_limiter import CartesianLimiter, CartesianLimits, braking_speed
from unsnap.control.fast_so3 import exp_rotvec, rotvec_between
from unsnap.errors import ConfigError

DT = 0.001
LIM = CartesianLimits(
    linear_speed=0.25, linear_acceleration=2.0, angular_speed=1.0, angular_acceleration=8.0
)
TOL = 1e-9


def _pose(p=(0, 0, 0), r=(0, 0, 0)):
    T = np.eye(4)
    T[:3, :3] = exp_rotvec(*r)
    T[:3, 3] = p
    return T


def _run(lim, targets):
    out = [lim.T_world_cmd]
    for T in targets:
        out.append(lim.step(T))
    return np.array(out)


def _rates(cmds):
    """Linear and angular speeds and accelerations of a command sequence, by differences."""
    v = np.diff(cmds[:, :3, 3], axis=0) / DT
    w = np.array([rotvec_between(b[:3, :3], a[:3, :3]) for a, b in itertools.pairwise(cmds)]) / DT
    return v, w, np.diff(v, axis=0) / DT, np.diff(w, axis=0) / DT


def _within(cmds):
    if len(cmds) < 3:
        return
    v, w, a, al = _rates(cmds)
    assert np.linalg.norm(v, axis=1).max() <= LIM.linear_speed + TOL
    assert np.linalg.norm(w, axis=1).max() <= LIM.angular_speed + TOL
    assert np.linalg.norm(a, axis=1).max() <= LIM.linear_acceleration * (1 + 1e-6)
    assert np.linalg.norm(al, axis=1).max() <= LIM.angular_acceleration * (1 + 1e-6)


def test_a_03m_target_jump_becomes_a_bounded_motion_without_overshoot():
    lim = CartesianLimiter(LIM, DT)
    lim.reset(_pose())
    goal = _pose((0.3, 0.0, 0.0))
    cmds = _run(lim, [goal] * 2500)
    _within(cmds)
    x = cmds[:, 0, 3]
    assert np.all(np.diff(x) >= -TOL) and x.max() <= 0.3 + TOL  # monotone, no overshoot
    assert x[-1] == pytest.approx(0.3, abs=1e-12)
    v, _, _, _ = _rates(cmds)
    # It used the limits: cruise at the speed limit, arrive in about d/v + v/a.
    assert np.linalg.norm(v, axis=1).max() == pytest.approx(LIM.linear_speed, rel=1e-6)
    t_arrive = DT * int(np.argmax(np.abs(x - 0.3) < 1e-12))
    assert t_arrive == pytest.approx(0.3 / 0.25 + 0.25 / 2.0, abs=0.01)


def test_a_rotation_jump_is_bounded_too():
    lim = CartesianLimiter(LIM, DT)
    lim.reset(_pose())
    goal = _pose(r=(0.0, 0.0, 1.5))
    cmds = _run(lim, [goal] * 2500)
    _within(cmds)
    np.testing.assert_allclose(cmds[-1], goal, atol=1e-9)


def test_a_target_moving_within_the_limits_is_followed_exactly():
    lim = CartesianLimiter(LIM, DT)
    lim.reset(_pose())
    # A smooth start (0.5 s to 0.2 m/s at 0.4 m/s^2), then constant speed, plus a slow turn.
    t = DT * np.arange(1, 3001)
    s = np.where(t < 0.5, 0.2 * t**2, 0.2 * (t - 0.25))
    targets = [_pose((si, 0.5 * si, 0.0), (0.0, 0.3 * si, 0.0)) for si in s]
    cmds = _run(lim, targets)
    err = np.abs(cmds[1:, :3, 3] - np.array([T[:3, 3] for T in targets])).max(axis=1)
    assert err.max() < 1e-9
    assert not lim.speed_limited and not lim.accel_limited


def test_fast_target_is_chased_then_tracked():
    lim = CartesianLimiter(LIM, DT)
    lim.reset(_pose())
    t = DT * np.arange(1, 3001)
    targets = [_pose((0.2 * ti, 0.0, 0.0)) for ti in t]  # 0.2 m/s from the first tick
    cmds = _run(lim, targets)
    _within(cmds)
    err = np.abs(cmds[1:, 0, 3] - 0.2 * t)
    assert err[-1] < 1e-9  # caught up
    assert np.all(cmds[1:, 0, 3] <= 0.2 * t + 1e-9)  # never ahead of it


@settings(max_examples=60, deadline=None)
@given(
    jumps=st.lists(
        st.tuples(
            st.floats(-0.5, 0.5),
            st.floats(-0.5, 0.5),
            st.floats(-0.5, 0.5),
            st.floats(-2, 2),
            st.floats(-2, 2),
            st.floats(-2, 2),
            st.integers(1, 400),
        ),
        min_size=1,
        max_size=6,
    )
)
def test_limits_hold_for_any_sequence_of_jumps(jumps):
    lim = CartesianLimiter(LIM, DT)
    lim.reset(_pose())
    targets = []
    for x, y, z, a, b, c, n in jumps:
        targets += [_pose((x, y, z), (a, b, c))] * n
    _within(_run(lim, targets))


def test_stop_along_removes_motion_into_a_direction_at_once():
    lim = CartesianLimiter(LIM, DT)
    lim.reset(_pose())
    for _ in range(300):
        lim.step(_pose((1.0, 1.0, 0.0)))
    v = lim.linear_velocity
    n = np.array([-1.0, 0.0, 0.0])  # external force pushing back along -x
    lim.stop_along(n, None)
    assert lim.linear_velocity @ n >= -1e-15
    np.testing.assert_allclose(lim.linear_velocity[1], v[1])


def test_freezing_the_target_at_the_stopping_pose_stops_there():
    lim = CartesianLimiter(LIM, DT)
    lim.reset(_pose())
    for _ in range(400):
        lim.step(_pose((1.0, 0.0, 0.0), (0.0, 0.0, 1.0)))
    stop = lim.stopping_pose()
    x0 = lim.p[0]
    cmds = _run(lim, [stop] * 1000)
    _within(cmds)
    x = cmds[:, 0, 3]
    assert np.all(np.diff(x) >= -1e-12)  # no coming back
    np.testing.assert_allclose(cmds[-1], stop, atol=1e-9)
    assert stop[0, 3] - x0 < 0.25**2 / (2 * 2.0) + 0.25 * DT


def test_braking_speed_stops_within_the_distance():
    for d in (1e-6, 1e-3, 0.05, 0.3):
        v = braking_speed(d, 2.0, DT)
        covered = 0.0
        while v > 0:
            covered += v * DT
            v -= 2.0 * DT
        assert covered <= d * (1 + 1e-9)


def test_limits_config_is_checked():
    with pytest.raises(ConfigError, match="linear_speed"):
        CartesianLimits(linear_speed=0.0)
    with pytest.raises(ConfigError, match="angular_acceleration"):
        CartesianLimits(angular_acceleration=-1.0)
