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
from unsnap.perception.camera import DeviceCamera
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics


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


def color_to_rgb(ob: Any, frame: Any) -> NDArray[np.uint8]:
    """An Orbbec colour frame in RGB, BGR, MJPG, YUYV or UYVY -> (h, w, 3) uint8 RGB."""
    w, h = int(frame.get_width()), int(frame.get_height())
    fmt = frame.get_format()
    data = np.asanyarray(frame.get_data(), dtype=np.uint8).reshape(-1)
    if fmt == ob.OBFormat.RGB:
        return np.ascontiguousarray(data.reshape(h, w, 3))
    if fmt == ob.OBFormat.BGR:
        return np.ascontiguousarray(data.reshape(h, w, 3)[:, :, ::-1])
    if fmt == ob.OBFormat.MJPG:
        bgr = cv2.imdecode(data, cv2.IMREAD_COLOR)
        if bgr is None:
            raise HardwareError("Orbbec delivered an undecodable MJPG frame")
        return np.ascontiguousarray(cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB))
    if fmt == ob.OBFormat.YUYV:
        return np.ascontiguousarray(cv2.cvtColor(data.reshape(h, w, 2), cv2.COLOR_YUV2RGB_YUYV))
    if fmt == ob.OBFormat.UYVY:
        return np.ascontiguousarray(cv2.cvtColor(data.reshape(h, w, 2), cv2.COLOR_YUV2RGB_UYVY))
    raise HardwareError(f"Orbbec colour format {fmt} is not supported; configure RGB or MJPG")


class OrbbecCamera(DeviceCamera):
    """Orbbec colour + depth, depth aligned to colour.

    Args:
        width, height, fps: requested colour profile; if the device lacks it, its default
            colour profile is used and `intrinsics` reports what was chosen.
        timeout_s: how long `read` waits for a frame set [s].
    """

    device = "Orbbec"

    def __init__(
        self, *, width: int = 640, height: int = 480, fps: int = 30, timeout_s: float = 1.0
    ) -> None:
        super().__init__(width=width, height=height, fps=fps, timeout_s=timeout_s)
        self._ob: Any = None
        self._pipeline: Any = None
        self._align: Any = None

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
            except Exception:
                color_profile = colors.get_default_video_stream_profile()
            depth_profile = pipeline.get_stream_profile_list(
                ob.OBSensorType.DEPTH_SENSOR
            ).get_default_video_stream_profile()
            config.enable_stream(color_profile)
            config.enable_stream(depth_profile)
            pipeline.start(config)
        except Exception as e:
            raise HardwareError(f"Orbbec failed to start colour + depth streams: {e}") from None
        param = pipeline.get_camera_param()
        self._intrinsics = intrinsics_from_ob(param.rgb_intrinsic, param.rgb_distortion)
        self._align = ob.AlignFilter(align_to_stream=ob.OBStreamType.COLOR_STREAM)
        self._ob = ob
        self._pipeline = pipeline

    def _stop(self) -> None:
        if self._pipeline is not None:
            try:
                self._pipeline.stop()
            finally:
                self._pipeline = None

    def _read(self) -> CameraFrame | None:
        deadline = time.monotonic() + self.timeout_s
        while True:
            frames = self._pipeline.wait_for_frames(max(1, int(self.timeout_s * 1000)))
            t = time.monotonic()
            if frames is not None and frames.get_color_frame() and frames.get_depth_frame():
                aligned = self._align.process(frames)
                if aligned:
                    aligned = aligned.as_frame_set()
                    color_frame = aligned.get_color_frame()
                    depth_frame = aligned.get_depth_frame()
                    if color_frame and depth_frame:
                        break
            if t > deadline:
                raise HardwareError(
                    f"Orbbec delivered no aligned frame set in {self.timeout_s:g} s"
                )
        color = color_to_rgb(self._ob, color_frame)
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
