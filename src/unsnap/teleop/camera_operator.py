"""An operator source driven by a real (or recorded) RGB-D camera: camera frames -> the
perception hand tracker -> `T_world_cam` -> a world-frame hand pose as the session's
`HandCommand` (DESIGN §1, §4.3).

Frames are read and tracked in a background thread; `act()` only picks up the newest
result, so it never blocks the control loop. A lost, stale or not-yet-seen hand gives a
command with no target (the session holds the arm still). The session's clutch pairs the
first hand pose with the gripper, so only hand *motion* matters; when the tracker starts a
new track (`HandPose.track_id` changes after a loss), this source re-anchors so the pose it
emits continues from where the last track left it, and the robot never jumps.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.errors import ConfigError, HardwareError, NotConnectedError, check_range
from unsnap.geometry.se3 import F64, make_transform
from unsnap.perception.camera import CameraSource, FrameTimeoutError
from unsnap.perception.config import HandTrackerConfig
from unsnap.perception.hand_tracker import HandTracker, Status, TrackResult
from unsnap.teleop.mapping import Clutch
from unsnap.teleop.view import HandCommand, OperatorView

log = logging.getLogger(__name__)

DEFAULT_MAX_AGE_S = 0.15
"""A hand pose older than this (wall clock, from reading its frame) gives no target [s];
the same limit as the arm controller's stale-target watchdog."""

DEFAULT_MAX_TIMEOUTS = 3
"""Camera reads in a row that may time out before the stream counts as failed (with the
devices' 1 s read timeout, about 3 s without a frame; 15 s before the first one)."""


def default_T_world_cam() -> F64:
    """(4, 4) the camera pose used without a calibration file: a camera on the operator's
    side of the cell, 1.6 m in front of the appliance (world y = -1.6 m) and 0.5 m above the
    table top, looking level at the cell along world +y. In its image, right is world +x,
    down is world -z, and depth (away from the camera, toward the cell) is world +y.

    Because the session clutches (it pairs the first hand pose with the gripper pose), only
    this orientation matters: moving the hand to the image's right moves the gripper along
    +x, up in the image along +z, away from the camera along +y.
    """
    # Columns: the camera's x (right), y (down), z (optical axis) in world coordinates.
    R = np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])
    return make_transform(R, [0.0, -1.6, 0.5])


@dataclass(frozen=True)
class CameraSnapshot:
    """The newest tracked frame, for display and diagnostics.

    t_read_s: when its frame was read [s, the operator's clock, `time.monotonic()` by
    default]; color: (h, w, 3) uint8 RGB; landmarks_uv: (21, 2) [px] of the tracked hand (or
    the first detected one), None if none; T_world_hand: (4, 4) the tracker's hand pose in
    the world frame (before re-anchoring), None when there is no pose; keypoints_world:
    (21, 3) [m], NaN rows where not measured; grip: closure in [0, 1]; status: the tracker's
    reason for no pose, or ``ok``; track_id: of the pose (0 without one); seq: counts frames.
    """

    t_read_s: float
    color: NDArray[np.uint8]
    landmarks_uv: F64 | None
    T_world_hand: F64 | None
    keypoints_world: F64 | None
    grip: float
    grip_closed: bool
    status: Status
    track_id: int
    seq: int


