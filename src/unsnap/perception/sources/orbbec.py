"""Orbbec Femto Mega / Femto Bolt / Astra and other Orbbec cameras through `pyorbbecsdk`,
depth aligned to colour by the SDK's `AlignFilter` (software D2C).

`pyorbbecsdk` (published for SDK v2 as ``pyorbbecsdk2``) is an optional extra
(``pip install 'unsnap[orbbec]'``), imported only when the camera starts.
"""

from __future__ import annotations

import time
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from unsnap.errors import HardwareError, MissingDependencyError
from unsnap.perception.camera import DeviceCamera, FrameTimeoutError
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics

_PACKED: dict[str, tuple[int, int | None]] = {
    # OBFormat name: (bytes per pixel, cv2 conversion to RGB; None: already RGB)
    "RGB": (3, None),
    "BGR": (3, cv2.COLOR_BGR2RGB),
    "RGBA": (4, cv2.COLOR_RGBA2RGB),
    "BGRA": (4, cv2.COLOR_BGRA2RGB),
    "YUYV": (2, cv2.COLOR_YUV2RGB_YUYV),
    "YUY2": (2, cv2.COLOR_YUV2RGB_YUY2),  # the same bytes as YUYV, a distinct OBFormat
    "UYVY": (2, cv2.COLOR_YUV2RGB_UYVY),
}
_PLANAR_420: dict[str, int] = {
    # 4:2:0 formats: a full-size Y plane, then chroma at half size (h * 3/2 rows of w bytes)
    "NV12": cv2.COLOR_YUV2RGB_NV12,
    "NV21": cv2.COLOR_YUV2RGB_NV21,
    "I420": cv2.COLOR_YUV2RGB_I420,
}
COLOR_FORMATS: tuple[str, ...] = ("MJPG", *_PACKED, *_PLANAR_420)
"""The colour formats `color_to_rgb` converts (OBFormat names)."""


def _import_ob() -> Any:
    try:
        import pyorbbecsdk as ob
    except ImportError:
        raise MissingDependencyError("pyorbbecsdk", "orbbec", "The Orbbec camera source") from None
    return ob


def intrinsics_from_ob(intr: Any, dist: Any) -> CameraIntrinsics:
    """`OBCameraIntrinsic` + `OBCameraDistortion` -> `CameraIntrinsics`.

    Orbbec's radial k1..k6 and tangential p1, p2 are OpenCV's rational model, reordered to
    OpenCV's (k1, k2, p1, p2, k3, k4, k5, k6).
    """
    coeffs = tuple(
        float(getattr(dist, k)) for k in ("k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6")
    )
    return CameraIntrinsics(
        width=int(intr.width),
        height=int(intr.height),
        fx=float(intr.fx),
        fy=float(intr.fy),
        cx=float(intr.cx),
        cy=float(intr.cy),
        model="brown_conrady",
        coeffs=coeffs,
    )


def _format_name(fmt: Any) -> str:
    return str(getattr(fmt, "name", fmt)).split(".")[-1]


