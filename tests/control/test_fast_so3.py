"""The loop's float-based rotation helpers agree with the general SE(3) helpers."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.control.fast_so3 import exp_rotvec, rotvec_between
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
