"""Smoke tests of `record-camera` and `calibrate` (as mounted from unsnap.perception.cli:app)."""

import csv

import cv2
import numpy as np
import pytest
from typer.testing import CliRunner

from unsnap.geometry.se3 import (
    make_transform,
    rotvec_to_matrix,
    transform_inverse,
    transform_points,
)
from unsnap.perception.calibration import load_calibration
from unsnap.perception.charuco import CharucoBoardConfig, render_board
from unsnap.perception.cli import app
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.sources.recorded import RecordedCamera, RecordingWriter

runner = CliRunner()
K = CameraIntrinsics(width=640, height=480, fx=610, fy=610, cx=319.5, cy=239.5)


@pytest.mark.parametrize(
    "args",
    [
        ["--help"],
        ["record-camera", "--help"],
        ["calibrate", "--help"],
        ["calibrate", "points", "--help"],
        ["calibrate", "charuco", "--help"],
        ["calibrate", "board-image", "--help"],
    ],
)
def test_help_has_an_example(args):
    result = runner.invoke(app, args)
    assert result.exit_code == 0
    if args != ["--help"] and args != ["calibrate", "--help"]:
        assert "Example: unsnap" in result.output


def _recording(path, n=3):
    rng = np.random.default_rng(0)
    small = CameraIntrinsics(width=32, height=24, fx=30, fy=30, cx=15.5, cy=11.5)
    with RecordingWriter(path, small) as w:
        for i in range(n):
            depth = rng.integers(1, 3000, (24, 32)).astype(np.float32) * np.float32(0.001)
            w.write(
                CameraFrame(
                    timestamp_s=i * 0.1,
                    color=rng.integers(0, 256, (24, 32, 3), dtype=np.uint8),
                    depth_m=depth,
                    intrinsics=small,
                )
            )


def test_record_camera_copies_a_source(tmp_path):
    _recording(tmp_path / "src")
    out = tmp_path / "copy"
    result = runner.invoke(
        app,
        [
            "record-camera",
            "--source",
            f"recorded:{tmp_path / 'src'}",
            "--out",
            str(out),
            "--frames",
            "2",
        ],
    )
    assert result.exit_code == 0, result.output
    assert "recorded 2 frames" in result.output
    with RecordedCamera(tmp_path / "src") as a, RecordedCamera(out) as b:
        for fa, fb in zip(a.frames(2), b.frames(), strict=True):
            np.testing.assert_array_equal(fa.color, fb.color)
            np.testing.assert_array_equal(fa.depth_m, fb.depth_m)


def test_record_camera_reports_errors_without_a_traceback(tmp_path):
    result = runner.invoke(
        app, ["record-camera", "--source", "kinect", "--out", str(tmp_path / "x")]
    )
    assert result.exit_code == 2 and "unknown camera" in result.output


