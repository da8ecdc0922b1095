"""Behaviour of the tracking pipeline on synthetic hands (no MediaPipe): lost and stale hands
give no pose, outliers never jump, handedness selection, label flips, RGB-only PnP."""

import math
from dataclasses import replace

import numpy as np
import pytest

from unsnap.geometry.se3 import rotvec_to_matrix
from unsnap.perception.config import FilterConfig, HandTrackerConfig
from unsnap.perception.frame import CameraFrame
from unsnap.perception.hand_frame import hand_frame
from unsnap.perception.hand_landmarks import WRIST
from unsnap.perception.hand_tracker import HandTracker
from unsnap.perception.synthetic_hand import (
    model_keypoints,
    palm_facing_pose,
    render_hand_depth,
    synthetic_landmarks,
)

BLACK = np.zeros((480, 640, 3), np.uint8)


class ScriptedDetector:
    """Returns the landmarks queued for each call (a list per frame)."""

    def __init__(self):
        self.queue = []
        self.closed = False

    def detect(self, rgb):
        return self.queue.pop(0) if self.queue else []

    def close(self):
        self.closed = True


def _scene(K, position, *, handedness="right", yaw=0.0):
    T = palm_facing_pose(position, yaw_rad=yaw)
    view = render_hand_depth(T, K, handedness=handedness)
    return view, synthetic_landmarks(view, handedness=handedness, T_cam_model=T)


def _frame(K, t, depth):
    return CameraFrame(timestamp_s=t, color=BLACK, depth_m=depth, intrinsics=K)


def _tracker(**cfg):
    det = ScriptedDetector()
    return HandTracker(HandTrackerConfig(**cfg), detector=det), det


def test_pose_in_camera_and_world_frames(K640):
    view, hl = _scene(K640, (-0.08, 0.0, 0.5))
    tr, det = _tracker()
    det.queue.append([hl])
    res = tr.process(_frame(K640, 0.0, view.depth_m))
    assert res.status == "ok" and res.pose.source == "rgbd" and res.pose.handedness == "right"
    kp = view.keypoints_cam
    np.testing.assert_allclose(res.pose.T_cam_hand, hand_frame(kp[0], kp[5], kp[2]), atol=2e-3)
    T_world_cam = np.eye(4)
    T_world_cam[:3, 3] = [1.0, 2.0, 3.0]
    np.testing.assert_allclose(
        res.pose.T_world_hand(T_world_cam)[:3, 3], kp[WRIST] + [1, 2, 3], atol=2e-3
    )
    assert 0.9 < res.pose.confidence <= 1.0
    assert res.timings_s["pose"] > 0


def test_lost_hand_gives_no_pose_and_stale_pose_expires(K640):
    view, hl = _scene(K640, (-0.08, 0.0, 0.5))
    tr, det = _tracker(stale_after_s=0.2)
    det.queue += [[hl], [], [hl]]
    assert tr.process(_frame(K640, 0.0, view.depth_m)).pose is not None
    assert tr.latest(0.1) is not None  # a 1 kHz loop between frames reuses the frame's pose
    assert tr.latest(0.21) is None  # stale (the camera stalled): the consumer holds still
    lost = tr.process(_frame(K640, 1 / 30, view.depth_m))
    assert lost.pose is None and lost.status == "no_hand"
    assert tr.latest(1 / 30) is None  # lost: hold still at once
    assert tr.process(_frame(K640, 2 / 30, view.depth_m)).pose is not None


def test_reacquired_hand_starts_a_new_track_without_sliding(K640):
    view_a, hl_a = _scene(K640, (-0.08, 0.0, 0.5))
    view_b, hl_b = _scene(K640, (0.05, 0.05, 0.55))
    tr, det = _tracker(stale_after_s=0.2)
    det.queue += [[hl_a], [hl_a], [hl_b]]
    p0 = tr.process(_frame(K640, 0.0, view_a.depth_m)).pose
    tr.process(_frame(K640, 1 / 30, view_a.depth_m))
    p1 = tr.process(_frame(K640, 1.0, view_b.depth_m)).pose  # after a 1 s gap
    assert p1.track_id != p0.track_id
    # A fresh filter: exactly the new measurement, no interpolation from the old place.
    np.testing.assert_allclose(p1.T_cam_hand, p1.T_cam_hand_raw)


def test_a_jump_is_rejected_then_reacquired_as_a_new_track(K640):
    view_a, hl_a = _scene(K640, (-0.25, 0.0, 0.5))
    view_b, hl_b = _scene(K640, (0.05, 0.0, 0.5))  # 30 cm in one frame: 9 m/s
    tr, det = _tracker(
        max_speed_m_s=2.0, reacquire_after_frames=3
    )  # 9, 4.5, 3 m/s over 1, 2, 3 frames
    det.queue += [[hl_a], [hl_b], [hl_b], [hl_b]]
    first = tr.process(_frame(K640, 0.0, view_a.depth_m)).pose
    r1 = tr.process(_frame(K640, 1 / 30, view_b.depth_m))
    r2 = tr.process(_frame(K640, 2 / 30, view_b.depth_m))
    assert r1.pose is None and r1.status == "outlier" and r2.status == "outlier"
    assert tr.latest(2 / 30) is None  # no pose while the jump is unconfirmed
    r3 = tr.process(_frame(K640, 3 / 30, view_b.depth_m))
    assert r3.status == "ok" and r3.pose.track_id != first.track_id


