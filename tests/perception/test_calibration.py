import math

import cv2
import numpy as np
import pytest
import yaml

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import (
    make_transform,
    rotvec_to_matrix,
    transform_inverse,
    transform_points,
)
from unsnap.perception.calibration import (
    CalibrationError,
    CameraCalibration,
    InconsistentCorrespondencesError,
    board_view_T_world_cam,
    calibrate_from_board,
    calibrate_from_correspondences,
    load_calibration,
    save_calibration,
)
from unsnap.perception.charuco import CharucoBoardConfig, detect_board, render_board
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.rigid_fit import fit_rigid_transform

T_WORLD_CAM = make_transform(rotvec_to_matrix([2.2, -0.4, 0.3]), [0.9, -0.3, 1.1])


def _rot_err_deg(Ra, Rb):
    return math.degrees(math.acos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1)))


def test_recovers_a_known_transform_from_noisy_correspondences():
    rng = np.random.default_rng(0)
    world = rng.uniform([-0.4, -0.4, 0.0], [0.4, 0.4, 0.5], size=(40, 3))
    cam = transform_points(transform_inverse(T_WORLD_CAM), world) + rng.normal(0, 0.002, (40, 3))
    calib = calibrate_from_correspondences(world, cam)
    assert np.linalg.norm(calib.T_world_cam[:3, 3] - T_WORLD_CAM[:3, 3]) < 0.003
    assert _rot_err_deg(calib.T_world_cam[:3, :3], T_WORLD_CAM[:3, :3]) < 0.5
    # The residual reports the noise: rms of 3D Gaussian noise with 2 mm per axis ~ 3.5 mm.
    assert 0.0025 < calib.residual_rms_m < 0.0045 and calib.residual_max_m >= calib.residual_rms_m
    assert calib.method == "correspondences" and calib.observations == 40


def _noisy_pair(n=12, noise=0.001, seed=0):
    rng = np.random.default_rng(seed)
    world = rng.uniform([-0.4, -0.4, 0.0], [0.4, 0.4, 0.5], size=(n, 3))
    cam = transform_points(transform_inverse(T_WORLD_CAM), world) + rng.normal(0, noise, (n, 3))
    return world, cam


def test_a_fit_within_the_allowed_rms_passes():
    world, cam = _noisy_pair()
    calib = calibrate_from_correspondences(world, cam, max_rms_m=0.010)
    assert calib.residual_rms_m < 0.010


def test_one_wrong_point_is_refused_and_named_first():
    world, cam = _noisy_pair()
    cam[4, 2] = -cam[4, 2]  # one z flipped
    labels = [f"line {i + 2}" for i in range(len(world))]
    with pytest.raises(InconsistentCorrespondencesError, match=r"worst: line 6 \(") as e:
        calibrate_from_correspondences(world, cam, max_rms_m=0.010, labels=labels)
    assert "above the allowed 10 mm" in str(e.value) and "scale" not in str(e.value)
    assert isinstance(e.value, CalibrationError)


def test_mixed_units_are_named_as_a_scale():
    world, cam = _noisy_pair()
    with pytest.raises(InconsistentCorrespondencesError, match="10x the camera points in scale"):
        calibrate_from_correspondences(world * 10, cam, max_rms_m=0.010)
    with pytest.raises(InconsistentCorrespondencesError, match="worst: point "):
        calibrate_from_correspondences(world * 10, cam, max_rms_m=0.010)


def test_exact_correspondences_fit_exactly_and_scale_is_recovered():
    rng = np.random.default_rng(1)
    b = rng.normal(size=(6, 3))
    a = 1.7 * b @ T_WORLD_CAM[:3, :3].T + T_WORLD_CAM[:3, 3]
    rigid = fit_rigid_transform(transform_points(T_WORLD_CAM, b), b)
    np.testing.assert_allclose(rigid.T_a_b, T_WORLD_CAM, atol=1e-12)
    assert rigid.rms_m < 1e-12
    sim = fit_rigid_transform(a, b, with_scale=True)
    assert sim.scale == pytest.approx(1.7) and sim.rms_m < 1e-12
    np.testing.assert_allclose(sim.T_a_b[:3, :3], T_WORLD_CAM[:3, :3], atol=1e-12)


def test_a_reflection_is_never_returned():
    b = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
    fit = fit_rigid_transform(b * [1, 1, -1], b)  # the best fit would be a mirror
    assert np.linalg.det(fit.T_a_b[:3, :3]) == pytest.approx(1.0)
    assert fit.rms_m > 0.1


@pytest.mark.parametrize(
    ("a", "b", "match"),
    [
        (np.zeros((2, 3)), np.zeros((2, 3)), "at least 3"),
        (np.zeros((4, 3)), np.zeros((5, 3)), "same shape"),
        (np.c_[np.arange(5.0), np.zeros(5), np.zeros(5)],) * 2 + ("collinear",),
        (np.full((4, 3), np.nan), np.zeros((4, 3)), "finite"),
    ],
)
def test_bad_correspondences_are_refused(a, b, match):
    with pytest.raises(CalibrationError, match=match):
        fit_rigid_transform(a, b)


def _board_image(board, K, T_cam_board, pixels_per_square=120):
    """An exact synthetic view of the printed board: warp its generated image by the
    homography of the plane z = 0 of the board frame."""
    img = render_board(board, pixels_per_square=pixels_per_square)
    ppm = pixels_per_square / board.square_length_m
    S = np.diag([1 / ppm, 1 / ppm, 1.0])  # board image pixel -> board metres (x, y, 1)
    H = K.K @ np.column_stack([T_cam_board[:3, 0], T_cam_board[:3, 1], T_cam_board[:3, 3]]) @ S
    return cv2.warpPerspective(img, H, (K.width, K.height), flags=cv2.INTER_AREA, borderValue=200)


