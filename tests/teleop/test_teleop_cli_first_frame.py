"""`unsnap teleop` when the camera gives no first frame: a camera that fails at once is
reported as having ended before its first frame, with its error, not as a wait that ran out
(issue 18: "gave no frame within 15 s" was printed for a failure that was immediate); a
camera that stays silent is still reported as the wait running out. Both exit 2."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from unsnap.perception.camera import CameraSource
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.sources.recorded import RecordingWriter
from unsnap.teleop import teleop_cli
from unsnap.teleop.teleop_cli import EXIT_USAGE, FIRST_FRAME_TIMEOUT_S, teleop

K = CameraIntrinsics(width=64, height=48, fx=60.0, fy=60.0, cx=31.5, cy=23.5)


@pytest.fixture
def cli() -> typer.Typer:
    app = typer.Typer()
    app.command("teleop")(teleop)
    app.command("other")(lambda: None)  # two commands: `teleop` stays a sub-command
    return app


def _run(cli: typer.Typer, camera: str) -> tuple[int, str]:
    r = CliRunner().invoke(cli, ["teleop", "--camera", camera, "--headless", "--timeout", "5"])
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    assert "Traceback" not in r.output
    return r.exit_code, " ".join(r.output.split())


def _unreadable_recording(folder: Path) -> Path:
    """A recording folder whose index and metadata are fine (it opens) but whose first
    colour image is not an image: the first read fails."""
    with RecordingWriter(folder, K) as w:
        for k in range(3):
            w.write(
                CameraFrame(
                    timestamp_s=k / 30,
                    color=np.full((K.height, K.width, 3), 128, np.uint8),
                    depth_m=np.full((K.height, K.width), 0.6, np.float32),
                    intrinsics=K,
                )
            )
    (first,) = folder.glob("color/000000.*")
    first.write_bytes(b"not an image")
    return first


@pytest.mark.slow
def test_a_camera_that_fails_at_its_first_read_ended_before_its_first_frame(cli, tmp_path):
    bad = _unreadable_recording(tmp_path / "cam")
    code, out = _run(cli, str(tmp_path / "cam"))
    assert code == EXIT_USAGE, out
    assert f"error: camera {str(tmp_path / 'cam')!r} ended before its first frame" in out
    assert f"{bad}: missing or unreadable image" in out  # the camera's own error, named
    assert "within" not in out and f"{FIRST_FRAME_TIMEOUT_S:g} s" not in out


class SilentCamera(CameraSource):
    """A camera whose read blocks, without a frame or an error, until it is stopped."""

    def __init__(self) -> None:
        super().__init__()
        self.stopped = threading.Event()

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return K

    def _start(self) -> None:
        pass

    def _read(self) -> CameraFrame | None:
        self.stopped.wait(60)  # a bound so that a bug cannot hang the suite
        return None

    def _stop(self) -> None:
        self.stopped.set()


@pytest.mark.slow
def test_a_camera_that_stays_silent_is_a_wait_that_ran_out(cli, monkeypatch):
    monkeypatch.setattr(teleop_cli, "open_teleop_camera", lambda spec: SilentCamera())
    monkeypatch.setattr(teleop_cli, "FIRST_FRAME_TIMEOUT_S", 0.2)
    code, out = _run(cli, "silent")
    assert code == EXIT_USAGE, out
    assert "error: camera 'silent' gave no frame within 0.2 s" in out
    assert "ended before its first frame" not in out
