"""`CameraOperator` and `unsnap teleop` on a recorded camera sequence written by the
perception module's writer: a real hand photo (Debian's opencv-doc handDst.jpg) with a
synthetic aligned depth map, sliding across the image, then frames with no hand. The real
MediaPipe pipeline tracks it; no browser, no hardware."""

from __future__ import annotations

import queue
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from tests.opencv_doc import OPENCV_DOC, opencv_doc_image
from tests.perception import fake_pyrealsense2 as fake_rs
from unsnap.errors import ConfigError, HardwareError, NotConnectedError
from unsnap.geometry.se3 import make_transform, rotvec_to_matrix
from unsnap.perception.calibration import CameraCalibration, save_calibration
from unsnap.perception.camera import CameraSource, FrameTimeoutError
from unsnap.perception.frame import CameraFrame
from unsnap.perception.hand_landmarks import WRIST
from unsnap.perception.hand_pose import HandPose
from unsnap.perception.hand_tracker import TrackResult
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.sources.realsense import RealSenseCamera
from unsnap.perception.sources.recorded import RecordedCamera, RecordingWriter
from unsnap.perception.synthetic_hand import photo_depth, zoom_out
from unsnap.teleop.camera_operator import CameraOperator, default_T_world_cam
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.teleop_cli import (
    EXIT_FAILED,
    EXIT_USAGE,
    camera_session_viewer,
    open_teleop_camera,
    run_realtime,
    teleop,
)
from unsnap.teleop.view import OperatorView

PHOTO = OPENCV_DOC / "handDst.jpg"
# The photo shrunk to 0.75 so the hand can slide left; at 0.6 m it has an adult's size
# through this 26 deg lens (the tracker's hand-size check holds).
K = CameraIntrinsics(width=640, height=480, fx=1400.0, fy=1400.0, cx=319.5, cy=239.5)
SCALE, HAND_DEPTH_M, TILT_M_PER_PX = 0.75, 0.6, 1e-4
FPS = 30.0
HAND_FRAMES, EMPTY_FRAMES = 30, 24
SHIFT_PX = 1.5  # the hand slides this far to the image's left per frame
# A calibration that is not the default: the camera turned and somewhere else.
T_WORLD_CAM = make_transform(rotvec_to_matrix([0.3, -1.2, 0.4]), [0.2, -1.1, 0.7])


def _photo() -> np.ndarray:
    photo = opencv_doc_image(PHOTO.name)
    return zoom_out(cv2.cvtColor(cv2.imread(str(photo)), cv2.COLOR_BGR2RGB), SCALE)


def _plane_depth(u: float) -> float:
    return HAND_DEPTH_M + TILT_M_PER_PX * (u - K.width / 2)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """1.8 s at 30 fps: 1 s of the hand sliding left (-x in the camera), 0.8 s of no hand."""
    rgb = _photo()
    out = tmp_path_factory.mktemp("teleop") / "cam"
    grey = np.full((K.height, K.width, 3), 128, np.uint8)
    wall = np.full((K.height, K.width), 1.0, np.float32)
    with RecordingWriter(out, K) as w:
        for k in range(HAND_FRAMES + EMPTY_FRAMES):
            if k < HAND_FRAMES:
                shift = np.float32([[1, 0, -SHIFT_PX * k], [0, 1, 0]])
                img = cv2.warpAffine(
                    rgb, shift, (K.width, K.height), borderMode=cv2.BORDER_REPLICATE
                )
                depth = photo_depth(
                    img,
                    hand_depth_m=HAND_DEPTH_M,
                    tilt_m_per_px=TILT_M_PER_PX,
                    rng=np.random.default_rng(k),
                )
            else:
                img, depth = grey, wall
            w.write(CameraFrame(timestamp_s=k / FPS, color=img, depth_m=depth, intrinsics=K))
    return out


def _view(t: float) -> OperatorView:
    return OperatorView(t=t, phase=Phase.FIXATION_APPROACH, active_arm="left", T_world_tcp={})


