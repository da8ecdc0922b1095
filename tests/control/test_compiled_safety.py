"""The compiled wrench grading, rigid-transform check and command rotation against their
float forms (tests/control/float_reference.py), to the bit: wrenches around every grade
boundary, zero wrenches, exact limits; transforms valid, off by more or less than the
tolerance, reflected, with NaN or inf, with a wrong bottom row."""

from __future__ import annotations

import math

import numpy as np

from tests.control.float_reference import FloatWrenchGuard, float_valid_transform
from unsnap.control.cartesian_limiter import CartesianLimiter, CartesianLimits
from unsnap.control.input_check import valid_transform
from unsnap.control.wrench_guard import WrenchGuard, WrenchGuardConfig
from unsnap.geometry.se3 import rotvec_to_matrix


def test_the_grading_is_the_float_grading_to_the_bit():
    rng = np.random.default_rng(0)
    for c in (WrenchGuardConfig(), WrenchGuardConfig(force_limit=40, torque_limit=3.0)):
        g, ref = WrenchGuard(c), FloatWrenchGuard(c)
        for k in range(4000):
            w = rng.normal(size=6)
            w[:3] *= c.force_limit * rng.uniform(0.0, 1.3) / np.linalg.norm(w[:3])
            w[3:] *= c.torque_limit * rng.uniform(0.0, 1.3) / np.linalg.norm(w[3:])
            if k % 9 == 0:
                w[:3] = 0.0
            if k % 10 == 0:  # exactly on a boundary
                f = (c.block_fraction, c.retreat_fraction, 1.0)[k % 3] * c.force_limit
                w[:3] = (f, 0.0, 0.0)
            assert g.assess(w) == ref.assess(w)
            assert (g.peak_force, g.peak_torque) == (ref.peak_force, ref.peak_torque)


def _transforms(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    out = []
    for k in range(n):
        T = np.eye(4)
        T[:3, :3] = rotvec_to_matrix(rng.normal(size=3))
        T[:3, 3] = rng.normal(size=3)
        kind = k % 8
        if kind == 1:
            T[rng.integers(3), rng.integers(3)] += rng.choice([1e-7, 2e-6, 1e-3])
        elif kind == 2:
            T[:3, 0] *= -1.0  # a reflection
        elif kind == 3:
            T[rng.integers(4), rng.integers(4)] = rng.choice([math.nan, math.inf, -math.inf])
        elif kind == 4:
            T[3, rng.integers(4)] += 1e-12
        elif kind == 5:
            T[:3, 3] = (1e308, 1e308, -1e308)  # finite, but the rows' sums overflow
        out.append(T)
    return out


def test_the_transform_check_is_the_float_check():
    rng = np.random.default_rng(1)
    seen = set()
    for T in _transforms(rng, 4000):
        for tol in (1e-6, 1e-9):
            got = valid_transform(T, tol=tol)
            assert got == float_valid_transform(T, tol=tol)
            seen.add(got)
    assert seen == {True, False}
    for bad in (None, np.eye(3), [[1, 2], [3, 4]], "abc", np.eye(4).astype(int)):
        assert valid_transform(bad) == float_valid_transform(bad)


def test_the_command_rotation_is_numpys_product():
    rng = np.random.default_rng(2)
    lim = CartesianLimiter(CartesianLimits(), 0.001)
    for _ in range(2000):
        lim.R = rotvec_to_matrix(rng.normal(size=3))
        v = rng.normal(size=3)
        np.testing.assert_array_equal(lim.rotate(v), lim.R.dot(v))
