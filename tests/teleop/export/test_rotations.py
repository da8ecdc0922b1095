"""6D rotations and batched slerp against scipy's own slerp and the group's properties."""

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from unsnap.teleop.export.rotations import (
    matrix_from_rot6d,
    rot6d_from_matrix,
    slerp_matrices,
    slerp_quats,
)


def test_6d_is_the_first_two_columns_and_round_trips():
    R = Rotation.random(50, random_state=0).as_matrix()
    d6 = rot6d_from_matrix(R)
    np.testing.assert_array_equal(d6[:, :3], R[:, :, 0])
    np.testing.assert_array_equal(d6[:, 3:], R[:, :, 1])
    np.testing.assert_allclose(matrix_from_rot6d(d6), R, atol=1e-12)
    np.testing.assert_array_equal(rot6d_from_matrix(np.eye(3)), [1, 0, 0, 0, 1, 0])


def test_any_6d_with_independent_halves_gives_a_rotation():
    d6 = np.random.default_rng(1).normal(size=(20, 6))
    R = matrix_from_rot6d(d6)
    np.testing.assert_allclose(
        R @ np.swapaxes(R, 1, 2), np.broadcast_to(np.eye(3), R.shape), atol=1e-12
    )
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-12)


def test_slerp_agrees_with_scipy_and_hits_the_ends():
    a = Rotation.random(30, random_state=2)
    b = Rotation.random(30, random_state=3)
    s = np.linspace(0, 1, 30)
    got = slerp_matrices(a.as_matrix(), b.as_matrix(), s)
    for k in range(30):
        ref = Slerp([0, 1], Rotation.concatenate([a[k], b[k]]))([s[k]]).as_matrix()[0]
        np.testing.assert_allclose(got[k], ref, atol=1e-9)
    np.testing.assert_allclose(got[0], a[0].as_matrix(), atol=1e-12)
    np.testing.assert_allclose(got[-1], b[-1].as_matrix(), atol=1e-9)
    q = slerp_quats(a.as_quat(scalar_first=True), b.as_quat(scalar_first=True), s)
    np.testing.assert_allclose(Rotation.from_quat(q, scalar_first=True).as_matrix(), got, atol=1e-9)


def test_6d_entries_stay_within_minus_one_to_one():
    """R[k+1] R[k]^T of two near-equal rotations rounds to entries of 1 + 1e-15; robomimic's
    get_dataset_info.py refuses actions outside [-1, 1], so the 6D is clipped there."""
    R = Rotation.random(200, random_state=1).as_matrix()
    dR = R[1:] @ np.swapaxes(R[:-1], 1, 2)
    near = R @ np.swapaxes(R, 1, 2)  # the identity, up to rounding
    assert np.abs(near).max() > 1.0  # rounding really goes past 1 here
    d6 = rot6d_from_matrix(near)
    assert d6.max() == 1.0 and d6.min() >= -1.0
    np.testing.assert_allclose(matrix_from_rot6d(rot6d_from_matrix(dR)), dR, atol=1e-12)
