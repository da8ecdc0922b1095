"""The one small interface every camera source implements (live SDKs, webcam, recordings,
the simulated camera), so the hand tracker and the recorder never know which one they read."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from types import TracebackType

from unsnap.errors import HardwareError, NotConnectedError
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics


class CameraSource(ABC):
    """A source of `CameraFrame`s.

    Use as a context manager (``with source: frame = source.read()``) or call `start` and
    `stop`. `read` blocks until the next frame; it returns None only when a finite source
    (a recording) is exhausted, and raises `HardwareError` when a live device times out or
    disconnects.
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
            self._start()
            self._started = True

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
    sources): width, height [px], fps, and timeout_s [s] that `read` waits for a frame.
    The subclass's `_start` sets `_intrinsics` from what the device chose."""

    device = "camera"  # the name errors use

    def __init__(
        self, *, width: int = 640, height: int = 480, fps: int = 30, timeout_s: float = 1.0
    ) -> None:
        super().__init__()
        self.width, self.height, self.fps = int(width), int(height), int(fps)
        self.timeout_s = timeout_s
        self._intrinsics: CameraIntrinsics | None = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            raise HardwareError(f"{self.device} intrinsics are known only after start()")
        return self._intrinsics