def test_filtered_motion_is_smooth_and_follows(K640):
    rng = np.random.default_rng(0)
    tr, det = _tracker()
    base = palm_facing_pose((-0.08, 0.0, 0.5))
    view = render_hand_depth(base, K640)
    raw_p, out_p = [], []
    for k in range(60):
        hl = synthetic_landmarks(view, pixel_noise_px=1.5, T_cam_model=base, rng=rng)
        det.queue.append([hl])
        pose = tr.process(_frame(K640, k / 30, view.depth_m)).pose
        raw_p.append(pose.T_cam_hand_raw[:3, 3])
        out_p.append(pose.T_cam_hand[:3, 3])
    raw_p, out_p = np.array(raw_p[20:]), np.array(out_p[20:])
    assert out_p.std(axis=0).max() < 0.5 * raw_p.std(axis=0).max()


@pytest.mark.parametrize(("want", "expect"), [("left", "left"), ("right", "right")])
def test_selects_the_configured_hand(K640, want, expect):
    view_r, hl_r = _scene(K640, (0.02, 0.0, 0.5), handedness="right")
    view_l, hl_l = _scene(K640, (-0.20, 0.0, 0.5), handedness="left")
    depth = np.minimum(view_r.depth_m, view_l.depth_m)
    tr, det = _tracker(hand=want)
    det.queue.append([hl_r, hl_l])
    res = tr.process(_frame(K640, 0.0, depth))
    assert res.pose.handedness == expect and len(res.hands) == 2
    det.queue.append([hl_r] if want == "left" else [hl_l])
    assert tr.process(_frame(K640, 1 / 30, depth)).status == "wrong_hand"


def test_any_hand_stays_with_the_followed_hand(K640):
    view_r, hl_r = _scene(K640, (0.02, 0.0, 0.5), handedness="right")
    view_l, hl_l = _scene(K640, (-0.20, 0.0, 0.5), handedness="left")
    depth = np.minimum(view_r.depth_m, view_l.depth_m)
    tr, det = _tracker(hand="any", landmarks={"max_num_hands": 2})
    det.queue += [[hl_r], [replace(hl_l, score=0.99), hl_r]]
    assert tr.process(_frame(K640, 0.0, depth)).pose.handedness == "right"
    assert tr.process(_frame(K640, 1 / 30, depth)).pose.handedness == "right"


def test_a_one_frame_handedness_flip_keeps_the_track(K640):
    view, hl = _scene(K640, (-0.08, 0.0, 0.5))
    tr, det = _tracker(hand="right")
    det.queue += [[hl], [replace(hl, handedness="left")], [hl]]
    p0 = tr.process(_frame(K640, 0.0, view.depth_m)).pose
    flipped = tr.process(_frame(K640, 1 / 30, view.depth_m))
    assert flipped.pose is not None and flipped.pose.handedness == "right"
    assert flipped.pose.track_id == p0.track_id


def test_degenerate_frame_gives_no_pose(K640):
    # Hand pointing at the camera: the thumb-index bisector along the depth direction.
    T = palm_facing_pose((0.0, 0.0, 0.6))
    kp = model_keypoints("right")
    b = T[:3, :3] @ (
        (kp[5] - kp[0]) / np.linalg.norm(kp[5] - kp[0])
        + (kp[2] - kp[0]) / np.linalg.norm(kp[2] - kp[0])
    )
    axis = np.cross(b, [0.0, 0.0, -1.0])
    T[:3, :3] = rotvec_to_matrix(axis / np.linalg.norm(axis) * math.pi / 2) @ T[:3, :3]
    view = render_hand_depth(T, K640)
    hl = synthetic_landmarks(view, T_cam_model=T)
    tr, det = _tracker()
    det.queue.append([hl])
    res = tr.process(_frame(K640, 0.0, view.depth_m))
    assert res.pose is None and res.status == "degenerate"


def test_rgb_only_pnp_recovers_the_pose_approximately(K640):
    T = palm_facing_pose((-0.08, 0.02, 0.5), yaw_rad=0.3)
    T[:3, :3] = rotvec_to_matrix([0.0, 0.4, 0.0]) @ T[:3, :3]
    view = render_hand_depth(T, K640)
    hl = synthetic_landmarks(view, T_cam_model=T, pixel_noise_px=0.5)
    tr, det = _tracker(mode="auto")
    det.queue.append([hl])
    res = tr.process(_frame(K640, 0.0, None))  # no depth: auto falls back to PnP
    assert res.status == "ok" and res.pose.source == "rgb_pnp"
    kp = view.keypoints_cam
    assert np.linalg.norm(res.pose.position_cam - kp[WRIST]) < 0.01
    truth = hand_frame(kp[0], kp[5], kp[2])
    R_err = res.pose.T_cam_hand_raw[:3, :3].T @ truth[:3, :3]
    assert math.degrees(math.acos(np.clip((np.trace(R_err) - 1) / 2, -1, 1))) < 3.0


def test_rgbd_mode_without_depth_gives_no_pose(K640):
    _view, hl = _scene(K640, (-0.08, 0.0, 0.5))
    tr, det = _tracker(mode="rgbd")
    det.queue.append([hl])
    assert tr.process(_frame(K640, 0.0, None)).pose is None


def test_filter_can_be_disabled_and_grip_follows_the_pinch(K640):
    view, hl = _scene(K640, (-0.08, 0.0, 0.5))
    tr, det = _tracker(filter=FilterConfig(enabled=False))
    det.queue.append([hl])
    pose = tr.process(_frame(K640, 0.0, view.depth_m)).pose
    np.testing.assert_array_equal(pose.T_cam_hand, pose.T_cam_hand_raw)
    thumb_index = np.linalg.norm(view.keypoints_cam[4] - view.keypoints_cam[8])
    assert thumb_index > 0.07 and pose.grip < 0.3 and not pose.grip_closed


def test_close_releases_the_detector():
    det = ScriptedDetector()
    with HandTracker(detector=det):
        pass
    assert det.closed
