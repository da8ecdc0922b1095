"""The tracker tells "no depth at the hand" (every keypoint window a hole: zero, NaN or out
of range) from "too few keypoints with depth", and every status has words for reports."""

from __future__ import annotations

from typing import get_args

import numpy as np
import pytest

from unsnap.perception.config import HandTrackerConfig
from unsnap.perception.frame import CameraFrame
from unsnap.perception.hand_tracker import STATUS_TEXT, HandTracker, Status
from unsnap.perception.synthetic_hand import (
    palm_facing_pose,
    render_hand_depth,
    synthetic_landmarks,
)

BLACK = np.zeros((480, 640, 3), np.uint8)


class _OneHand:
    def __init__(self, hands):
        self.hands = hands

    def detect(self, rgb):
        return self.hands

    def close(self):
        pass


def _status(K, depth_of) -> Status:
    T = palm_facing_pose((-0.08, 0.0, 0.5))
    view = render_hand_depth(T, K, handedness="right")
    hl = synthetic_landmarks(view, handedness="right", T_cam_model=T)
    tracker = HandTracker(HandTrackerConfig(mode="rgbd"), detector=_OneHand([hl]))
    depth = depth_of(view.depth_m.copy(), hl.uv)
    return tracker.process(CameraFrame(0.0, BLACK, depth, K)).status


def _only_at(depth, uv, keep):
    out = np.zeros_like(depth)
    for u, v in np.rint(uv[keep]).astype(int):
        out[v - 3 : v + 4, u - 3 : u + 4] = depth[v - 3 : v + 4, u - 3 : u + 4]
    return out


@pytest.mark.parametrize(
    ("name", "depth_of", "status"),
    [
        ("as rendered", lambda d, uv: d, "ok"),
        ("all zero", lambda d, uv: np.zeros_like(d), "no_depth"),
        ("all NaN", lambda d, uv: np.full_like(d, np.nan), "no_depth"),
        ("beyond the sensor's range", lambda d, uv: np.full_like(d, 9.0), "no_depth"),
        ("at three keypoints only", lambda d, uv: _only_at(d, uv, [0, 5, 9]), "too_few_keypoints"),
    ],
)
def test_depth_holes_at_the_hand_give_their_own_status(K640, name, depth_of, status):
    assert _status(K640, depth_of) == status, name


def test_a_missing_depth_image_in_rgbd_mode_is_no_depth(K640):
    assert _status(K640, lambda d, uv: None) == "no_depth"


def test_every_status_has_words():
    assert set(STATUS_TEXT) == set(get_args(Status))
    assert all(STATUS_TEXT.values())
