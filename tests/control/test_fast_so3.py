"""The loop's float-based rotation helpers agree with the general SE(3) helpers, and their
compiled forms with them."""

import functools
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.control.float_reference import numpy_products_are_fma_chains
from unsnap.control.fast_so3 import (
    exp_of,
    exp_rotvec,
    log_of,
    mat9,
    mul,
    mul_t,
    rot_of,
    rotvec_between,
)
from unsnap.geometry.se3 import matrix_to_rotvec, rotvec_to_matrix

rotvecs = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3).map(np.array)


@settings(max_examples=200, deadline=None)
@given(a=rotvecs, b=rotvecs)
def test_rotvec_between_matches_the_so3_log(a, b):
    Ra, Rb = rotvec_to_matrix(a), rotvec_to_matrix(b)
    ref = matrix_to_rotvec(Ra @ Rb.T)
    got = np.array(rotvec_between(Ra, Rb))
    if np.linalg.norm(ref) < np.pi - 1e-3:  # at pi the sign of the axis is arbitrary
        np.testing.assert_allclose(got, ref, atol=1e-9)
    np.testing.assert_allclose(rotvec_to_matrix(got) @ Rb, Ra, atol=1e-9)


def test_rotvec_between_near_pi_and_identity():
    R = rotvec_to_matrix([np.pi - 1e-9, 0, 0])
    assert abs(np.linalg.norm(rotvec_between(R, np.eye(3))) - np.pi) < 1e-6
    assert np.linalg.norm(rotvec_between(np.eye(3), np.eye(3))) == 0.0


@settings(max_examples=200, deadline=None)
@given(a=rotvecs)
def test_exp_rotvec_matches_rodrigues(a):
    np.testing.assert_allclose(exp_rotvec(*a), rotvec_to_matrix(a), atol=1e-12)
    small = a * 1e-9
    np.testing.assert_allclose(exp_rotvec(*small), rotvec_to_matrix(small), atol=1e-15)


def _rotvec_between_matmul(R_target, R):
    """rotvec_between as it was written with `@` (the reference for the `.dot` version)."""
    e = (R_target @ R.T).ravel().tolist()
    wx, wy, wz = 0.5 * (e[7] - e[5]), 0.5 * (e[2] - e[6]), 0.5 * (e[3] - e[1])
    s = math.sqrt(wx * wx + wy * wy + wz * wz)
    c = 0.5 * (e[0] + e[4] + e[8] - 1.0)
    k = math.atan2(s, c) / s if s > 1e-12 else 1.0
    return k * wx, k * wy, k * wz


def test_the_tick_versions_equal_their_numpy_forms_bit_for_bit():
    rng = np.random.default_rng(5)
    for _ in range(500):
        a, b = rng.normal(size=3), rng.normal(scale=0.1, size=3)
        T = np.eye(4)
        T[:3, :3] = rotvec_to_matrix(a)  # a strided (3, 3) view, as the tick passes it
        R = rotvec_to_matrix(a + b)
        assert rotvec_between(T[:3, :3], R) == _rotvec_between_matmul(T[:3, :3], R)
        assert rotvec_between(R, T[:3, :3]) == _rotvec_between_matmul(R, T[:3, :3])
        x, y, z = b.tolist()
        t2 = x * x + y * y + z * z
        t = math.sqrt(t2)
        sa, sb = math.sin(t) / t, (1.0 - math.cos(t)) / t2
        nested = np.array(
            [
                [1.0 - sb * (y * y + z * z), -sa * z + sb * x * y, sa * y + sb * x * z],
                [sa * z + sb * x * y, 1.0 - sb * (x * x + z * z), -sa * x + sb * y * z],
                [-sa * y + sb * x * z, sa * x + sb * y * z, 1.0 - sb * (x * x + y * y)],
            ]
        )
        np.testing.assert_array_equal(exp_rotvec(x, y, z), nested)
        np.testing.assert_array_equal(exp_rotvec(x, y, z).dot(R), nested @ R)


def _rotations(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Random rotations, the identity, and half turns (the log's branch near pi)."""
    out = [np.eye(3)]
    for k in range(n):
        a = rng.normal(size=3)
        if k % 4 == 0:
            a *= np.pi / np.linalg.norm(a)
        elif k % 4 == 1:
            a *= 1e-9
        out.append(rotvec_to_matrix(a))
    return out


def test_the_compiled_forms_are_the_float_forms_to_the_bit():
    """`log_of(mul_t(...))` is `rotvec_between`, `mul(exp_of(...), R)` is
    `exp_rotvec(...).dot(R)`: the products summed as numpy's 3x3 products are."""
    same = np.testing.assert_array_equal
    if not numpy_products_are_fma_chains():  # another BLAS kernel: to an ulp
        same = functools.partial(np.testing.assert_allclose, rtol=1e-12, atol=1e-15)
    rng = np.random.default_rng(4)
    Rs = _rotations(rng, 2000)
    for k in range(len(Rs) - 1):
        A, B = Rs[k], Rs[k + 1]
        if k % 7 == 0:
            B = A.copy()  # zero rotation between them
        same(log_of(mul_t(rot_of(A), rot_of(B))), rotvec_between(A, B))
        r = rng.normal(scale=(1e-9, 0.1, 3.0)[k % 3], size=3)
        np.testing.assert_array_equal(np.reshape(exp_of(*r), (3, 3)), exp_rotvec(*r))
        want = exp_rotvec(*r).dot(B)
        same(np.reshape(mul(exp_of(*r), rot_of(B)), (3, 3)), want)
        np.testing.assert_array_equal(np.reshape(mat9(A.ravel(), 0, 3), (3, 3)), A)
