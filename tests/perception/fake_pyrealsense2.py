"""A stand-in for the `pyrealsense2` module (2.59.1) at the level `RealSenseCamera` uses it,
faithful to what the SDK does, so the adapter meets on first contact what a camera gives.

Mirrors (librealsense 2.59.1):
- wrappers/python/pyrs_pipeline.cpp: `pipeline.start(config)` returns a pipeline_profile;
  `wait_for_frames(timeout_ms=5000)` returns a composite frame (frame set).
- src/pipeline/pipeline.cpp: `wait_for_frames` raises RuntimeError("Frame didn't arrive
  within N") on a timeout; start() twice raises "start() cannot be called before stop()";
  stop() and wait_for_frames() before start() raise as there.
- wrappers/python/pyrs_processing.cpp: `rs.align(rs.stream.color).process(frames)` takes a
  frame set (pybind11 raises TypeError for anything else) and returns a new frame set whose
  depth has the colour stream's size. pyrs_frame.cpp: an empty frame is falsy; `get_data()`
  is a buffer (not an ndarray) that numpy reads with the stream's shape and dtype.

Frames arrive in virtual time, never by sleeping: each frame set takes the next of
`arrival_ms` (then 1000 / fps) to arrive; a wait shorter than that raises the SDK's timeout
and the remainder carries over to the next wait. Depth comes at half the colour resolution;
`align` maps it to colour pixels by scaling (the fake's depth and colour lenses share their
optical axis and field of view; librealsense reprojects each depth pixel through
rs2_deproject_pixel_to_point, the extrinsics and rs2_project_point_to_pixel).
"""

from __future__ import annotations

import types
from collections import deque
from enum import Enum

import numpy as np


class stream(Enum):  # noqa: N801 - pyrealsense2's names
    depth = 1
    color = 2


class format(Enum):  # noqa: N801
    z16 = 1
    rgb8 = 5


class distortion(Enum):  # noqa: N801
    none = 0
    modified_brown_conrady = 1
    inverse_brown_conrady = 2
    ftheta = 3
    brown_conrady = 4
    kannala_brandt4 = 5


def color_image(w: int, h: int) -> np.ndarray:
    """The fake's colour image: a red ramp along u (catches RGB/BGR swaps), green along v."""
    img = np.zeros((h, w, 3), np.uint8)
    img[:, :, 0] = (np.arange(w) % 256).astype(np.uint8)[None, :]
    img[:, :, 1] = (np.arange(h) % 256).astype(np.uint8)[:, None]
    return img


def depth_raw(w: int, h: int) -> np.ndarray:
    """The fake's raw depth at the depth stream's size: 800 + column index, a hole at (0, 0)."""
    raw = np.broadcast_to(800 + np.arange(w, dtype=np.uint16)[None, :], (h, w)).copy()
    raw[0, 0] = 0
    return raw


