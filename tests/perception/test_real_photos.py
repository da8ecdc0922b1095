"""The whole pipeline (MediaPipe, depth, hand frame, filter) on real photographs of a hand
(Debian's opencv-doc: handSrc.jpg, handDst.jpg, 640x480, a left hand palm towards the
camera, fingers to the right), each paired with a synthetic aligned depth map."""

import cv2
import numpy as np
import pytest

from unsnap.perception.config import HandTrackerConfig
from unsnap.perception.frame import CameraFrame
from unsnap.perception.hand_landmarks import WRIST
from unsnap.perception.hand_tracker import HandTracker
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.synthetic_hand import photo_depth, zoom_out

# The photos fill the frame (wrist to index base ~270 px): a 26 deg lens at 0.45 m gives the
# hand an adult's size, so the tracker's hand-size check holds.
K_PHOTO = CameraIntrinsics(width=640, height=480, fx=1400.0, fy=1400.0, cx=319.5, cy=239.5)
HAND_DEPTH_M = 0.45
TILT_M_PER_PX = 1e-4  # the hand plane recedes 6.4 cm across the image


def _rgb(path):
    return cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)


def _plane_depth(u, hand_depth_m=HAND_DEPTH_M):
    return hand_depth_m + TILT_M_PER_PX * (u - 320.0)


def _synthetic_depth(rgb, rng, hand_depth_m=HAND_DEPTH_M):
    """Hand on a tilted plane, desk behind it at 1 m, 2 mm noise, holes, NaN, flying pixels."""
    return photo_depth(rgb, hand_depth_m=hand_depth_m, tilt_m_per_px=TILT_M_PER_PX, rng=rng)


def _track(rgb, depth, frames=3, **cfg):
    with HandTracker(HandTrackerConfig(**cfg)) as tracker:
        results = [
            tracker.process(
                CameraFrame(timestamp_s=k / 30, color=rgb, depth_m=depth, intrinsics=K_PHOTO)
            )
            for k in range(frames)
        ]
    return results


@pytest.mark.parametrize(("name", "scale"), [("handSrc.jpg", 0.8), ("handDst.jpg", 1.0)])
def test_pipeline_on_a_real_photo_with_synthetic_depth(opencv_doc, name, scale):
    rgb = _rgb(opencv_doc(name))
    if scale != 1.0:
        rgb = zoom_out(rgb, scale)  # handSrc's wrist is on the image's edge
    hand_depth = HAND_DEPTH_M / scale
    depth = _synthetic_depth(rgb, np.random.default_rng(7), hand_depth)
    results = _track(rgb, depth)
    assert [r.status for r in results] == ["ok"] * 3
    res = results[-1]
    pose = res.pose
    assert pose.handedness == "left" and pose.source == "rgbd"
    wrist_uv = res.hands[0].landmarks.uv[WRIST]
    truth = K_PHOTO.deproject(wrist_uv, _plane_depth(wrist_uv[0], hand_depth))
    assert np.linalg.norm(pose.T_cam_hand_raw[:3, 3] - truth) < 0.005
    # Fingers point right in the image: the thumb-index bisector has +x; y is the depth axis.
    x, y = pose.T_cam_hand[:3, 0], pose.T_cam_hand[:3, 1]
    assert x[0] > 0.5 and y[2] > 0.9
    assert pose.valid.sum() >= 15 and pose.confidence > 0.5
    assert res.timings_s["landmarks"] > 0


def test_a_wrist_leaving_the_image_gives_no_pose_not_a_guess(opencv_doc):
    rgb = _rgb(opencv_doc("handSrc.jpg"))  # the wrist lies on the left edge
    results = _track(rgb, _synthetic_depth(rgb, np.random.default_rng(7)), frames=4)
    outside = [r for r in results if not K_PHOTO.contains(r.hands[0].landmarks.uv[[WRIST]])[0]]
    assert outside, "MediaPipe's tracking puts this wrist outside the image"
    assert all(r.pose is None and r.status == "frame_keypoints_missing" for r in outside)


def test_handedness_and_geometry_for_a_mirrored_camera(opencv_doc):
    rgb = _rgb(opencv_doc("handDst.jpg"))
    depth = _synthetic_depth(rgb, np.random.default_rng(8))
    # First frames only: MediaPipe's detection is mirror-symmetric to a few pixels, its tracking
    # of later frames drifts differently.
    plain = _track(rgb, depth, frames=1)[-1]
    mirrored_rgb = np.ascontiguousarray(rgb[:, ::-1])
    mirrored_depth = np.ascontiguousarray(depth[:, ::-1])
    # The same scene seen through a mirroring (selfie) camera, declared as such.
    declared = _track(mirrored_rgb, mirrored_depth, frames=1, mirrored=True)[-1]
    assert declared.pose.handedness == "left"
    np.testing.assert_allclose(
        declared.hands[0].landmarks.uv[WRIST], plain.hands[0].landmarks.uv[WRIST], atol=8.0
    )
    np.testing.assert_allclose(declared.pose.position_cam, plain.pose.position_cam, atol=0.005)
    # A mirror image of a left hand, taken as a plain image, is a right hand.
    undeclared = _track(mirrored_rgb, mirrored_depth, frames=2, mirrored=False)[-1]
    assert undeclared.pose.handedness == "right"


def _no_hand_images(opencv_doc):
    rng = np.random.default_rng(0)
    building = cv2.resize(_rgb(opencv_doc("building.jpg")), (640, 480))
    return {
        "building": building,
        "grey": np.full((480, 640, 3), 128, np.uint8),
        "noise": rng.integers(0, 256, (480, 640, 3), dtype=np.uint8),
    }


def test_reports_no_hand_on_images_without_one(opencv_doc):
    depth = np.full((480, 640), 1.0, np.float32)
    for name, rgb in _no_hand_images(opencv_doc).items():
        results = _track(rgb, depth, frames=2)
        assert all(r.status == "no_hand" and r.pose is None for r in results), name


def test_rgb_only_pnp_mode_on_a_real_photo(opencv_doc):
    rgb = _rgb(opencv_doc("handDst.jpg"))
    rgbd = _track(rgb, _synthetic_depth(rgb, np.random.default_rng(7)), frames=1)[-1].pose
    rgb_only = _track(rgb, None, frames=1)[-1].pose  # mode "auto" without depth: PnP
    assert rgb_only.source == "rgb_pnp" and rgb_only.handedness == "left"
    # The photo's lens was chosen so the hand has MediaPipe's average size at its depth, so the
    # metric PnP distance agrees with the depth map's; in general it scales with hand size.
    assert np.linalg.norm(rgb_only.T_cam_hand_raw[:3, 3] - rgbd.T_cam_hand_raw[:3, 3]) < 0.02
    # Across the image the hand's x axis agrees; out of the image plane it does not, since the
    # synthetic depth is a flat plane and MediaPipe's 3D hand is not.
    a, b = rgbd.T_cam_hand_raw[:2, 0], rgb_only.T_cam_hand_raw[:2, 0]
    assert np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))) < 10.0
