"""How long `CameraOperator.act()` takes while its reader thread tracks frames.

The control loop calls `act()` every tick; it must never wait for the camera or the tracker.
A camera delivers 640x480 frames at --fps; a stand-in tracker spends --track-ms of Python
work per frame (holding the GIL, as MediaPipe's Python side partly does) and answers with a
hand pose. The loop calls `act()` every --tick-ms and reports the median, 99th percentile
and maximum time per call, and how many frames were tracked. Run it on an idle machine and
under load to see what a busy machine does to the tail (the tests assert behaviour only).

Run: python benchmarks/camera_operator.py [--seconds 5] [--fps 30] [--track-ms 10] [--tick-ms 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from unsnap.geometry.se3 import make_transform
from unsnap.perception.camera import CameraSource
from unsnap.perception.frame import CameraFrame
from unsnap.perception.hand_pose import HandPose
from unsnap.perception.hand_tracker import TrackResult
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.teleop.camera_operator import CameraOperator
from unsnap.teleop.phases import Phase
from unsnap.teleop.view import OperatorView

K = CameraIntrinsics(width=640, height=480, fx=600.0, fy=600.0, cx=319.5, cy=239.5)


class PacedCamera(CameraSource):
    """Black 640x480 frames at `fps`, paced by the wall clock like a live camera."""

    def __init__(self, fps: float) -> None:
        super().__init__()
        self.period = 1.0 / fps
        self._next = 0.0

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return K

    def _start(self) -> None:
        self._next = time.monotonic()

    def _read(self) -> CameraFrame | None:
        self._next += self.period
        time.sleep(max(0.0, self._next - time.monotonic()))
        color = np.zeros((K.height, K.width, 3), np.uint8)
        return CameraFrame(timestamp_s=time.monotonic(), color=color, depth_m=None, intrinsics=K)

    def _stop(self) -> None:
        pass


class BusyTracker:
    """Spends `track_s` of pure-Python work per frame, then reports a hand at 0.5 m."""

    def __init__(self, track_s: float) -> None:
        self.track_s = track_s

    def process(self, frame: CameraFrame) -> TrackResult:
        end = time.perf_counter() + self.track_s
        while time.perf_counter() < end:
            pass
        T = make_transform(None, [0.0, 0.0, 0.5])
        pose = HandPose(
            timestamp_s=frame.timestamp_s,
            T_cam_hand=T,
            T_cam_hand_raw=T,
            keypoints_cam=np.full((21, 3), np.nan),
            valid=np.zeros(21, bool),
            handedness="right",
            grip=0.0,
            grip_closed=False,
            confidence=1.0,
            track_id=1,
            source="rgbd",
        )
        return TrackResult(frame.timestamp_s, pose, "ok")

    def close(self) -> None:
        pass


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--track-ms", type=float, default=10.0)
    ap.add_argument("--tick-ms", type=float, default=1.0)
    args = ap.parse_args()

    op = CameraOperator(
        PacedCamera(args.fps), T_world_cam=np.eye(4), tracker=BusyTracker(args.track_ms / 1e3)
    )
    times: list[float] = []
    valid = 0
    with op:
        assert op.wait_first_frame(5.0)
        t0 = time.monotonic()
        while (t := time.monotonic() - t0) < args.seconds:
            view = OperatorView(
                t=t, phase=Phase.FIXATION_APPROACH, active_arm="left", T_world_tcp={}
            )
            a = time.perf_counter()
            cmd = op.act(view)
            times.append(time.perf_counter() - a)
            valid += cmd.valid
            time.sleep(args.tick_ms / 1e3)
    us = np.array(times) * 1e6
    print(
        f"act(): median {np.median(us):.1f} us, p99 {np.percentile(us, 99):.1f} us, "
        f"max {us.max():.0f} us over {len(us)} calls ({valid} with a target); "
        f"{op.frames} frames tracked at {args.track_ms:g} ms each, {op.timeouts} read timeouts"
    )


if __name__ == "__main__":
    main()