def make(
    *,
    devices: int = 1,
    depth_scale: float = 0.001,
    model: str = "inverse_brown_conrady",
    coeffs: tuple[float, ...] = (0.01, -0.02, 0.0, 0.0, 0.003),
    modes: tuple[tuple[int, int, int], ...] = ((64, 48, 15), (64, 48, 30), (640, 480, 30)),
    arrival_ms: tuple[float, ...] = (),
) -> types.ModuleType:
    """A fake `pyrealsense2` module. `modes`: the (width, height, fps) the device offers;
    `arrival_ms`: how long each frame set takes to arrive, in order. The module records
    `waits` (each wait_for_frames timeout [ms]), `starts`, `stops` and `last_config`."""
    rs = types.ModuleType("pyrealsense2")
    rs.stream, rs.format, rs.distortion = stream, format, distortion
    rs.waits, rs.starts, rs.stops, rs.last_config = [], 0, 0, None

    class frame:  # noqa: N801
        def __init__(self, data: np.ndarray | None = None, number: int = 0) -> None:
            self._data = data
            self._number = number

        def __bool__(self) -> bool:
            return self._data is not None

        def get_data(self) -> memoryview:
            if self._data is None:
                raise RuntimeError('null pointer passed for argument "frame_ref"')
            return memoryview(self._data)

        def get_width(self) -> int:
            return 0 if self._data is None else int(self._data.shape[1])

        def get_height(self) -> int:
            return 0 if self._data is None else int(self._data.shape[0])

        def get_frame_number(self) -> int:
            return self._number

    class composite_frame(frame):  # noqa: N801
        def __init__(self, color: frame, depth: frame) -> None:
            super().__init__(np.zeros(0), color.get_frame_number())
            self._frames = {stream.color: color, stream.depth: depth}

        def get_color_frame(self) -> frame:
            return self._frames[stream.color]

        def get_depth_frame(self) -> frame:
            return self._frames[stream.depth]

        def size(self) -> int:
            return sum(bool(f) for f in self._frames.values())

        __len__ = size

    class intrinsics:  # noqa: N801
        def __init__(self, w: int, h: int) -> None:
            self.width, self.height = w, h
            self.fx, self.fy = 0.78 * w, 0.79 * w
            self.ppx, self.ppy = (w - 1) / 2 - 0.3, (h - 1) / 2 + 0.4
            self.model = distortion[model]
            self.coeffs = list(coeffs)

    class config:  # noqa: N801
        def __init__(self) -> None:
            self.streams: dict[stream, tuple[int, int, format, int]] = {}
            self.device: str | None = None

        def enable_stream(self, s: stream, w: int, h: int, fmt: format, fps: int) -> None:
            self.streams[s] = (w, h, fmt, fps)

        def enable_device(self, serial: str) -> None:
            self.device = serial

    class pipeline_profile:  # noqa: N801
        def __init__(self, w: int, h: int) -> None:
            self._w, self._h = w, h

        def get_device(self) -> types.SimpleNamespace:
            sensor = types.SimpleNamespace(get_depth_scale=lambda: depth_scale)
            return types.SimpleNamespace(first_depth_sensor=lambda: sensor)

        def get_stream(self, s: stream) -> types.SimpleNamespace:
            intr = intrinsics(self._w, self._h)
            if s is stream.depth:
                intr = intrinsics(self._w // 2, self._h // 2)
            video = types.SimpleNamespace(get_intrinsics=lambda: intr)
            return types.SimpleNamespace(as_video_stream_profile=lambda: video)

    class pipeline:  # noqa: N801
        def __init__(self) -> None:
            self._active: tuple[int, int, int] | None = None
            self._pending = deque(arrival_ms)
            self._waited_ms = 0.0
            self._number = 0

        def start(self, cfg: config) -> pipeline_profile:
            if self._active is not None:
                raise RuntimeError("start() cannot be called before stop()")
            w, h, fmt, fps = cfg.streams[stream.color]
            dw, dh, dfmt, dfps = cfg.streams[stream.depth]
            if (w, h, fps) not in modes or (dw, dh, dfps) != (w, h, fps):
                raise RuntimeError("Couldn't resolve requests")
            if fmt is not format.rgb8 or dfmt is not format.z16:
                raise RuntimeError("Couldn't resolve requests")
            rs.last_config = cfg
            rs.starts += 1
            self._active = (w, h, fps)
            return pipeline_profile(w, h)

        def stop(self) -> None:
            if self._active is None:
                raise RuntimeError("stop() cannot be called before start()")
            self._active = None
            rs.stops += 1

        def wait_for_frames(self, timeout_ms: int = 5000) -> composite_frame:
            if self._active is None:
                raise RuntimeError("wait_for_frames cannot be called before start()")
            rs.waits.append(timeout_ms)
            w, h, fps = self._active
            needed = (self._pending[0] if self._pending else 1000.0 / fps) - self._waited_ms
            if needed > timeout_ms:
                self._waited_ms += timeout_ms
                raise RuntimeError(f"Frame didn't arrive within {timeout_ms}")
            if self._pending:
                self._pending.popleft()
            self._waited_ms = 0.0
            self._number += 1
            color = frame(color_image(w, h), self._number)
            depth = frame(depth_raw(w // 2, h // 2), self._number)
            return composite_frame(color, depth)

    class align:  # noqa: N801
        def __init__(self, align_to: stream) -> None:
            self._to = align_to

        def process(self, frames: composite_frame) -> composite_frame:
            if not isinstance(frames, composite_frame):
                raise TypeError(
                    "process(): incompatible function arguments. The following argument "
                    "types are supported:\n    1. (self: pyrealsense2.align, frames: "
                    f"pyrealsense2.composite_frame) -> pyrealsense2.composite_frame\n\n"
                    f"Invoked with: {type(frames).__name__}"
                )
            if self._to is not stream.color:
                raise RuntimeError("the fake aligns to colour only")
            color = frames.get_color_frame()
            raw = np.asarray(frames.get_depth_frame().get_data())
            rows = np.arange(color.get_height()) * raw.shape[0] // color.get_height()
            cols = np.arange(color.get_width()) * raw.shape[1] // color.get_width()
            aligned = frame(raw[rows[:, None], cols[None, :]], color.get_frame_number())
            return composite_frame(color, aligned)

    rs.frame, rs.composite_frame, rs.intrinsics = frame, composite_frame, intrinsics
    rs.config, rs.pipeline_profile, rs.pipeline, rs.align = (
        config,
        pipeline_profile,
        pipeline,
        align,
    )
    rs.context = lambda: types.SimpleNamespace(query_devices=lambda: [object()] * devices)
    return rs