def test_board_pose_from_a_synthetic_charuco_image():
    board = CharucoBoardConfig()
    K = CameraIntrinsics(width=640, height=480, fx=610, fy=610, cx=319.5, cy=239.5)
    T_cam_board = make_transform(rotvec_to_matrix([0.35, -0.25, 0.1]), [-0.13, -0.08, 0.55])
    obs = detect_board(_board_image(board, K, T_cam_board), K, board)
    assert obs is not None and len(obs.corner_ids) >= 20
    assert obs.reprojection_rms_px < 0.6
    assert np.linalg.norm(obs.T_cam_board[:3, 3] - T_cam_board[:3, 3]) < 0.002
    assert _rot_err_deg(obs.T_cam_board[:3, :3], T_cam_board[:3, :3]) < 0.5


def _look_at(position, target):
    """T_world_cam of a camera at `position` looking at `target`, image up = world up."""
    p, t = np.asarray(position, float), np.asarray(target, float)
    z = (t - p) / np.linalg.norm(t - p)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    return make_transform(np.column_stack([x, np.cross(z, x), z]), p)


def test_T_world_cam_from_board_views():
    board = CharucoBoardConfig()
    K = CameraIntrinsics(width=640, height=480, fx=610, fy=610, cx=319.5, cy=239.5)
    # Board face up on the table at a known place; the camera above, looking down at it.
    T_world_board = make_transform(np.diag([1.0, -1.0, -1.0]), [0.2, 0.1, 0.0])
    T_world_cam = _look_at([0.30, -0.25, 0.55], target=[0.34, 0.0, 0.0])
    T_cam_board = transform_inverse(T_world_cam) @ T_world_board
    obs = detect_board(_board_image(board, K, T_cam_board), K, board)
    calib = calibrate_from_board([obs], T_world_board)
    assert np.linalg.norm(calib.T_world_cam[:3, 3] - T_world_cam[:3, 3]) < 0.003
    assert _rot_err_deg(calib.T_world_cam[:3, :3], T_world_cam[:3, :3]) < 0.5
    np.testing.assert_allclose(
        board_view_T_world_cam(obs, T_world_board), calib.T_world_cam, atol=1e-6
    )
    assert calib.method == "charuco" and calib.reprojection_rms_px < 0.6


def test_no_board_in_view():
    board = CharucoBoardConfig()
    K = CameraIntrinsics(width=640, height=480, fx=610, fy=610, cx=319.5, cy=239.5)
    assert detect_board(np.full((480, 640, 3), 90, np.uint8), K, board) is None
    with pytest.raises(CalibrationError, match="not detected"):
        calibrate_from_board([], np.eye(4))


def test_board_config_is_validated():
    from pydantic import ValidationError

    with pytest.raises(ValidationError, match="smaller than square_length_m"):
        CharucoBoardConfig(square_length_m=0.03, marker_length_m=0.03)
    with pytest.raises(ValidationError, match="has 50"):
        CharucoBoardConfig(squares_x=12, squares_y=10, dictionary="DICT_4X4_50")


def test_calibration_file_round_trip(tmp_path):
    calib = CameraCalibration(
        T_world_cam=T_WORLD_CAM,
        method="charuco",
        residual_rms_m=0.0011,
        residual_max_m=0.0023,
        reprojection_rms_px=0.31,
        observations=12,
        camera="femto",
        created="2025-01-01T00:00:00+00:00",
    )
    path = tmp_path / "calib.yaml"
    save_calibration(path, calib)
    back = load_calibration(path)
    np.testing.assert_allclose(back.T_world_cam, calib.T_world_cam, atol=1e-12)
    assert (back.method, back.observations, back.camera, back.reprojection_rms_px) == (
        "charuco",
        12,
        "femto",
        0.31,
    )


def _write(tmp_path, data):
    p = tmp_path / "calib.yaml"
    p.write_text(yaml.safe_dump(data))
    return p


GOOD = {
    "format": "unsnap-camera-calibration",
    "version": 1,
    "T_world_cam": {"position_m": [0.5, 0.0, 1.0], "quaternion_wxyz": [0.0, 1.0, 0.0, 0.0]},
}


@pytest.mark.parametrize(
    ("patch", "field", "text"),
    [
        (
            {"T_world_cam": {"position_m": [0, 0, 1], "quaternion_wxyz": [1, 1, 0, 0]}},
            "T_world_cam.quaternion_wxyz",
            "[0.999, 1.001]",
        ),
        (
            {"T_world_cam": {"position_m": [500, 0, 1000], "quaternion_wxyz": [1, 0, 0, 0]}},
            "T_world_cam.position_m",
            "metres",
        ),
        (
            {"T_world_cam": {"position_m": [0, 0], "quaternion_wxyz": [1, 0, 0, 0]}},
            "T_world_cam.position_m",
            "at least 3",
        ),
        ({"format": "something-else"}, "format", "unsnap-camera-calibration"),
        ({"colour": "red"}, "colour", "Extra inputs"),
        ({"residual_rms_m": -1.0}, "residual_rms_m", "greater than or equal to 0"),
    ],
)
def test_invalid_calibration_files_name_file_field_and_range(tmp_path, patch, field, text):
    path = _write(tmp_path, {**GOOD, **patch})
    with pytest.raises(ConfigError) as e:
        load_calibration(path)
    assert e.value.source == str(path) and e.value.field == field
    assert text in str(e.value)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="file not found"):
        load_calibration(tmp_path / "nope.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("T_world_cam: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_calibration(p)
