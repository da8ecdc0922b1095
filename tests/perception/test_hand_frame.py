import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.perception.hand_frame import DegenerateHandFrameError, hand_frame

unit = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
    lambda v: 0.2 < math.sqrt(sum(c * c for c in v)) <= 1.0
)


def _known_pose(x_dir, position):
    """The ground-truth frame the paper's definition implies for an x axis: y is the optical
    axis orthogonalised against x, z = x cross y."""
    x = np.asarray(x_dir, float)
    x /= np.linalg.norm(x)
    d = np.array([0.0, 0.0, 1.0])
    y = d - (d @ x) * x
    y /= np.linalg.norm(y)
    T = np.eye(4)
    T[:3, 0], T[:3, 1], T[:3, 2], T[:3, 3] = x, y, np.cross(x, y), position
    return T


@settings(max_examples=300, deadline=None)
@given(
    x_dir=unit.filter(
        lambda v: abs(v[2]) / math.sqrt(sum(c * c for c in v)) < math.cos(math.radians(15))
    ),
    position=st.tuples(st.floats(-0.6, 0.6), st.floats(-0.5, 0.5), st.floats(0.2, 2.5)),
    half_angle=st.floats(math.radians(3), math.radians(80)),
    roll=st.floats(-math.pi, math.pi),
    len_index=st.floats(0.03, 0.13),
    len_thumb=st.floats(0.02, 0.09),
)
def test_recovers_a_known_pose_exactly(x_dir, position, half_angle, roll, len_index, len_thumb):
    T = _known_pose(x_dir, position)
    x, y, z = T[:3, 0], T[:3, 1], T[:3, 2]
    w = math.cos(roll) * y + math.sin(roll) * z  # plane of thumb and index, any roll about x
    wrist = T[:3, 3]
    index = wrist + len_index * (math.cos(half_angle) * x + math.sin(half_angle) * w)
    thumb = wrist + len_thumb * (math.cos(half_angle) * x - math.sin(half_angle) * w)
    got = hand_frame(wrist, index, thumb)
    np.testing.assert_allclose(got, T, atol=1e-9)
    R = got[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


@settings(max_examples=100, deadline=None)
@given(
    rot=st.tuples(st.floats(-3, 3), st.floats(-3, 3), st.floats(-3, 3)),
    shift=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)),
)
def test_moves_with_a_translation_of_the_keypoints(rot, shift):
    wrist, index, thumb = (
        np.array([0.0, 0.0, 0.6]),
        np.array([0.09, 0.01, 0.62]),
        np.array([0.05, -0.05, 0.58]),
    )
    T0 = hand_frame(wrist, index, thumb)
    T1 = hand_frame(wrist + shift, index + shift, thumb + shift)
    np.testing.assert_allclose(T1[:3, :3], T0[:3, :3], atol=1e-12)
    np.testing.assert_allclose(T1[:3, 3], T0[:3, 3] + shift, atol=1e-12)


def test_collinear_same_direction_is_well_defined():
    wrist = np.array([0.0, 0.0, 0.5])
    T = hand_frame(wrist, wrist + [0.09, 0, 0], wrist + [0.05, 0, 0])
    np.testing.assert_allclose(T[:3, 0], [1, 0, 0])
    np.testing.assert_allclose(T[:3, 1], [0, 0, 1])


@pytest.mark.parametrize(
    ("index", "thumb", "match"),
    [
        ([0.09, 0, 0.5], [-0.05, 0, 0.5], "opposite"),  # collinear through the wrist
        ([0.0, 0.0, 0.5], [0.05, 0.02, 0.5], "long"),  # index base on the wrist
        ([0.0, 0.0, 0.59], [0.0, 0.001, 0.55], "depth direction"),  # x along the optical axis
        ([np.nan, 0, 0.5], [0.05, 0, 0.5], "finite"),
    ],
)
def test_degenerate_keypoints_are_refused(index, thumb, match):
    with pytest.raises(DegenerateHandFrameError, match=match):
        hand_frame([0.0, 0.0, 0.5], index, thumb)
