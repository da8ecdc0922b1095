"""`unsnap teleop --camera DIR` on recordings that never give a hand pose (depth all zero,
depth that makes the hand implausibly large, no hand at all): the report counts pose and
no-pose frames with the reasons, and the command exits 2 with a message naming the camera
and the reason, never a traceback. A good recording reports its pose frames and ends as
the session's failure (the recording is shorter than a disassembly), not as a no-pose one.

The recordings are built here: Debian's opencv-doc hand photo (as in test_camera_operator)
with a synthetic depth map, or with a broken one."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from tests.opencv_doc import opencv_doc_image
from unsnap.perception.frame import CameraFrame
from unsnap.perception.hand_tracker import STATUS_TEXT
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.sources.recorded import RecordingWriter
from unsnap.perception.synthetic_hand import photo_depth, zoom_out
from unsnap.teleop.teleop_cli import EXIT_FAILED, EXIT_USAGE, teleop, tracking_summary

K = CameraIntrinsics(width=640, height=480, fx=1400.0, fy=1400.0, cx=319.5, cy=239.5)
FRAMES = 12
FPS = 30.0
HAND_DEPTH_M = 0.6  # at this depth the photo's hand has an adult's size through this lens


def _photo() -> np.ndarray:
    bgr = cv2.imread(str(opencv_doc_image("handDst.jpg")))
    return zoom_out(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), 0.75)


def _write(folder: Path, color: np.ndarray, depth_of: object) -> Path:
    with RecordingWriter(folder, K) as w:
        for k in range(FRAMES):
            depth = depth_of(k)  # type: ignore[operator]
            w.write(CameraFrame(timestamp_s=k / FPS, color=color, depth_m=depth, intrinsics=K))
    return folder


@pytest.fixture(scope="module")
def folders(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("no_pose")
    rgb = _photo()
    grey = np.full((K.height, K.width, 3), 128, np.uint8)

    def good(k: int) -> np.ndarray:
        return photo_depth(
            rgb, hand_depth_m=HAND_DEPTH_M, tilt_m_per_px=0.0, rng=np.random.default_rng(k)
        )

    def zero(k: int) -> np.ndarray:
        return np.zeros((K.height, K.width), np.float32)

    def nan(k: int) -> np.ndarray:  # the writer stores NaN as 0: the same hole on disk
        return np.full((K.height, K.width), np.nan, np.float32)

    def wall(k: int) -> np.ndarray:
        return np.full((K.height, K.width), 1.0, np.float32)

    def far(k: int) -> np.ndarray:  # a plane at 2.5 m: the hand would be four times too big
        return np.full((K.height, K.width), 2.5, np.float32)

    return {
        "good": _write(root / "good", rgb, good),
        "zero": _write(root / "zero", rgb, zero),
        "nan": _write(root / "nan", rgb, nan),
        "far": _write(root / "far", rgb, far),
        "empty": _write(root / "empty", grey, wall),
    }


@pytest.fixture(scope="module")
def cli() -> typer.Typer:
    app = typer.Typer()
    app.command("teleop")(teleop)
    app.command("other")(lambda: None)  # two commands: `teleop` stays a sub-command
    return app


def _run(cli: typer.Typer, folder: Path) -> tuple[int, str]:
    r = CliRunner().invoke(cli, ["teleop", "--camera", str(folder), "--headless", "--timeout", "5"])
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    assert "Traceback" not in r.output
    return r.exit_code, r.output


@pytest.mark.slow
@pytest.mark.parametrize(
    ("kind", "status"),
    [("zero", "no_depth"), ("nan", "no_depth"), ("far", "implausible_scale"), ("empty", "no_hand")],
)
def test_a_recording_without_a_single_hand_pose_exits_2_and_counts_why(cli, folders, kind, status):
    code, out = _run(cli, folders[kind])
    assert code == EXIT_USAGE, out
    reason = STATUS_TEXT[status]
    # The report line and the error both count the frames and name the reason.
    assert f"hand: {FRAMES} frames: 0 gave a hand pose; no pose: {FRAMES} {reason}" in out
    assert (
        f"error: camera {str(folders[kind])!r}: none of its {FRAMES} frames gave a hand pose: "
        f"{FRAMES} {reason}; the arms never moved"
    ) in out


@pytest.mark.slow
def test_a_good_recording_reports_its_pose_frames_and_is_no_usage_error(cli, folders):
    code, out = _run(cli, folders["good"])
    # 0.4 s of a hand cannot take the cover off: the session ends with the recording.
    assert code == EXIT_FAILED, out
    assert "end of the recording" in out and "error:" not in out
    line = next(s for s in out.splitlines() if s.startswith("hand: "))
    poses = int(line.split(": ")[2].split()[0])
    assert poses >= FRAMES // 2, line  # the first frames may be spent acquiring the hand


@pytest.mark.slow
def test_teleop_records_the_session_as_an_episode(cli, folders, tmp_path):
    from unsnap.teleop.recorder import load_episode

    out = tmp_path / "ep"
    r = CliRunner().invoke(
        cli,
        ["teleop", "--camera", str(folders["good"]), "--headless", "--timeout", "5"]
        + ["--record", str(out)],
    )
    assert r.exit_code == EXIT_FAILED, r.output  # the recording ends before the cover is off
    assert f"episode written to {out.with_suffix('.npz')}" in r.output
    ep = load_episode(out)
    assert ep.meta["complete"] and ep.meta["failure"] == "operator_lost"
    assert ep.n > 10 and ep.series["obs/left/q"].shape == (ep.n, 7)
    hand = ep.series["obs/hand/T_world_target"]
    assert np.isfinite(hand[:, 0, 0]).any()  # the camera's hand poses are in it
    assert "truth/front_cover/pose" in ep.series  # the simulated cell's ground truth


def test_the_summary_counts_each_reason_most_frequent_first_and_leaves_out_none():
    s = tracking_summary(10, {"ok": 5, "outlier": 1, "no_depth": 3, "no_hand": 0})
    assert s == (
        f"10 frames: 5 gave a hand pose; no pose: 3 {STATUS_TEXT['no_depth']}, "
        f"1 {STATUS_TEXT['outlier']}"
    )
    assert tracking_summary(4, {"ok": 4}) == "4 frames: 4 gave a hand pose"
    assert tracking_summary(0, {}) == "0 frames: 0 gave a hand pose"