class CameraOperator:
    """Operator source: `act(view) -> HandCommand` from a camera and the hand tracker.

    Args:
        camera: a camera source, not necessarily started (`perception.sources.open_camera`,
            or a `RecordedCamera`, best with ``realtime=True`` so it plays at its pace).
        T_world_cam: (4, 4) camera pose in the world (OpenCV camera axes); exclusive with
            `calibration`. Default: `default_T_world_cam()`.
        calibration: a calibration YAML (`perception.calibration`) giving `T_world_cam`.
        tracker: the hand tracker (default: MediaPipe with `tracker_config`), closed with
            this operator.
        tracker_config: settings of the default tracker.
        max_age_s: a pose older than this gives no target [s] (0 < max_age_s <= 10).
        max_timeouts: camera reads in a row that may time out before the stream ends
            (1 <= max_timeouts <= 100).
        clock: wall clock [s] (monotonic); the age of a pose is measured on it.

    Use as a context manager, or call `start()` and `close()`. `act()` is cheap (a few
    microseconds) and thread-safe with respect to the reader thread.
    """

    def __init__(
        self,
        camera: CameraSource,
        *,
        T_world_cam: ArrayLike | None = None,
        calibration: str | Path | None = None,
        tracker: HandTracker | None = None,
        tracker_config: HandTrackerConfig | None = None,
        max_age_s: float = DEFAULT_MAX_AGE_S,
        max_timeouts: int = DEFAULT_MAX_TIMEOUTS,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if T_world_cam is not None and calibration is not None:
            raise ConfigError(
                "give T_world_cam or a calibration file, not both", field="T_world_cam"
            )
        if calibration is not None:
            from unsnap.perception.calibration import load_calibration

            T = load_calibration(calibration).T_world_cam
        elif T_world_cam is not None:
            T = _checked_transform(T_world_cam)
        else:
            T = default_T_world_cam()
        self.T_world_cam: F64 = T
        self.max_age_s = check_range(
            max_age_s, field="max_age_s", low=0.0, low_inclusive=False, high=10.0, unit="s"
        )
        if isinstance(max_timeouts, bool) or not isinstance(max_timeouts, int):
            raise ConfigError(f"expected an integer, got {max_timeouts!r}", field="max_timeouts")
        check_range(max_timeouts, field="max_timeouts", low=1, high=100)
        self.max_timeouts = max_timeouts
        self.camera = camera
        self._tracker = tracker
        self._tracker_config = tracker_config
        self.clock = clock
        self._latest: CameraSnapshot | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._ended = threading.Event()
        self.error: BaseException | None = None
        self.frames = 0
        self._statuses: Counter[Status] = Counter()  # frames per tracker status
        self.timeouts = 0  # camera reads that timed out, in all
        self._stalled = False  # the last camera read timed out: the newest pose is stale
        self._progress = threading.Condition()  # notified on each frame, timeout and the end
        self.process_seconds: deque[float] = deque(maxlen=1000)  # [s] per frame, tracking only
        # Re-anchoring state; touched only by act() (the control thread).
        self._anchor = Clutch()
        self._track_id = 0
        self._last_target: F64 | None = None
        self._cached: tuple[int, F64] | None = None  # (snapshot seq, its target)
        self._grip = False

    # ------------------------------------------------------------------ lifetime

    def start(self) -> None:
        """Start the camera, build the tracker (MediaPipe loads in about a second) and the
        reader thread. Calling it twice does nothing."""
        if self._thread is not None:
            return
        if self._tracker is None:
            self._tracker = HandTracker(self._tracker_config)
        self.camera.start()
        self._thread = threading.Thread(
            target=self._run, args=(self._tracker,), name="unsnap-camera", daemon=True
        )
        self._thread.start()

    def close(self, timeout_s: float = 5.0) -> None:
        """Stop the reader thread, the camera and the tracker. Safe to call twice.

        Waits up to `timeout_s` [s] for a frame being read or tracked; a reader still busy
        after that (a hung driver) keeps its tracker, which is then never closed under it.
        """
        self._stop.set()
        thread = self._thread
        if thread is not None:
            thread.join(timeout_s)
        self.camera.stop()
        if thread is not None and thread.is_alive():
            thread.join(0.5)  # stopping the camera may have released a blocked read
        if self._tracker is not None and not (thread is not None and thread.is_alive()):
            self._tracker.close()
        with self._progress:
            self._ended.set()
            self._progress.notify_all()

    def __enter__(self) -> CameraOperator:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    @property
    def ended(self) -> bool:
        """True once no more frames will come: a recording is exhausted, the camera failed
        (see `error`) or the operator was closed."""
        return self._ended.is_set()

    def wait_first_frame(self, timeout_s: float) -> bool:
        """Block until a first frame was tracked (or the stream ended); whether one was."""
        self.wait_until(lambda: self._latest is not None, timeout_s)
        return self._latest is not None

    def wait_until(self, done: Callable[[], bool], timeout_s: float) -> bool:
        """Block until `done()` holds (checked after each frame and each camera timeout) or the
        stream ended, at most `timeout_s` [s]; whether `done()` holds."""
        with self._progress:
            self._progress.wait_for(lambda: done() or self.ended, timeout_s)
        return done()

    @property
    def stalled(self) -> bool:
        """True while the last camera read timed out (the hand counts as stale)."""
        return self._stalled

    def status_counts(self) -> dict[Status, int]:
        """Frames tracked so far per tracker status, most frequent first: ``ok`` counts the
        frames that gave a hand pose, the others why a frame gave none."""
        with self._progress:
            return dict(self._statuses.most_common())

    @property
    def pose_frames(self) -> int:
        """Frames tracked so far that gave a hand pose."""
        with self._progress:
            return self._statuses["ok"]

    @property
    def snapshot(self) -> CameraSnapshot | None:
        """The newest tracked frame (None before the first)."""
        return self._latest

    # ------------------------------------------------------------------ reader thread

    def _run(self, tracker: HandTracker) -> None:
        seq = 0
        in_a_row = 0
        try:
            while not self._stop.is_set():
                try:
                    frame = self.camera.read()
                except FrameTimeoutError as e:
                    in_a_row += 1
                    self._timed_out(e, in_a_row)
                    continue
                in_a_row = 0
                t_read = self.clock()
                if frame is None:
                    break
                t0 = time.perf_counter()
                result = tracker.process(frame)
                self.process_seconds.append(time.perf_counter() - t0)
                seq += 1
                with self._progress:
                    self._latest = self._snapshot(result, frame.color, t_read, seq)
                    self._stalled = False
                    self.frames = seq
                    self._statuses[result.status] += 1
                    self._progress.notify_all()
        except Exception as e:
            # A live camera disconnected or timed out too often (HardwareError), or a bug:
            # never die silently; the control loop sees `ended` and this error.
            self.error = e
        finally:
            with self._progress:
                self._ended.set()
                self._progress.notify_all()

    def _timed_out(self, e: FrameTimeoutError, in_a_row: int) -> None:
        with self._progress:
            self.timeouts += 1
            self._stalled = True
            self._progress.notify_all()
        log.warning(
            "camera read timed out (%d in a row, %d in all): %s", in_a_row, self.timeouts, e
        )
        if in_a_row >= self.max_timeouts:
            raise HardwareError(
                f"the camera delivered no frame in {in_a_row} reads in a row "
                f"({self.timeouts} timeouts in all); the last: {e}"
            ) from e

    def _snapshot(
        self, result: TrackResult, color: NDArray[np.uint8], t_read: float, seq: int
    ) -> CameraSnapshot:
        pose = result.pose
        uv = None
        if result.hands:
            shown = next((h for h in result.hands if h.pose is pose and pose is not None), None)
            uv = (shown or result.hands[0]).landmarks.uv
        if pose is None:
            return CameraSnapshot(t_read, color, uv, None, None, 0.0, False, result.status, 0, seq)
        T = self.T_world_cam
        kp = pose.keypoints_cam @ T[:3, :3].T + T[:3, 3]
        return CameraSnapshot(
            t_read_s=t_read,
            color=color,
            landmarks_uv=uv,
            T_world_hand=T @ pose.T_cam_hand,
            keypoints_world=kp,
            grip=float(pose.grip),
            grip_closed=bool(pose.grip_closed),
            status=result.status,
            track_id=int(pose.track_id),
            seq=seq,
        )

    # ------------------------------------------------------------------ the operator

    def act(self, view: OperatorView) -> HandCommand:
        """The hand command for the session at session time `view.t` [s].

        Its timestamp is `view.t` minus the pose's age (wall seconds since its frame was
        read), so the session's stale-target watchdog sees the real latency. No target
        when there is no pose, the pose is older than `max_age_s`, the last camera read
        timed out, or the stream ended; the grip then keeps its last value.
        """
        if self._thread is None:
            raise NotConnectedError("CameraOperator.act() called before start()")
        snap = self._latest
        if snap is None or snap.T_world_hand is None or self._stalled or self._ended.is_set():
            return HandCommand(view.t, None, self._grip)
        age = self.clock() - snap.t_read_s
        if not (math.isfinite(age) and age <= self.max_age_s):
            return HandCommand(view.t, None, self._grip)
        cached = self._cached
        if cached is not None and cached[0] == snap.seq:
            target = cached[1]
        else:
            target = self._anchored(snap.T_world_hand, snap.track_id)
            self._grip = snap.grip_closed
            self._cached = (snap.seq, target)
        return HandCommand(view.t - max(age, 0.0), target.copy(), self._grip)

    def _anchored(self, T_world_hand: F64, track_id: int) -> F64:
        if track_id != self._track_id:
            self._track_id = track_id
            if self._last_target is not None:
                # A new track: continue from the last emitted pose (re-anchor, never jump).
                self._anchor.engage(T_world_hand, self._last_target)
        target = self._anchor.map(T_world_hand)
        self._last_target = target
        return target


def _checked_transform(T_world_cam: ArrayLike) -> F64:
    T = np.asarray(T_world_cam, dtype=float)
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ConfigError(
            f"must be a finite (4, 4) transform, got shape {T.shape}", field="T_world_cam"
        )
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise ConfigError("rotation part is not a proper rotation", field="T_world_cam")
    if np.abs(T[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-12:
        raise ConfigError("last row must be [0, 0, 0, 1]", field="T_world_cam")
    return T.copy()
