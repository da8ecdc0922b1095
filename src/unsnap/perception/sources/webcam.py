"""A colour-only camera through OpenCV's `VideoCapture` (a USB webcam, a video file or a
stream URL). Without depth the hand tracker falls back to its RGB-only PnP mode."""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from unsnap.errors import HardwareError
from unsnap.perception.camera import CameraSource
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics

DEFAULT_HFOV_RAD = math.radians(65.0)
"""Horizontal field of view assumed for an uncalibrated webcam [rad]; typical USB webcams
are 60-78 deg. Pass calibrated intrinsics for metric accuracy."""


class WebcamCamera(CameraSource):
    """OpenCV capture device as a colour-only `CameraSource`.

    Args:
        device: camera index (0 = first webcam) or a video file path / URL.
        width, height: requested resolution [px]; the device may choose another, which
            `intrinsics` then reports.
        fps: requested frame rate [Hz].
        intrinsics: calibrated intrinsics at the delivered resolution; if None, a pinhole
            with `hfov_rad` and a centred principal point (approximate).
        hfov_rad: assumed horizontal field of view [rad] when `intrinsics` is None.
        timeout_s: how long `read` waits for a frame before raising `HardwareError` [s].
    """

    has_depth = False

    def __init__(
        self,
        device: int | str = 0,
        *,
        width: int = 640,
        height: int = 480,
        fps: float = 30.0,
        intrinsics: CameraIntrinsics | None = None,
        hfov_rad: float = DEFAULT_HFOV_RAD,
        timeout_s: float = 2.0,
    ) -> None:
        super().__init__()
        self.device = device
        self.requested = (int(width), int(height), float(fps))
        self._given = intrinsics
        self.hfov_rad = hfov_rad
        self.timeout_s = timeout_s
        self._cap: cv2.VideoCapture | None = None
        self._intrinsics: CameraIntrinsics | None = intrinsics
        self._is_file = isinstance(device, str) and Path(device).is_file()
        self._first: NDArray[Any] | None = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        if self._intrinsics is None:
            raise HardwareError("webcam intrinsics are known only after start()")
        return self._intrinsics

    def _start(self) -> None:
        cap = cv2.VideoCapture(self.device)
        if not cap.isOpened():
            raise HardwareError(
                f"cannot open OpenCV capture device {self.device!r} (is a camera connected?)"
            )
        self._cap = cap  # open: from here on `_stop` must release it
        if not self._is_file:
            w, h, fps = self.requested
            cap.set(cv2.CAP_PROP_FRAME_WIDTH, w)
            cap.set(cv2.CAP_PROP_FRAME_HEIGHT, h)
            cap.set(cv2.CAP_PROP_FPS, fps)
        ok, bgr = cap.read()
        if not ok or bgr is None:
            raise HardwareError(f"capture device {self.device!r} opened but delivered no frame")
        h, w = bgr.shape[:2]
        if self._given is None:
            self._intrinsics = CameraIntrinsics.from_hfov(width=w, height=h, hfov_rad=self.hfov_rad)
        elif (self._given.width, self._given.height) != (w, h):
            self._intrinsics = self._given.scaled(w, h)
        self._first = bgr

    def _stop(self) -> None:
        if self._cap is not None:
            self._cap.release()
        self._cap = None

    def _read(self) -> CameraFrame | None:
        if self._cap is None:
            raise HardwareError("webcam not open")
        bgr: NDArray[Any] | None = self._first
        self._first = None
        t = time.monotonic()
        if bgr is None:
            deadline = t + self.timeout_s
            while True:
                ok, bgr = self._cap.read()
                t = time.monotonic()
                if ok and bgr is not None:
                    break
                if self._is_file:
                    return None  # end of the video file
                if t > deadline:
                    raise HardwareError(
                        f"no frame from capture device {self.device!r} in {self.timeout_s:g} s"
                    )
                time.sleep(0.005)
        rgb: NDArray[np.uint8] = np.ascontiguousarray(
            cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB), dtype=np.uint8
        )
        return CameraFrame(timestamp_s=t, color=rgb, depth_m=None, intrinsics=self.intrinsics)
