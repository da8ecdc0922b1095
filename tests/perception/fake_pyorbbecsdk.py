"""A stand-in for the `pyorbbecsdk` module (pyorbbecsdk2 2.1.2 over libOrbbecSDK 2.x) at the
level `OrbbecCamera` uses it, faithful to what the SDK does.

Mirrors (github.com/orbbec/pyorbbecsdk, src/pyorbbecsdk/):
- stream_profile.cpp: `StreamProfileList.get_video_stream_profile(w, h, format, fps)` returns
  the matching VideoStreamProfile (0 matches any value, as OB_WIDTH_ANY etc. do) or raises
  OBError; `get_default_video_stream_profile()` is the list's first profile.
- pipeline.cpp: `wait_for_frames(timeout_ms)` returns the FrameSet, or None when none
  arrived in time; `get_camera_param()` gives OBCameraParam (rgb_intrinsic, rgb_distortion);
  error.cpp: SDK errors are `OBError`.
- frame.cpp: `get_data()` is a 1-D uint8 numpy array (a copy); FrameSet.get_color_frame() /
  get_depth_frame() return None for a missing stream; a Frame's `as_frame_set()`; DepthFrame
  `get_depth_scale()` [mm per unit] (stubs/pyorbbecsdk.pyi of the 2.x bindings).
- types.cpp: the OBFormat names (YUYV and YUY2 are distinct values).

The colour sensor offers `color_profiles` (default: RGB at 64x48 and 640x480, then an MJPG
one; the first is the default profile, as on a device whose first profile is not RGB when
`default_format` is given). Frame sets arrive in virtual time: each takes the next of
`arrival_ms` (then 1000 / fps); a shorter wait returns None and the remainder carries over.
Depth comes at half the colour size; `AlignFilter` maps it to colour pixels by scaling.
"""

from __future__ import annotations

import types
from collections import deque
from enum import Enum

import cv2
import numpy as np

from tests.perception.fake_pyrealsense2 import color_image, depth_raw


class OBError(Exception):
    pass


OBFormat = Enum(
    "OBFormat",
    "UNKNOWN_FORMAT YUYV YUY2 UYVY NV12 NV21 MJPG H264 H265 Y16 Y8 Y10 Y11 Y12 GRAY HEVC I420 "
    "ACCEL GYRO POINT RGB_POINT RLE RGB BGR Y14 BGRA COMPRESSED RVL Z16 YV12 BA81 RGBA",
)
OBSensorType = Enum("OBSensorType", "COLOR_SENSOR DEPTH_SENSOR")
OBStreamType = Enum("OBStreamType", "COLOR_STREAM DEPTH_STREAM")


