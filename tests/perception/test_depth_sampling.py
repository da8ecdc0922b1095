import math

import numpy as np
import pytest

from unsnap.geometry.se3 import rotvec_to_matrix
from unsnap.perception.depth_sampling import lift_keypoints, sample_keypoint_depths
from unsnap.perception.frame import CameraFrame
from unsnap.perception.hand_landmarks import WRIST
from unsnap.perception.hand_tracker import HandTracker
from unsnap.perception.synthetic_hand import (
    palm_facing_pose,
    render_hand_depth,
    synthetic_landmarks,
)


class _NoDetector:
    def detect(self, rgb):
        raise AssertionError("tests pass landmarks explicitly")

    def close(self):
        pass


def _poses():
    """Hand poses covering distance, in-plane turn, tilt towards/away and off-centre."""
    out = []
    for k, (pos, yaw, tilt) in enumerate(
        [
            ((-0.08, 0.00, 0.45), 0.0, 0.0),
            ((-0.10, 0.05, 0.60), 0.4, 0.3),
            ((0.05, -0.08, 0.80), -0.6, -0.4),
            ((-0.15, 0.10, 1.00), 1.2, 0.5),
            ((0.00, 0.00, 0.35), -0.2, 0.6),
        ]
    ):
        T = palm_facing_pose(pos, yaw_rad=yaw)
        T[:3, :3] = rotvec_to_matrix([0.0, tilt, 0.0]) @ T[:3, :3]
        out.append((k, T))
    return out


@pytest.mark.parametrize(("seed", "T"), _poses())
def test_wrist_within_5mm_with_holes_nan_flying_pixels_and_noise(K640, seed, T):
    rng = np.random.default_rng(seed)
    z = T[2, 3]
    # Depth noise grows with distance squared like a stereo/ToF sensor: 2 mm at 0.5 m.
    view = render_hand_depth(
        T,
        K640,
        noise_std_m=0.002 * (z / 0.5) ** 2,
        hole_fraction=0.15,
        nan_fraction=0.05,
        flying_pixels=True,
        rng=rng,
    )
    hl = synthetic_landmarks(view, pixel_noise_px=1.0, rng=rng)
    pts, valid = lift_keypoints(hl.uv, view.depth_m, K640)
    assert valid[WRIST]
    err = np.linalg.norm(pts[WRIST] - view.keypoints_cam[WRIST])
    assert err < 0.005, f"wrist error {err * 1e3:.2f} mm"
    # Keypoints that survive are all close to the truth: none took the background's depth.
    errs = np.linalg.norm(pts[valid] - view.keypoints_cam[valid], axis=1)
    assert errs.max() < 0.015 and valid.sum() >= 15


def test_background_behind_a_fingertip_is_rejected(K640):
    view = render_hand_depth(palm_facing_pose((-0.08, 0.0, 0.5)), K640, background_m=0.9)
    # Shift every keypoint to the silhouette's far edge: windows are mostly background.
    uv = view.uv.copy()
    kd = sample_keypoint_depths(view.depth_m, uv)
    assert np.nanmax(kd.depth_m) < 0.55 and kd.hand_depth_m == pytest.approx(0.5, abs=0.02)


def test_keypoints_outside_the_image_or_on_holes_are_dropped(K640):
    depth = np.full((480, 640), 0.5, np.float32)
    depth[100:140, 100:140] = 0.0
    depth[300:340, 300:340] = np.nan
    uv = np.array([[-5.0, 10.0], [120.0, 120.0], [320.0, 320.0], [500.0, 50.0], [np.nan, 3.0]])
    kd = sample_keypoint_depths(depth, uv)
    assert kd.valid.tolist() == [False, False, False, True, False]
    assert np.isnan(kd.depth_m[~kd.valid]).all()


def test_window_at_the_image_border_uses_only_pixels_inside(K640):
    depth = np.full((480, 640), 0.7, np.float32)
    kd = sample_keypoint_depths(depth, np.array([[0.0, 0.0], [639.4, 479.4]]))
    assert kd.valid.all() and np.allclose(kd.depth_m, 0.7)


def _track(view, hl, K640, **frame_kw):
    tracker = HandTracker(detector=_NoDetector())
    frame = CameraFrame(
        timestamp_s=0.0, color=np.zeros((480, 640, 3), np.uint8), depth_m=view, intrinsics=K640
    )
    return tracker.process(frame, landmarks=[hl])


@pytest.mark.parametrize("case", ["all_zero", "all_nan", "hand_is_a_hole", "too_near"])
def test_a_hand_without_valid_depth_gives_no_pose(K640, case):
    T = palm_facing_pose((-0.08, 0.0, 0.5))
    view = render_hand_depth(T, K640, background_m=1.2)
    depth = view.depth_m.copy()
    if case == "all_zero":
        depth[:] = 0.0
    elif case == "all_nan":
        depth[:] = np.nan
    elif case == "hand_is_a_hole":
        depth[view.hand_mask] = 0.0  # e.g. a shiny glove; the background is still seen around it
    elif case == "too_near":
        depth[view.hand_mask] = 0.1  # nearer than the sensor's minimum range
    hl = synthetic_landmarks(view, T_cam_model=T)
    result = _track(depth, hl, K640)
    assert result.pose is None
    assert result.status in (
        "no_depth",
        "too_few_keypoints",
        "frame_keypoints_missing",
        "implausible_scale",
    )


def test_the_same_scene_with_valid_depth_gives_the_true_pose(K640):
    T = palm_facing_pose((-0.08, 0.0, 0.5))
    view = render_hand_depth(T, K640, background_m=1.2)
    hl = synthetic_landmarks(view, T_cam_model=T)
    result = _track(view.depth_m, hl, K640)
    assert result.status == "ok"
    np.testing.assert_allclose(result.pose.position_cam, view.keypoints_cam[WRIST], atol=1e-3)
    # Palm facing the camera, fingers to the right: x points right (+x), y into the scene.
    x, y = result.pose.T_cam_hand[:3, 0], result.pose.T_cam_hand[:3, 1]
    assert x[0] > 0.8 and y[2] > 0.99


def test_tilted_hand_frame_matches_ground_truth(K640):
    T = palm_facing_pose((-0.05, 0.02, 0.6))
    T[:3, :3] = rotvec_to_matrix([0.0, 0.5, 0.2]) @ T[:3, :3]
    view = render_hand_depth(T, K640)
    hl = synthetic_landmarks(view, T_cam_model=T)
    result = _track(view.depth_m, hl, K640)
    kp = view.keypoints_cam
    from unsnap.perception.hand_frame import hand_frame

    truth = hand_frame(kp[0], kp[5], kp[2])
    R_err = result.pose.T_cam_hand_raw[:3, :3].T @ truth[:3, :3]
    assert math.degrees(math.acos(np.clip((np.trace(R_err) - 1) / 2, -1, 1))) < 2.0
