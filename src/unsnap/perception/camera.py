"""The one small interface every camera source implements (live SDKs, webcam, recordings,
the simulated camera), so the hand tracker and the recorder never know which one they read."""

from __future__ import annotations

import logging
from abc import ABC, abstractmethod
from collections.abc import Iterator
from types import TracebackType
from typing import Any

from unsnap.errors import HardwareError, NotConnectedError, check_range
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics

log = logging.getLogger(__name__)

SDK_TIMEOUT_S = 5.0
"""librealsense's default wait for a frame set [s] (pyrealsense2 `wait_for_frames(timeout_ms=
5000)`): a device's first frames after start can take seconds (USB negotiation, auto-exposure)."""


class FrameTimeoutError(HardwareError):
    """A live camera delivered no frame within its read timeout; a later read may succeed."""


class CameraSource(ABC):
    """A source of `CameraFrame`s.

    Use as a context manager (``with source: frame = source.read()``) or call `start` and
    `stop`. `read` blocks until the next frame; it returns None only when a finite source
    (a recording) is exhausted, raises `FrameTimeoutError` when a live device delivered no
    frame in time and `HardwareError` when it failed otherwise (disconnected).

    A subclass's `_stop` releases whatever its `_start` acquired, also a `_start` that
    raised part-way (`start` then calls `_stop` before passing the error on).
    """

    #: True when frames carry a depth image aligned to colour.
    has_depth: bool = True

    def __init__(self) -> None:
        self._started = False

    @property
    def started(self) -> bool:
        return self._started

    @property
    @abstractmethod
    def intrinsics(self) -> CameraIntrinsics:
        """The colour stream's intrinsics; known after `start()`."""

    @abstractmethod
    def _start(self) -> None: ...

    @abstractmethod
    def _read(self) -> CameraFrame | None: ...

    @abstractmethod
    def _stop(self) -> None: ...

    def start(self) -> None:
        """Open the device or file. Calling it on a started source does nothing."""
        if not self._started:
            try:
                self._start()
            except BaseException:
                self._release_partial_start()
                raise
            self._started = True

    def _release_partial_start(self) -> None:
        try:
            self._stop()
        except Exception as e:  # the start error is the one to report
            log.warning(
                "%s: releasing after a failed start also failed: %s", type(self).__name__, e
            )

    def read(self) -> CameraFrame | None:
        """The next frame, or None at the end of a finite source."""
        if not self._started:
            raise NotConnectedError(f"{type(self).__name__}.read() called before start()")
        return self._read()

    def stop(self) -> None:
        """Release the device or file. Safe to call twice."""
        if self._started:
            self._started = False
            self._stop()

    def frames(self, max_frames: int | None = None) -> Iterator[CameraFrame]:
        """Iterate frames until the source ends or `max_frames` were yielded."""
        n = 0
        while max_frames is None or n < max_frames:
            frame = self.read()
            if frame is None:
                return
            n += 1
            yield frame

    def __enter__(self) -> CameraSource:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()


class DeviceCamera(CameraSource):
    """A live RGB-D device opened at a requested colour profile (the RealSense and Orbbec
    sources): width, height [px] and fps. `read` waits up to `first_frame_timeout_s` [s] for
    the first frame set after `start` and `timeout_s` [s] for each later one, then raises
    `FrameTimeoutError`. The subclass's `_start` sets `_intrinsics` from what the device
    chose and `_pipeline` to the SDK's pipeline once it streams (`_stop` stops it); its
    `_wait_frame(timeout_s)` reads one frame set."""

    device = "camera"  # the name errors use

    def __init__(
        self,
        *,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        timeout_s: float = 1.0,
        first_frame_timeout_s: float = SDK_TIMEOUT_S,
    ) -> None:
        super().__init__()
        self.width, self.height, self.fps = int(width), int(height), int(fps)
        self.timeout_s = check_range(
            timeout_s, field="timeout_s", low=0.0, low_inclusive=False, high=60.0, unit="s"
        )
        self.first_frame_timeout_s = check_range(
            first_frame_timeout_s,
            field="first_frame_timeout_s",
            low=0.0,
            low_inclusive=False,
            high=60.0,
            unit="s",
        )
        self._intrinsics: CameraIntrinsics | None = None
        self._delivered = False
        self._pipeline: Any = None  # the SDK's pipeline, set once it streams
        self._align: Any = None  # the SDK's depth-to-colour filter

    def start(self) -> None:
        if not self.started:
            self._delivered = False
        super().start()

    @property
    def read_timeout_s(self) -> float:
        """How long the next `read` waits [s]."""
        return self.timeout_s if self._delivered else self.first_frame_timeout_s

    def _read(self) -> CameraFrame | None:
        frame = self._wait_frame(self.read_timeout_s)
        self._delivered = True
        return frame

    def _stop(self) -> None:
        if self._pipeline is not None:
            try:
                self._pipeline.stop()
            finally:
                self._pipeline = None

    @abstractmethod
    def _wait_frame(self, timeout_s: float) -> CameraFrame: ...

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            raise HardwareError(f"{self.device} intrinsics are known only after start()")
        return self._intrinsics