def test_recorded_hand_gives_world_targets_and_no_hand_gives_none(recording, tmp_path):
    calib = tmp_path / "camera.yaml"
    save_calibration(calib, CameraCalibration(T_world_cam=T_WORLD_CAM))
    # Staleness is tested with an injected clock below; here any pose counts as fresh, so
    # a loaded machine that tracks slowly changes nothing (act()'s speed: benchmarks/).
    op = CameraOperator(RecordedCamera(recording, realtime=True), calibration=calib, max_age_s=10.0)
    np.testing.assert_allclose(op.T_world_cam, T_WORLD_CAM, atol=1e-9)
    with pytest.raises(NotConnectedError):
        op.act(_view(0.0))
    samples = []  # (snapshot before, command, snapshot after)
    with op:
        assert op.wait_first_frame(20.0)
        t0 = time.monotonic()
        while not op.ended and time.monotonic() - t0 < 60.0:
            before = op.snapshot
            cmd = op.act(_view(time.monotonic() - t0))
            samples.append((before, cmd, op.snapshot))
            op.wait_until(lambda b=before: op.snapshot is not b, 0.1)  # each new frame
        assert op.ended and op.error is None
        assert op.act(_view(99.0)).T_world_target is None  # the stream is over: hold
    assert op.frames == HAND_FRAMES + EMPTY_FRAMES

    valid = [(s0, c) for s0, c, s1 in samples if c.valid and s0 is s1]
    assert len(valid) > HAND_FRAMES // 2
    # Each target is the tracker's hand pose mapped by the calibration (one track: no
    # re-anchoring), and its wrist lies where the synthetic depth puts it, in the world.
    for snap, cmd in valid:
        np.testing.assert_allclose(cmd.T_world_target, snap.T_world_hand, atol=1e-12)
        uv = snap.landmarks_uv[WRIST]
        truth = T_WORLD_CAM[:3, :3] @ K.deproject(uv, _plane_depth(uv[0])) + T_WORLD_CAM[:3, 3]
        assert np.linalg.norm(snap.keypoints_world[WRIST] - truth) < 0.006
        assert np.linalg.norm(cmd.T_world_target[:3, 3] - truth) < 0.015
        assert cmd.t <= time.monotonic() - t0  # stamped with the pose's age, never ahead
    # The hand slid to the image's left: the target moved along -x of the camera, in the world.
    d = valid[-1][1].T_world_target[:3, 3] - valid[0][1].T_world_target[:3, 3]
    along = float(d @ -T_WORLD_CAM[:3, 0])
    assert along > 0.01 and np.linalg.norm(d - along * -T_WORLD_CAM[:3, 0]) < 0.4 * along

    # The hand left the picture: no pose, no target (the robot holds).
    gone = [c for s0, c, _ in samples if s0 is not None and s0.status == "no_hand"]
    assert gone and all(c.T_world_target is None for c in gone[3:])
    assert samples[-1][1].T_world_target is None