def color_to_rgb(frame: Any) -> NDArray[np.uint8]:
    """An Orbbec colour frame -> (h, w, 3) uint8 RGB, for every format in `COLOR_FORMATS`;
    `HardwareError` naming the format for any other, or for data of the wrong size."""
    w, h = int(frame.get_width()), int(frame.get_height())
    name = _format_name(frame.get_format())
    data = np.asanyarray(frame.get_data(), dtype=np.uint8).reshape(-1)
    if name == "MJPG":
        bgr = cv2.imdecode(data, cv2.IMREAD_COLOR)
        if bgr is None:
            raise HardwareError("Orbbec delivered an undecodable MJPG frame")
        return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    if name in _PACKED:
        channels, code = _PACKED[name]
        shape: tuple[int, ...] = (h, w, channels)
    elif name in _PLANAR_420:
        code, shape = _PLANAR_420[name], (h * 3 // 2, w)
        if w % 2 or h % 2:
            raise HardwareError(f"Orbbec {name} frame of odd size {w}x{h} px")
    else:
        raise HardwareError(
            f"Orbbec colour format {name} is not supported (supported: "
            f"{', '.join(COLOR_FORMATS)}); configure an RGB or MJPG colour profile"
        )
    if data.size != int(np.prod(shape)):
        raise HardwareError(
            f"Orbbec {name} frame of {w}x{h} px has {data.size} bytes, expected {np.prod(shape)}"
        )
    img = data.reshape(shape)
    return np.ascontiguousarray(img if code is None else cv2.cvtColor(img, code))


class OrbbecCamera(DeviceCamera):
    """Orbbec colour + depth, depth aligned to colour.

    Keyword arguments as `DeviceCamera`'s: width, height, fps are the requested colour
    profile (RGB); if the device lacks it, its default colour profile is used (any format in
    `COLOR_FORMATS`) and `intrinsics` reports what was chosen.
    """

    device = "Orbbec"

    def _start(self) -> None:
        ob = _import_ob()
        try:
            pipeline = ob.Pipeline()
        except Exception as e:  # the SDK raises its own OBError when no device is found
            raise HardwareError(f"no Orbbec device available: {e}") from None
        config = ob.Config()
        try:
            colors = pipeline.get_stream_profile_list(ob.OBSensorType.COLOR_SENSOR)
            try:
                color_profile = colors.get_video_stream_profile(
                    self.width, self.height, ob.OBFormat.RGB, self.fps
                )
            except Exception:  # OBError: no such profile
                color_profile = colors.get_default_video_stream_profile()
            depth_profile = pipeline.get_stream_profile_list(
                ob.OBSensorType.DEPTH_SENSOR
            ).get_default_video_stream_profile()
            config.enable_stream(color_profile)
            config.enable_stream(depth_profile)
            pipeline.start(config)
        except Exception as e:
            raise HardwareError(f"Orbbec failed to start colour + depth streams: {e}") from None
        self._pipeline = pipeline  # streaming: from here on `_stop` must release it
        try:
            param = pipeline.get_camera_param()
        except Exception as e:
            raise HardwareError(f"Orbbec gave no camera parameters: {e}") from None
        self._intrinsics = intrinsics_from_ob(param.rgb_intrinsic, param.rgb_distortion)
        self._align = ob.AlignFilter(align_to_stream=ob.OBStreamType.COLOR_STREAM)

    def _wait_frame(self, timeout_s: float) -> CameraFrame:
        # pyorbbecsdk returns None once the whole wait passed without a frame set. One that
        # lacks a stream or fails to align is skipped while time is left.
        deadline = time.monotonic() + timeout_s
        while True:
            left_ms = max(1, round((deadline - time.monotonic()) * 1000))
            frames = self._pipeline.wait_for_frames(left_ms)
            t = time.monotonic()
            if frames is None:
                raise FrameTimeoutError(f"Orbbec delivered no frame set in {timeout_s:g} s")
            if frames.get_color_frame() and frames.get_depth_frame():
                aligned = self._align.process(frames)
                if aligned:
                    aligned = aligned.as_frame_set()
                    color_frame = aligned.get_color_frame()
                    depth_frame = aligned.get_depth_frame()
                    if color_frame and depth_frame:
                        break
            if t >= deadline:
                raise FrameTimeoutError(
                    f"Orbbec delivered no complete aligned frame set in {timeout_s:g} s"
                )
        color = color_to_rgb(color_frame)
        h, w = int(depth_frame.get_height()), int(depth_frame.get_width())
        raw = np.frombuffer(depth_frame.get_data(), dtype=np.uint16).reshape(h, w)
        # Orbbec depth is uint16 times get_depth_scale() in millimetres.
        depth = raw.astype(np.float32) * np.float32(float(depth_frame.get_depth_scale()) * 1e-3)
        if (w, h) != (self.intrinsics.width, self.intrinsics.height):
            raise HardwareError(
                f"aligned depth is {w}x{h} px, colour intrinsics are for "
                f"{self.intrinsics.width}x{self.intrinsics.height} px"
            )
        return CameraFrame(timestamp_s=t, color=color, depth_m=depth, intrinsics=self.intrinsics)
