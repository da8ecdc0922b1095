"""The command guard: position and speed limits always hold, goals are reached smoothly."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.errors import ConfigError
from unsnap.models.iiwa import IIWA14
from unsnap.robots.kuka.guard import GuardLimits, JointCommandGuard

ARM = IIWA14.limits()
LIM = GuardLimits.from_arm(ARM, margin=0.035, velocity_scale=0.9, acceleration=6.0)
DT = 0.001

angles = st.floats(-4.0, 4.0, allow_nan=False)
goal_st = st.one_of(st.none(), st.lists(angles, min_size=7, max_size=7))


@settings(max_examples=60, deadline=None)
@given(
    seed=st.lists(st.floats(-3.2, 3.2), min_size=7, max_size=7),
    goals=st.lists(st.tuples(goal_st, st.integers(1, 300)), min_size=1, max_size=6),
)
def test_no_command_violates_position_or_speed_limits(seed, goals):
    g = JointCommandGuard(LIM, DT)
    q = np.array(seed)
    g.reset(q)
    step_max = LIM.velocity * DT + 1e-12
    for goal, n in goals:
        for _ in range(n):
            q_new = g.step(goal)
            assert np.all(np.abs(q_new - q) <= step_max)
            inside = (q >= LIM.lower) & (q <= LIM.upper)
            # inside stays inside; outside never moves farther out
            assert np.all(~inside | ((q_new >= LIM.lower - 1e-12) & (q_new <= LIM.upper + 1e-12)))
            assert np.all(
                inside
                | (
                    np.abs(np.clip(q_new, LIM.lower, LIM.upper) - q_new)
                    <= np.abs(np.clip(q, LIM.lower, LIM.upper) - q) + 1e-12
                )
            )
            q = q_new


def test_far_goal_is_a_smooth_bounded_ramp_that_arrives():
    g = JointCommandGuard(LIM, DT)
    q0 = np.zeros(7)
    g.reset(q0)
    goal = np.full(7, 1.0)
    qs = [q0]
    for _ in range(5000):
        qs.append(g.step(goal))
    qs = np.array(qs)
    v = np.diff(qs, axis=0) / DT
    acc = np.diff(v, axis=0) / DT
    assert np.allclose(qs[-1], goal, atol=1e-9)
    assert np.all(np.abs(v) <= LIM.velocity + 1e-9)
    assert np.all(np.abs(acc) <= LIM.acceleration + 1e-6)
    # speed reaches the limit of the slowest joint's plateau, then comes down to zero
    assert np.max(np.abs(v[:, 3])) == pytest.approx(LIM.velocity[3], rel=1e-6)
    assert np.all(np.abs(v[-10:]) < 1e-9)


def test_goal_outside_the_limits_stops_at_the_limit():
    g = JointCommandGuard(LIM, DT)
    g.reset(np.zeros(7))
    for _ in range(10000):
        q = g.step(np.full(7, 10.0))
    assert np.allclose(q, LIM.upper)


def test_none_brakes_to_a_stop_at_the_acceleration_limit():
    g = JointCommandGuard(LIM, DT)
    g.reset(np.zeros(7))
    for _ in range(500):
        g.step(np.full(7, 2.0))
    v0 = g.v.copy()
    n = 0
    while np.any(g.v != 0.0):
        before = g.v.copy()
        g.step(None)
        assert np.all(np.abs(g.v - before) <= LIM.acceleration * DT + 1e-9)
        n += 1
    assert n == pytest.approx(np.max(np.abs(v0) / (LIM.acceleration * DT)), abs=2)


def test_bad_limits_are_refused():
    with pytest.raises(ConfigError):
        GuardLimits(
            lower=np.ones(7), upper=np.zeros(7), velocity=np.ones(7), acceleration=np.ones(7)
        )
    with pytest.raises(ConfigError):
        JointCommandGuard(LIM, 0.0)