def test_calibrate_points(tmp_path):
    rng = np.random.default_rng(2)
    T = make_transform(rotvec_to_matrix([0.2, 2.8, -0.1]), [0.5, -0.2, 1.2])
    world = rng.uniform(-0.3, 0.3, (12, 3))
    cam = transform_points(transform_inverse(T), world) + rng.normal(0, 0.001, (12, 3))
    pts = tmp_path / "pts.csv"
    with open(pts, "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["x_world", "y_world", "z_world", "x_cam", "y_cam", "z_cam"])
        wr.writerows(np.c_[world, cam].tolist())
    out = tmp_path / "calib.yaml"
    result = runner.invoke(app, ["calibrate", "points", str(pts), "--out", str(out)])
    assert result.exit_code == 0, result.output
    assert "residual rms" in result.output
    np.testing.assert_allclose(load_calibration(out).T_world_cam, T, atol=0.005)


def test_calibrate_points_rejects_a_bad_csv(tmp_path):
    pts = tmp_path / "pts.csv"
    pts.write_text("a,b\n1,2\n")
    result = runner.invoke(
        app, ["calibrate", "points", str(pts), "--out", str(tmp_path / "c.yaml")]
    )
    assert result.exit_code == 2 and "missing columns" in result.output


def test_calibrate_charuco_from_a_recording_of_the_board(tmp_path):
    board = CharucoBoardConfig()
    T_world_board = make_transform(np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 0.0])
    T_cam_board = make_transform(rotvec_to_matrix([0.2, -0.15, 0.05]), [-0.14, -0.1, 0.55])
    img = render_board(board, pixels_per_square=120)
    ppm = 120 / board.square_length_m
    H = (
        K.K
        @ np.column_stack([T_cam_board[:3, 0], T_cam_board[:3, 1], T_cam_board[:3, 3]])
        @ np.diag([1 / ppm, 1 / ppm, 1.0])
    )
    gray = cv2.warpPerspective(img, H, (640, 480), flags=cv2.INTER_AREA, borderValue=200)
    with RecordingWriter(tmp_path / "rec", K, has_depth=False) as w:
        for i in range(3):
            w.write(
                CameraFrame(
                    timestamp_s=i / 30, color=np.dstack([gray] * 3), depth_m=None, intrinsics=K
                )
            )
    out = tmp_path / "calib.yaml"
    result = runner.invoke(
        app,
        [
            "calibrate",
            "charuco",
            "--source",
            f"recorded:{tmp_path / 'rec'}",
            "--frames",
            "3",
            "--board-pose",
            "0,0,0,0,1,0,0",
            "--out",
            str(out),
        ],
    )
    assert result.exit_code == 0, result.output
    calib = load_calibration(out)
    expected = T_world_board @ transform_inverse(T_cam_board)
    # The camera's position errs by the board's small rotation error times its 0.57 m range.
    assert np.linalg.norm(calib.T_world_cam[:3, 3] - expected[:3, 3]) < 0.01
    assert calib.observations == 3 and calib.method == "charuco"


def test_board_image(tmp_path):
    out = tmp_path / "board.png"
    result = runner.invoke(
        app, ["calibrate", "board-image", "--out", str(out), "--pixels-per-square", "50"]
    )
    assert result.exit_code == 0, result.output
    img = cv2.imread(str(out), cv2.IMREAD_GRAYSCALE)
    assert img.shape == (5 * 50 + 80, 7 * 50 + 80)
    bad = runner.invoke(
        app, ["calibrate", "board-image", "--out", str(out), "--marker-length", "0.05"]
    )
    assert bad.exit_code == 2 and "marker_length_m" in bad.output


def test_record_camera_from_a_simulated_scene(tmp_path):
    xml = tmp_path / "scene.xml"
    xml.write_text(
        '<mujoco><worldbody><geom type="plane" size="2 2 0.1"/>'
        '<camera name="top" pos="0 0 1" xyaxes="1 0 0 0 1 0" fovy="45"/></worldbody></mujoco>'
    )
    out = tmp_path / "rec"
    result = runner.invoke(
        app,
        [
            "record-camera",
            "--source",
            f"sim:{xml}:top",
            "--out",
            str(out),
            "--frames",
            "2",
            "--width",
            "80",
            "--height",
            "60",
        ],
    )
    assert result.exit_code == 0, result.output
    with RecordedCamera(out) as cam:
        frames = list(cam.frames())
    assert len(frames) == 2 and frames[0].intrinsics.width == 80
    assert np.allclose(frames[0].depth_m, 1.0)  # the floor, 1 m below, to the millimetre