def encode(rgb: np.ndarray, fmt: OBFormat) -> np.ndarray:
    """`rgb` (h, w, 3) in `fmt`'s bytes, as a camera would send it: (n,) uint8."""
    bgr = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
    name = fmt.name
    if name == "RGB":
        out = rgb
    elif name == "BGR":
        out = bgr
    elif name == "BGRA":
        out = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGRA)
    elif name == "RGBA":
        out = cv2.cvtColor(rgb, cv2.COLOR_RGB2RGBA)
    elif name == "MJPG":
        out = cv2.imencode(".png", bgr)[1]  # lossless, so the test can compare exactly
    elif name == "I420":
        out = cv2.cvtColor(bgr, cv2.COLOR_BGR2YUV_I420)
    elif name in ("NV12", "NV21", "YUYV", "YUY2", "UYVY"):
        # From OpenCV's own I420 encoder, so the colour conventions match its decoders.
        i420 = cv2.cvtColor(bgr, cv2.COLOR_BGR2YUV_I420)
        h, w = rgb.shape[:2]
        y = i420[:h]
        u = i420[h : h + h // 4].reshape(h // 2, w // 2)
        v = i420[h + h // 4 :].reshape(h // 2, w // 2)
        if name in ("NV12", "NV21"):
            uv = np.stack([u, v] if name == "NV12" else [v, u], axis=2).reshape(h // 2, w)
            out = np.concatenate([y, uv])
        else:  # 4:2:2, two pixels in four bytes; chroma rows repeated
            u, v = np.repeat(u, 2, axis=0), np.repeat(v, 2, axis=0)
            y0, y1 = y[:, 0::2], y[:, 1::2]
            order = (u, y0, v, y1) if name == "UYVY" else (y0, u, y1, v)
            out = np.stack(order, axis=2)
    else:  # a format a camera may offer that nothing here encodes (H264, Y16, ...)
        out = np.zeros(rgb.shape[0] * rgb.shape[1] * 2, np.uint8)
    return np.ascontiguousarray(out).reshape(-1).copy()


def make(
    *,
    no_device: bool = False,
    color_profiles: tuple[tuple[int, int, str, int], ...] = (
        (64, 48, "RGB", 30),
        (640, 480, "RGB", 30),
        (1280, 720, "MJPG", 30),
    ),
    default_format: str | None = None,
    arrival_ms: tuple[float, ...] = (),
    camera_param_error: bool = False,
) -> types.ModuleType:
    """A fake `pyorbbecsdk` module. `default_format`: put a 64x48 profile of that format
    first (the device's default). The module records `waits`, `starts`, `stops` and
    `enabled` (the profiles of the last start)."""
    ob = types.ModuleType("pyorbbecsdk")
    ob.OBError, ob.OBFormat, ob.OBSensorType, ob.OBStreamType = (
        OBError,
        OBFormat,
        OBSensorType,
        OBStreamType,
    )
    ob.waits, ob.starts, ob.stops, ob.enabled = [], 0, 0, []

    class VideoStreamProfile:
        def __init__(self, w: int, h: int, fmt: OBFormat, fps: int) -> None:
            self._w, self._h, self._fmt, self._fps = w, h, fmt, fps

        def get_width(self) -> int:
            return self._w

        def get_height(self) -> int:
            return self._h

        def get_format(self) -> OBFormat:
            return self._fmt

        def get_fps(self) -> int:
            return self._fps

        def __repr__(self) -> str:
            return f"{self._w}x{self._h}@{self._fps}@{self._fmt.name}"

    class StreamProfileList:
        def __init__(self, profiles: list[VideoStreamProfile]) -> None:
            self._profiles = profiles

        def get_count(self) -> int:
            return len(self._profiles)

        __len__ = get_count

        def get_video_stream_profile(
            self, width: int, height: int, format: OBFormat, fps: int
        ) -> VideoStreamProfile:
            for p in self._profiles:
                if all(
                    want in (0, have) if isinstance(want, int) else want == have
                    for want, have in (
                        (width, p._w),
                        (height, p._h),
                        (format, p._fmt),
                        (fps, p._fps),
                    )
                ):
                    return p
            raise OBError("Invalid input, No matched video stream profile found!")

        def get_default_video_stream_profile(self) -> VideoStreamProfile:
            return self._profiles[0]

    colors = [VideoStreamProfile(w, h, OBFormat[f], fps) for w, h, f, fps in color_profiles]
    if default_format is not None:
        colors.insert(0, VideoStreamProfile(64, 48, OBFormat[default_format], 30))

    class Frame:
        def __init__(self, fmt: OBFormat, w: int, h: int, data: np.ndarray) -> None:
            self._fmt, self._w, self._h, self._data = fmt, w, h, data

        def get_format(self) -> OBFormat:
            return self._fmt

        def get_width(self) -> int:
            return self._w

        def get_height(self) -> int:
            return self._h

        def get_data(self) -> np.ndarray:
            return self._data.copy()

        def as_frame_set(self) -> FrameSet:
            if not isinstance(self, FrameSet):
                raise OBError("frame is not a frame set")
            return self

    class ColorFrame(Frame):
        pass

    class DepthFrame(Frame):
        def get_depth_scale(self) -> float:
            return 0.5  # mm per unit

    class FrameSet(Frame):
        def __init__(self, color: ColorFrame | None, depth: DepthFrame | None) -> None:
            super().__init__(OBFormat.UNKNOWN_FORMAT, 0, 0, np.zeros(0, np.uint8))
            self._color, self._depth = color, depth

        def get_frame_count(self) -> int:
            return (self._color is not None) + (self._depth is not None)

        def get_color_frame(self) -> ColorFrame | None:
            return self._color

        def get_depth_frame(self) -> DepthFrame | None:
            return self._depth

    class Config:
        def __init__(self) -> None:
            self.profiles: list[VideoStreamProfile] = []

        def enable_stream(self, profile: VideoStreamProfile) -> None:
            if not isinstance(profile, VideoStreamProfile):
                raise TypeError("enable_stream(): incompatible function arguments")
            self.profiles.append(profile)

    class Pipeline:
        def __init__(self) -> None:
            if no_device:
                raise OBError("No device found, fail to create pipeline!")
            self._color: VideoStreamProfile | None = None
            self._pending = deque(arrival_ms)
            self._waited_ms = 0.0

        def get_stream_profile_list(self, sensor: OBSensorType) -> StreamProfileList:
            if sensor is OBSensorType.COLOR_SENSOR:
                return StreamProfileList(colors)
            return StreamProfileList([VideoStreamProfile(320, 288, OBFormat.Y16, 30)])

        def start(self, config: Config) -> None:
            color = [p for p in config.profiles if p in colors]
            if not color:
                raise OBError("no colour stream enabled")
            self._color = color[0]
            ob.enabled = list(config.profiles)
            ob.starts += 1

        def stop(self) -> None:
            # The SDK's stop() on a stopped pipeline does nothing (Pipeline's destructor
            # calls it too).
            if self._color is not None:
                ob.stops += 1
            self._color = None

        def get_camera_param(self) -> types.SimpleNamespace:
            if camera_param_error:
                raise OBError("get camera param failed")
            p = self._color
            assert p is not None, "get_camera_param before start"
            intr = types.SimpleNamespace(
                width=p._w, height=p._h, fx=0.8 * p._w, fy=0.81 * p._w, cx=p._w / 2, cy=p._h / 2
            )
            dist = types.SimpleNamespace(
                k1=0.1, k2=-0.2, k3=0.05, k4=0.01, k5=-0.02, k6=0.03, p1=0.001, p2=-0.002
            )
            return types.SimpleNamespace(rgb_intrinsic=intr, rgb_distortion=dist)

        def wait_for_frames(self, timeout_ms: int) -> FrameSet | None:
            p = self._color
            if p is None:
                raise OBError("pipeline not started")
            ob.waits.append(timeout_ms)
            needed = (self._pending[0] if self._pending else 1000.0 / p._fps) - self._waited_ms
            if needed > timeout_ms:
                self._waited_ms += timeout_ms
                return None
            if self._pending:
                self._pending.popleft()
            self._waited_ms = 0.0
            color = ColorFrame(p._fmt, p._w, p._h, encode(color_image(p._w, p._h), p._fmt))
            raw = depth_raw(p._w // 2, p._h // 2)
            depth = DepthFrame(OBFormat.Y16, p._w // 2, p._h // 2, raw.view(np.uint8).reshape(-1))
            return FrameSet(color, depth)

    class AlignFilter:
        def __init__(self, align_to_stream: OBStreamType) -> None:
            self._to = align_to_stream

        def process(self, frames: Frame) -> Frame | None:
            if not isinstance(frames, FrameSet):
                raise TypeError("process(): incompatible function arguments")
            color, depth = frames.get_color_frame(), frames.get_depth_frame()
            if color is None or depth is None or self._to is not OBStreamType.COLOR_STREAM:
                return None
            raw = np.frombuffer(depth.get_data(), np.uint16).reshape(depth._h, depth._w)
            rows = np.arange(color._h) * depth._h // color._h
            cols = np.arange(color._w) * depth._w // color._w
            aligned = np.ascontiguousarray(raw[rows[:, None], cols[None, :]])
            d = DepthFrame(OBFormat.Y16, color._w, color._h, aligned.view(np.uint8).reshape(-1))
            return FrameSet(color, d)

    ob.VideoStreamProfile, ob.StreamProfileList, ob.Config = (
        VideoStreamProfile,
        StreamProfileList,
        Config,
    )
    ob.Frame, ob.ColorFrame, ob.DepthFrame, ob.FrameSet = Frame, ColorFrame, DepthFrame, FrameSet
    ob.Pipeline, ob.AlignFilter = Pipeline, AlignFilter
    return ob