def test_constructor_checks_its_inputs(tmp_path):
    cam = _ListCamera()
    with pytest.raises(ConfigError, match="not both"):
        CameraOperator(cam, T_world_cam=np.eye(4), calibration=tmp_path / "c.yaml")
    with pytest.raises(ConfigError, match="rotation"):
        CameraOperator(cam, T_world_cam=np.diag([1.0, 1.0, -1.0, 1.0]))
    with pytest.raises(ConfigError, match="max_age_s"):
        CameraOperator(cam, T_world_cam=np.eye(4), max_age_s=0.0)
    with pytest.raises(ConfigError, match="file not found"):
        CameraOperator(cam, calibration=tmp_path / "missing.yaml")
    # The documented default looks at the cell along world +y, image right = world +x.
    R = CameraOperator(cam, tracker=_StubTracker([])).T_world_cam[:3, :3]
    np.testing.assert_allclose(R, default_T_world_cam()[:3, :3])
    np.testing.assert_allclose(R @ [0, 0, 1], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(R @ [1, 0, 0], [1, 0, 0], atol=1e-12)


# ---------------------------------------------------------------------- scripted pipeline


_TIMEOUT = "timeout"


class _ListCamera(CameraSource):
    """Frames pushed by the test (None ends the stream, `_TIMEOUT` makes that read time out
    like a live camera's); `read` blocks like a live camera."""

    def __init__(self) -> None:
        super().__init__()
        self.q: queue.Queue[CameraFrame | str | None] = queue.Queue()
        self.stopped = False

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return K

    def _start(self) -> None:
        pass

    def _read(self) -> CameraFrame | None:
        item = self.q.get(timeout=10.0)
        if item == _TIMEOUT:
            raise FrameTimeoutError("no frame set in 1 s")
        assert not isinstance(item, str)
        return item

    def _stop(self) -> None:
        self.stopped = True

    def push(self, t: float) -> None:
        self.q.put(
            CameraFrame(
                timestamp_s=t, color=np.zeros((480, 640, 3), np.uint8), depth_m=None, intrinsics=K
            )
        )


class _StubTracker:
    """Answers each frame with the next scripted (position in the camera, track id) or no
    pose; with no script (None), no pose for every frame."""

    def __init__(self, script: list[tuple[tuple[float, float, float], int] | None] | None) -> None:
        self.script = None if script is None else list(script)
        self.closed = False

    def process(self, frame: CameraFrame) -> TrackResult:
        step = None if self.script is None else self.script.pop(0)
        if step is None:
            return TrackResult(frame.timestamp_s, None, "no_hand")
        p, track = step
        T = make_transform(None, p)
        pose = HandPose(
            timestamp_s=frame.timestamp_s,
            T_cam_hand=T,
            T_cam_hand_raw=T,
            keypoints_cam=np.full((21, 3), np.nan),
            valid=np.zeros(21, bool),
            handedness="right",
            grip=1.0,
            grip_closed=True,
            confidence=1.0,
            track_id=track,
            source="rgbd",
        )
        return TrackResult(frame.timestamp_s, pose, "ok")

    def close(self) -> None:
        self.closed = True


class _Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def _step(op: CameraOperator, cam: _ListCamera, t: float) -> None:
    n = op.frames
    cam.push(t)
    assert op.wait_until(lambda: op.frames == n + 1, 10.0)


def _time_out(op: CameraOperator, cam: _ListCamera) -> None:
    n = op.timeouts
    cam.q.put(_TIMEOUT)
    assert op.wait_until(lambda: op.timeouts == n + 1, 10.0)


def test_a_new_track_reanchors_a_stale_pose_holds_and_close_releases_everything():
    cam, clock = _ListCamera(), _Clock()
    tracker = _StubTracker(
        [
            ((0.0, 0.0, 0.5), 1),
            ((0.01, 0.0, 0.5), 1),
            None,
            ((0.3, 0.2, 0.9), 2),
            ((0.32, 0.2, 0.9), 2),
        ]
    )
    op = CameraOperator(cam, T_world_cam=np.eye(4), tracker=tracker, clock=clock, max_age_s=0.1)
    with op:
        _step(op, cam, 0.0)
        first = op.act(_view(5.0))
        assert first.valid and first.grip_closed
        np.testing.assert_allclose(first.T_world_target[:3, 3], [0, 0, 0.5])
        clock.now += 0.05
        late = op.act(_view(5.05))
        assert late.valid and late.t == pytest.approx(5.0)  # stamped with the pose's age
        clock.now += 0.06  # 0.11 s old: stale, hold
        assert op.act(_view(5.11)).T_world_target is None
        _step(op, cam, 0.033)
        np.testing.assert_allclose(op.act(_view(5.2)).T_world_target[:3, 3], [0.01, 0, 0.5])
        _step(op, cam, 0.066)  # lost
        assert op.act(_view(5.3)).T_world_target is None
        # Re-acquired 0.4 m away with a new track id: the target continues where it was...
        _step(op, cam, 0.1)
        np.testing.assert_allclose(op.act(_view(5.4)).T_world_target[:3, 3], [0.01, 0, 0.5])
        # ...and then follows the hand's motion from there.
        _step(op, cam, 0.133)
        np.testing.assert_allclose(op.act(_view(5.5)).T_world_target[:3, 3], [0.03, 0, 0.5])
        cam.q.put(None)
        assert op.wait_until(lambda: op.ended, 10.0)
        assert op.error is None
        assert op.act(_view(5.6)).T_world_target is None  # fresh, but the stream is over
    assert cam.stopped and tracker.closed


def test_a_failing_camera_ends_the_stream_with_its_error():
    cam = _ListCamera()
    tracker = _StubTracker([])  # the first frame's process() raises IndexError
    op = CameraOperator(cam, T_world_cam=np.eye(4), tracker=tracker)
    with op:
        cam.push(0.0)
        assert op.wait_until(lambda: op.ended, 10.0)
        assert isinstance(op.error, IndexError)
        assert op.act(_view(1.0)).T_world_target is None


def test_a_slow_frame_holds_the_arm_and_only_timeouts_in_a_row_end_the_stream():
    cam = _ListCamera()
    tracker = _StubTracker([((0.0, 0.0, 0.5), 1), ((0.01, 0.0, 0.5), 1), ((0.02, 0.0, 0.5), 1)])
    op = CameraOperator(cam, T_world_cam=np.eye(4), tracker=tracker, max_timeouts=3)
    with op:
        _step(op, cam, 0.0)
        assert op.act(_view(1.0)).valid
        _time_out(op, cam)  # one slow frame: the hand counts as stale, the arm holds...
        assert op.stalled and not op.ended
        assert op.act(_view(1.1)).T_world_target is None
        _step(op, cam, 0.1)  # ...and the next frame drives it again
        assert not op.stalled
        np.testing.assert_allclose(op.act(_view(1.2)).T_world_target[:3, 3], [0.01, 0, 0.5])
        _time_out(op, cam)
        _time_out(op, cam)
        _step(op, cam, 0.2)  # two in a row, then a frame: still alive
        assert op.act(_view(1.3)).valid and not op.ended
        for _ in range(3):
            cam.q.put(_TIMEOUT)
        assert op.wait_until(lambda: op.ended, 10.0)
        assert isinstance(op.error, HardwareError)
        assert "no frame in 3 reads in a row (6 timeouts in all)" in str(op.error)
        assert op.act(_view(1.4)).T_world_target is None
    assert op.timeouts == 6 and cam.stopped


def test_a_realsense_whose_first_frame_takes_seconds_and_one_frame_is_late(monkeypatch):
    # The first frame set after start takes 3 s (within the SDK's 5 s), a later one 1.5 s
    # (one 1 s read times out): the reader goes on through both.
    rs = fake_rs.make(arrival_ms=(3000.0, 33.0, 1500.0))
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    tracker = _StubTracker(None)
    op = CameraOperator(
        RealSenseCamera(width=64, height=48), T_world_cam=np.eye(4), tracker=tracker
    )
    with op:
        assert op.wait_until(lambda: op.frames >= 3, 10.0)
        assert op.timeouts == 1 and op.error is None and not op.ended
    assert rs.waits[:4] == [5000, 1000, 1000, 1000] and rs.stops == 1


# ---------------------------------------------------------------------- with the session


@pytest.mark.slow
def test_the_camera_drives_the_gripper_and_the_arm_holds_without_a_hand(recording):
    from unsnap.teleop.build import build_session
    from unsnap.viz.viewer import Viewer

    # The recording plays, and the pose's age is measured, in session time: a loaded machine
    # that runs the session slower than real time still sees the hand move at its pace.
    def session_time() -> float:
        return session.t

    camera = RecordedCamera(recording, realtime=True, clock=session_time)
    op = CameraOperator(camera, clock=session_time)  # the default T_world_cam
    session = build_session(seed=1, operator=op)
    bridge = camera_session_viewer(session, Viewer(session.cell.model, headless=True), op)
    trace = []  # (session t, hand valid, left TCP position)
    frames = []  # viewer frames while the hand is seen

    def watch(tick):
        valid = tick.hand is not None and tick.hand.valid
        trace.append((tick.t, valid, tick.arms["left"].T_world_tcp[:3, 3]))
        if valid and len(frames) < 3:
            frames.append(bridge.frame_of(tick))

    session.subscribe(watch)
    with op:
        assert op.wait_first_frame(20.0)
        result = run_realtime(session, op, max_wall_s=60.0)
    print(f"session {result.duration:.2f} s in {result.wall_time:.2f} s wall, {op.frames} frames")
    assert result.failure is Failure.OPERATOR_LOST
    assert "end of the recording" in result.phase_log.transitions[-1].note
    valid = np.array([v for _, v, _ in trace])
    p = np.array([x for _, _, x in trace])
    assert valid.any() and not valid[-1]
    on = np.flatnonzero(valid)
    # The hand slid about 2 cm toward the image's left = world -x with the default camera:
    # the clutched gripper went that way too.
    moved = p[on[-1]] - p[on[0]]
    t = np.array([t for t, _, _ in trace])
    after = (t > t[on[-1]] + 0.3) & ~valid
    print(f"gripper moved {np.round(moved * 1000, 1)} mm; {after.sum()} ticks held after the hand")
    assert moved[0] < -0.01 and abs(moved[1]) < 0.01 and abs(moved[2]) < 0.01
    # Once the hand has been gone a while, the arm holds still.
    assert after.sum() > 20
    assert np.ptp(p[after], axis=0).max() < 0.001
    assert session.phase is Phase.FAILED
    # The viewer gets the camera image with the landmarks, and the hand's 3D keypoints.
    f = frames[-1]
    assert f.camera is not None and f.camera.image.shape == (K.height, K.width, 3)
    assert f.camera.landmarks_uv.shape == (21, 2)
    assert f.hand.tracked and f.hand.landmarks_world.shape == (21, 3)
    bridge.viewer.update(f)  # draws (in memory) without error


# ---------------------------------------------------------------------- the command


@pytest.fixture(scope="module")
def cli() -> typer.Typer:
    app = typer.Typer()
    app.command("teleop")(teleop)
    app.command("other")(lambda: None)  # two commands: `teleop` stays a sub-command
    return app


def test_teleop_help_has_an_example(cli):
    r = CliRunner().invoke(cli, ["teleop", "--help"])
    assert r.exit_code == 0, r.output
    assert "Example" in r.output and "--camera" in r.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--robot", "iiwa"], "needs --cell FILE"),
        (["--gripper", "hande"], "cell_config.py"),
        (["--robot", "ur5"], "use one of sim, iiwa"),
        (["--method", "magic"], "proposed"),
    ],
)
def test_teleop_refuses_what_it_cannot_run(cli, recording, args, message):
    r = CliRunner().invoke(cli, ["teleop", "--camera", str(recording), "--headless", *args])
    assert r.exit_code == EXIT_USAGE, r.output
    assert message in r.output


def test_teleop_names_an_unusable_camera(cli, tmp_path):
    r = CliRunner().invoke(cli, ["teleop", "--camera", str(tmp_path / "nope"), "--headless"])
    assert r.exit_code == EXIT_USAGE and "recording folder" in r.output
    with pytest.raises(ConfigError, match=r"camera\.yaml"):
        open_teleop_camera(f"recorded:{tmp_path}")  # a folder, but not a recording


@pytest.mark.slow
def test_teleop_runs_a_recorded_sequence_headless_and_reports(cli, recording):
    t0 = time.perf_counter()
    r = CliRunner().invoke(
        cli, ["teleop", "--camera", str(recording), "--headless", "--timeout", "5", "--seed", "2"]
    )
    print(f"teleop on the recording: {time.perf_counter() - t0:.1f} s")
    # The recording is shorter than a disassembly: the session ends when it does.
    assert r.exit_code == EXIT_FAILED, r.output
    assert "FAILED" in r.output and "end of the recording" in r.output
    assert (
        "operator_lost" in r.output and f"{HAND_FRAMES + EMPTY_FRAMES} frames tracked" in r.output
    )
