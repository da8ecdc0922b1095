"""The compiled Cartesian limiter against its float form (tests/control/float_reference.py):
the same command, velocity and flags to the bit, step after step, for random target
sequences that exercise landing, braking, the speed and acceleration limits, far jumps,
rotations near pi, zero rotations and a target sitting on the command."""

from __future__ import annotations

import numpy as np
import pytest

from tests.control.float_reference import (
    FloatCartesianLimiter,
    float_braking_speed,
    numpy_products_are_fma_chains,
)
from unsnap.control.cartesian_limiter import CartesianLimiter, CartesianLimits, braking_speed
from unsnap.control.fast_so3 import exp_rotvec
from unsnap.geometry.se3 import rotvec_to_matrix

DT = 0.001
bit_for_bit = pytest.mark.skipif(
    not numpy_products_are_fma_chains(),
    reason="numpy's 3x3 products on this CPU are not fma chains: the kernels agree to an ulp",
)
LIM = CartesianLimits(
    linear_speed=0.25, linear_acceleration=2.0, angular_speed=1.0, angular_acceleration=8.0
)


def _pose(rng: np.random.Generator) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = rotvec_to_matrix(rng.normal(size=3))
    T[:3, 3] = rng.normal(scale=0.3, size=3)
    return T


def _targets(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """A walk of targets: smooth motion (followed exactly once caught), an event every 500
    steps (a jump: braking; a half turn about a random axis: the log near pi; a fast move:
    the speed limit) and holds (zero rotation between targets)."""
    T = _pose(rng)
    vel, rate = rng.normal(scale=0.05, size=3), rng.normal(scale=0.2, size=3)
    out = []
    for k in range(n):
        T = T.copy()
        event = rng.integers(3) if k % 500 == 499 else -1
        if event == 0:  # jump, and a new motion
            T[:3, 3] += rng.normal(scale=0.03, size=3)
            T[:3, :3] = exp_rotvec(*rng.normal(scale=0.2, size=3)).dot(T[:3, :3])
            vel, rate = rng.normal(scale=0.05, size=3), rng.normal(scale=0.2, size=3)
        elif event == 1:  # half a turn about a random axis
            a = rng.normal(size=3)
            T[:3, :3] = rotvec_to_matrix(np.pi * a / np.linalg.norm(a)) @ T[:3, :3]
        elif event == 2:  # a fast move
            vel = rng.normal(scale=0.5, size=3)
        elif rng.random() < 0.9:  # smooth motion, else the same target again
            T[:3, 3] += vel * DT
            T[:3, :3] = exp_rotvec(*(rate * DT)).dot(T[:3, :3])
        out.append(T)
    return out


def _same(a: CartesianLimiter, b: FloatCartesianLimiter) -> None:
    np.testing.assert_array_equal(a.p, b.p)
    np.testing.assert_array_equal(a.R, b.R)
    assert a.v == b.v and a.w == b.w
    assert (a.speed_limited, a.accel_limited) == (b.speed_limited, b.accel_limited)


@bit_for_bit
@pytest.mark.parametrize("seed", range(5))
def test_the_compiled_step_is_the_float_step_to_the_bit(seed):
    rng = np.random.default_rng(seed)
    lim, ref = CartesianLimiter(LIM, DT), FloatCartesianLimiter(LIM, DT)
    targets = _targets(rng, 3000)
    lim.reset(targets[0])
    ref.reset(targets[0])
    flags = set()
    for k, T in enumerate(targets):
        if k % 97 == 0:
            lim.forget_target_motion()
            ref.forget_target_motion()
        if k % 131 == 0:  # the guard's stop and the controller's windup pull-back
            d = rng.normal(size=3)
            d /= np.linalg.norm(d)
            lim.stop_along(d, -d)
            ref.stop_along(d, -d)
        np.testing.assert_array_equal(lim.step(T), ref.step(T))
        _same(lim, ref)
        flags.add((lim.speed_limited, lim.accel_limited))
    np.testing.assert_array_equal(lim.stopping_pose(), ref.stopping_pose())
    np.testing.assert_array_equal(lim.T_world_cmd, ref.T_world_cmd)
    assert len(flags) >= 3  # the walk reached the limits and landed


@bit_for_bit
def test_a_target_at_the_limits_is_followed_to_the_bit():
    """A target moving exactly at the speed limit, and one a hair above it."""
    for speed in (LIM.linear_speed, np.nextafter(LIM.linear_speed, 1.0), 0.999 * LIM.linear_speed):
        lim, ref = CartesianLimiter(LIM, DT), FloatCartesianLimiter(LIM, DT)
        lim.reset(np.eye(4))
        ref.reset(np.eye(4))
        T = np.eye(4)
        for k in range(400):
            T = T.copy()
            T[0, 3] = speed * DT * k
            T[:3, :3] = exp_rotvec(0.0, 0.0, LIM.angular_speed * DT * k)
            np.testing.assert_array_equal(lim.step(T), ref.step(T))
            _same(lim, ref)


def test_the_state_can_be_set_and_read_as_before():
    lim = CartesianLimiter(LIM, DT)
    lim.p = np.array([0.1, 0.2, 0.3])
    lim.R = exp_rotvec(0.1, 0.2, 0.3)
    lim.v = (0.01, 0.0, -0.01)
    lim.w = (0.0, 0.1, 0.0)
    np.testing.assert_array_equal(lim.p, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(lim.R, exp_rotvec(0.1, 0.2, 0.3))
    assert lim.v == (0.01, 0.0, -0.01) and lim.w == (0.0, 0.1, 0.0)
    p = lim.p
    lim.step(np.eye(4))
    np.testing.assert_array_equal(p, [0.1, 0.2, 0.3])  # a copy, not the state


def test_braking_speed_is_the_float_one():
    rng = np.random.default_rng(3)
    for d, a in zip(rng.exponential(0.05, 2000), rng.uniform(0.5, 50.0, 2000), strict=True):
        assert braking_speed(d, a, DT) == float_braking_speed(d, a, DT)
    assert braking_speed(0.0, 2.0, DT) == float_braking_speed(0.0, 2.0, DT) == 0.0
