"""Intel RealSense (D400 family and alike) through `pyrealsense2`, depth aligned to colour.

`pyrealsense2` is an optional extra (``pip install 'unsnap[realsense]'``), imported only
when the camera starts.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from unsnap.errors import HardwareError, MissingDependencyError
from unsnap.perception import lens
from unsnap.perception.camera import SDK_TIMEOUT_S, DeviceCamera, FrameTimeoutError
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics

_TIMEOUT_MESSAGE = "Frame didn't arrive within"  # librealsense src/pipeline/pipeline.cpp


def _import_rs() -> Any:
    try:
        import pyrealsense2 as rs
    except ImportError:
        raise MissingDependencyError(
            "pyrealsense2", "realsense", "The RealSense camera source"
        ) from None
    return rs


def intrinsics_from_rs(intr: Any) -> CameraIntrinsics:
    """`rs.intrinsics` -> `CameraIntrinsics`, with librealsense's lens model of the same name
    (`unsnap.perception.lens`). RealSense pixel coordinates are pixel-centred."""
    model = str(intr.model).split(".")[-1]
    coeffs = tuple(float(c) for c in intr.coeffs)
    if model not in lens.MODELS:
        if any(coeffs):
            raise HardwareError(f"RealSense distortion model {model!r} is not supported")
        model, coeffs = "none", ()
    if model == "ftheta":
        coeffs = coeffs[:1]
    return CameraIntrinsics(
        width=int(intr.width),
        height=int(intr.height),
        fx=float(intr.fx),
        fy=float(intr.fy),
        cx=float(intr.ppx),
        cy=float(intr.ppy),
        model=model,
        coeffs=coeffs if model != "none" else (),
    )


class RealSenseCamera(DeviceCamera):
    """RealSense colour + depth, depth aligned to the colour stream (`rs.align`).

    Args:
        serial: device serial number; None takes the first connected device.
        width, height: colour and depth resolution [px].
        fps: frame rate [Hz] (6, 15, 30, 60 on most models).
        timeout_s: how long `read` waits for a frame set [s].
        first_frame_timeout_s: how long the first `read` after `start` waits [s].
    """

    device = "RealSense"

    def __init__(
        self,
        serial: str | None = None,
        *,
        width: int = 640,
        height: int = 480,
        fps: int = 30,
        timeout_s: float = 1.0,
        first_frame_timeout_s: float = SDK_TIMEOUT_S,
    ) -> None:
        super().__init__(
            width=width,
            height=height,
            fps=fps,
            timeout_s=timeout_s,
            first_frame_timeout_s=first_frame_timeout_s,
        )
        self.serial = serial
        self._depth_scale = 0.001

    def _start(self) -> None:
        rs = _import_rs()
        devices = rs.context().query_devices()
        if len(devices) == 0:
            raise HardwareError(
                "no RealSense device connected (check the USB 3 cable and udev rules)"
            )
        config = rs.config()
        if self.serial:
            config.enable_device(self.serial)
        config.enable_stream(rs.stream.color, self.width, self.height, rs.format.rgb8, self.fps)
        config.enable_stream(rs.stream.depth, self.width, self.height, rs.format.z16, self.fps)
        pipeline = rs.pipeline()
        try:
            profile = pipeline.start(config)
        except RuntimeError as e:
            raise HardwareError(
                f"RealSense failed to start {self.width}x{self.height}@{self.fps}: {e}"
            ) from None
        self._pipeline = pipeline  # streaming: from here on `_stop` must release it
        self._depth_scale = float(profile.get_device().first_depth_sensor().get_depth_scale())
        color_profile = profile.get_stream(rs.stream.color).as_video_stream_profile()
        # After aligning depth to colour, both images share the colour stream's intrinsics.
        self._intrinsics = intrinsics_from_rs(color_profile.get_intrinsics())
        self._align = rs.align(rs.stream.color)

    def _wait_frame(self, timeout_s: float) -> CameraFrame:
        try:
            frames = self._pipeline.wait_for_frames(max(1, round(timeout_s * 1000)))
        except RuntimeError as e:
            if _TIMEOUT_MESSAGE in str(e):
                raise FrameTimeoutError(
                    f"RealSense delivered no frame set in {timeout_s:g} s ({e})"
                ) from None
            raise HardwareError(f"RealSense stream failed: {e}") from None
        t = time.monotonic()
        aligned = self._align.process(frames)
        color_frame = aligned.get_color_frame()
        depth_frame = aligned.get_depth_frame()
        if not color_frame or not depth_frame:
            raise HardwareError("RealSense frame set lacks colour or depth")
        color = np.ascontiguousarray(np.asanyarray(color_frame.get_data()), dtype=np.uint8)
        raw = np.asanyarray(depth_frame.get_data())
        depth = raw.astype(np.float32) * np.float32(self._depth_scale)
        K = self.intrinsics
        if color.shape[:2] != (K.height, K.width) or depth.shape != (K.height, K.width):
            raise HardwareError(
                f"RealSense colour {color.shape[1]}x{color.shape[0]} px and aligned depth "
                f"{depth.shape[1]}x{depth.shape[0]} px, intrinsics for {K.width}x{K.height} px"
            )
        return CameraFrame(timestamp_s=t, color=color, depth_m=depth, intrinsics=self.intrinsics)