def _points_csv(path, world, cam):
    with open(path, "w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["x_world", "y_world", "z_world", "x_cam", "y_cam", "z_cam"])
        wr.writerows(np.c_[world, cam].tolist())
    return path


def _consistent_points(n=12):
    rng = np.random.default_rng(2)
    T = make_transform(rotvec_to_matrix([0.2, 2.8, -0.1]), [0.5, -0.2, 1.2])
    world = rng.uniform(-0.3, 0.3, (n, 3))
    return world, transform_points(transform_inverse(T), world) + rng.normal(0, 0.001, (n, 3))


def _flat(text):
    return " ".join(text.split())


def test_calibrate_points_refuses_disagreeing_points_naming_the_worst(tmp_path):
    world, cam = _consistent_points()
    cam[3, 2] = -cam[3, 2]  # the fourth point (line 5) has its z flipped
    pts = _points_csv(tmp_path / "pts.csv", world, cam)
    out = tmp_path / "calib.yaml"
    result = runner.invoke(app, ["calibrate", "points", str(pts), "--out", str(out)])
    assert result.exit_code == 2, result.output
    flat = _flat(result.output)
    assert "pts.csv" in flat and "above the allowed 10 mm" in flat and "worst: line 5 (" in flat
    assert "--max-rms" in flat and "--force" in flat and "Nothing written" in flat
    assert not out.exists()


def test_calibrate_points_names_mixed_units(tmp_path):
    world, cam = _consistent_points()
    pts = _points_csv(tmp_path / "pts.csv", world * 10, cam)
    out = tmp_path / "calib.yaml"
    result = runner.invoke(app, ["calibrate", "points", str(pts), "--out", str(out)])
    assert result.exit_code == 2 and "10x the camera points in scale" in _flat(result.output)
    assert not out.exists()


def test_calibrate_points_max_rms_and_force(tmp_path):
    world, cam = _consistent_points()
    pts = _points_csv(tmp_path / "pts.csv", world, cam)
    out = tmp_path / "calib.yaml"
    tight = ["calibrate", "points", str(pts), "--out", str(out), "--max-rms", "0.5"]
    result = runner.invoke(app, tight)
    assert result.exit_code == 2 and "above the allowed 0.5 mm" in _flat(result.output)
    assert not out.exists()
    result = runner.invoke(app, [*tight, "--force"])
    assert result.exit_code == 0, result.output
    assert "written anyway (--force)" in _flat(result.output) and out.exists()
    result = runner.invoke(app, [*tight[:-1], "-1"])
    assert result.exit_code == 2 and "--max-rms" in result.output


def test_calibrate_points_out_and_input_problems_are_named(tmp_path):
    world, cam = _consistent_points()
    pts = _points_csv(tmp_path / "pts.csv", world, cam)
    blocker = tmp_path / "notes"
    blocker.write_text("a file")
    result = runner.invoke(app, ["calibrate", "points", str(pts), "--out", str(blocker / "c.yaml")])
    assert result.exit_code == 2 and "--out" in result.output
    assert "is a file, not a folder" in _flat(result.output)
    binary = tmp_path / "pts.bin"
    binary.write_bytes(bytes(range(256)))
    for bad in (binary, tmp_path):
        result = runner.invoke(
            app, ["calibrate", "points", str(bad), "--out", str(tmp_path / "c.yaml")]
        )
        assert result.exit_code == 2, result.output
        assert "cannot read it as a CSV text file" in _flat(result.output)


@pytest.mark.parametrize(
    "args",
    [
        ["record-camera", "--source", "realsense", "--out", "{blocker}/rec"],
        ["calibrate", "charuco", "--source", "realsense", "--out", "{blocker}/c.yaml"],
        ["calibrate", "board-image", "--out", "{blocker}/board.png"],
    ],
    ids=["record-camera", "charuco", "board-image"],
)
def test_out_under_a_file_is_refused_before_the_camera_opens(tmp_path, monkeypatch, args):
    def no_camera(*a, **k):
        raise AssertionError("the camera was opened: --out should have been refused")

    monkeypatch.setattr("unsnap.perception.sources.open_camera", no_camera)
    blocker = tmp_path / "notes"
    blocker.write_text("a file")
    result = runner.invoke(app, [a.format(blocker=blocker) for a in args])
    assert result.exit_code == 2, result.output
    flat = _flat(result.output)
    assert "--out" in flat and "'notes' is a file, not a folder" in flat.replace(
        str(tmp_path) + "/", ""
    )
