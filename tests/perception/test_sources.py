"""Camera adapters without hardware: the SDK modules are replaced by small fakes that behave
like pyrealsense2 / pyorbbecsdk at the level our adapters use; a webcam reads a video file."""

import sys
import types
from enum import Enum

import cv2
import numpy as np
import pytest

from unsnap.errors import ConfigError, HardwareError, MissingDependencyError
from unsnap.perception.sources import open_camera
from unsnap.perception.sources.orbbec import OrbbecCamera
from unsnap.perception.sources.realsense import RealSenseCamera
from unsnap.perception.sources.webcam import WebcamCamera

W, H = 64, 48


def _scene():
    color = np.zeros((H, W, 3), np.uint8)
    color[:, :, 0] = np.arange(W, dtype=np.uint8)[None, :]  # red ramp: catches RGB/BGR swaps
    raw = np.full((H, W), 800, np.uint16)
    raw[0, 0] = 0
    return color, raw


# ---------------------------------------------------------------- pyrealsense2 fake


def _fake_rs(devices=1, depth_scale=0.001, model="distortion.inverse_brown_conrady"):
    rs = types.ModuleType("pyrealsense2")
    color, raw = _scene()

    class _Frame:
        def __init__(self, data):
            self._d = data

        def get_data(self):
            return self._d

        def __bool__(self):
            return True

    class _Aligned:
        def get_color_frame(self):
            return _Frame(color)

        def get_depth_frame(self):
            return _Frame(raw)

    class _Intr:
        width, height, fx, fy, ppx, ppy = W, H, 50.0, 51.0, 31.2, 23.9
        coeffs = (0.01, -0.02, 0.0, 0.0, 0.003)

    _Intr.model = model

    class _Profile:
        def get_device(self):
            return types.SimpleNamespace(
                first_depth_sensor=lambda: types.SimpleNamespace(
                    get_depth_scale=lambda: depth_scale
                )
            )

        def get_stream(self, s):
            return types.SimpleNamespace(
                as_video_stream_profile=lambda: types.SimpleNamespace(
                    get_intrinsics=lambda: _Intr()
                )
            )

    class pipeline:  # noqa: N801 - pyrealsense2's names
        started = 0

        def start(self, cfg):
            type(self).started += 1
            rs.last_config = cfg
            return _Profile()

        def wait_for_frames(self, timeout_ms):
            return "frames"

        def stop(self):
            rs.stopped = True

    class config:  # noqa: N801
        def __init__(self):
            self.streams, self.device = [], None

        def enable_stream(self, *a):
            self.streams.append(a)

        def enable_device(self, serial):
            self.device = serial

    class align:  # noqa: N801
        def __init__(self, to):
            rs.aligned_to = to

        def process(self, frames):
            return _Aligned()

    rs.pipeline, rs.config, rs.align = pipeline, config, align
    rs.context = lambda: types.SimpleNamespace(query_devices=lambda: [object()] * devices)
    rs.stream = types.SimpleNamespace(color="color", depth="depth")
    rs.format = types.SimpleNamespace(rgb8="rgb8", z16="z16")
    rs.stopped = False
    return rs


def test_realsense_adapter_aligns_depth_and_converts_units(monkeypatch):
    rs = _fake_rs(depth_scale=0.00025)
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    with RealSenseCamera("123", width=W, height=H, fps=15) as cam:
        frame = cam.read()
    assert rs.aligned_to == "color" and rs.last_config.device == "123"
    assert rs.last_config.streams[0][1:] == (W, H, "rgb8", 15)
    assert frame.depth_m[1, 1] == pytest.approx(0.2) and frame.depth_m[0, 0] == 0.0
    np.testing.assert_array_equal(frame.color, _scene()[0])
    K = frame.intrinsics
    assert (K.cx, K.cy, K.model, K.coeffs[4]) == (31.2, 23.9, "inverse_brown_conrady", 0.003)
    assert rs.stopped


def test_realsense_without_a_device_or_sdk(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", _fake_rs(devices=0))
    with pytest.raises(HardwareError, match="no RealSense device"):
        RealSenseCamera().start()
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import fails
    with pytest.raises(MissingDependencyError, match=r"unsnap\[realsense\]"):
        RealSenseCamera().start()


# ---------------------------------------------------------------- pyorbbecsdk fake


def _fake_ob(no_device=False, fmt="RGB"):
    ob = types.ModuleType("pyorbbecsdk")
    color, raw = _scene()

    class OBFormat(Enum):
        RGB, BGR, MJPG, YUYV, UYVY, Y16 = range(6)

    class _Color:
        def get_width(self):
            return W

        def get_height(self):
            return H

        def get_format(self):
            return OBFormat[fmt]

        def get_data(self):
            if fmt == "BGR":
                return color[:, :, ::-1].copy().reshape(-1)
            if fmt == "MJPG":
                return cv2.imencode(".png", cv2.cvtColor(color, cv2.COLOR_RGB2BGR))[1].reshape(-1)
            return color.reshape(-1)

        def __bool__(self):
            return True

    class _Depth(_Color):
        def get_data(self):
            return raw.tobytes()

        def get_depth_scale(self):
            return 0.5  # mm per unit: 800 units = 0.4 m

    class _Set:
        def get_color_frame(self):
            return _Color()

        def get_depth_frame(self):
            return _Depth()

        def as_frame_set(self):
            return self

        def __bool__(self):
            return True

    class _Profiles:
        def get_video_stream_profile(self, *a):
            raise RuntimeError("not offered")

        def get_default_video_stream_profile(self):
            return "default"

    class Pipeline:
        def __init__(self):
            if no_device:
                raise RuntimeError("No device found")

        def get_stream_profile_list(self, sensor):
            return _Profiles()

        def start(self, cfg):
            ob.started = cfg

        def wait_for_frames(self, ms):
            return _Set()

        def get_camera_param(self):
            intr = types.SimpleNamespace(width=W, height=H, fx=52.0, fy=52.5, cx=32.1, cy=23.2)
            dist = types.SimpleNamespace(
                k1=0.1, k2=-0.2, k3=0.05, k4=0.01, k5=-0.02, k6=0.03, p1=0.001, p2=-0.002
            )
            return types.SimpleNamespace(rgb_intrinsic=intr, rgb_distortion=dist)

        def stop(self):
            ob.stopped = True

    class Config:
        def __init__(self):
            self.streams = []

        def enable_stream(self, p):
            self.streams.append(p)

    class AlignFilter:
        def __init__(self, align_to_stream):
            ob.aligned_to = align_to_stream

        def process(self, frames):
            return frames

    ob.Pipeline, ob.Config, ob.AlignFilter, ob.OBFormat = Pipeline, Config, AlignFilter, OBFormat
    ob.OBSensorType = types.SimpleNamespace(COLOR_SENSOR="color", DEPTH_SENSOR="depth")
    ob.OBStreamType = types.SimpleNamespace(COLOR_STREAM="COLOR_STREAM")
    return ob


@pytest.mark.parametrize("fmt", ["RGB", "BGR", "MJPG"])
def test_orbbec_adapter(monkeypatch, fmt):
    ob = _fake_ob(fmt=fmt)
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", ob)
    with OrbbecCamera(width=W, height=H) as cam:
        frame = cam.read()
    assert ob.aligned_to == "COLOR_STREAM" and ob.started.streams == ["default", "default"]
    np.testing.assert_array_equal(frame.color, _scene()[0])
    assert frame.depth_m[2, 2] == pytest.approx(0.4) and frame.depth_m[0, 0] == 0.0
    K = frame.intrinsics
    assert K.model == "brown_conrady" and K.coeffs == pytest.approx(
        (0.1, -0.2, 0.001, -0.002, 0.05, 0.01, -0.02, 0.03)
    )
    assert ob.stopped


def test_orbbec_without_a_device_or_sdk(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", _fake_ob(no_device=True))
    with pytest.raises(HardwareError, match="no Orbbec device"):
        OrbbecCamera().start()
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", None)
    with pytest.raises(MissingDependencyError, match=r"unsnap\[orbbec\]"):
        OrbbecCamera().start()


# ---------------------------------------------------------------- webcam on a video file


def test_webcam_source_reads_a_video_file(tmp_path):
    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, (W, H))
    color, _ = _scene()
    for _ in range(4):
        writer.write(cv2.cvtColor(color, cv2.COLOR_RGB2BGR))
    writer.release()
    cam = open_camera(f"webcam:{path}")
    assert isinstance(cam, WebcamCamera) and not cam.has_depth
    with cam:
        frames = list(cam.frames())
    assert len(frames) == 4 and frames[0].depth_m is None
    assert np.abs(frames[0].color.astype(int) - color.astype(int)).mean() < 6  # MJPG is lossy
    K = frames[0].intrinsics
    assert (K.width, K.height) == (W, H) and K.cx == (W - 1) / 2
    assert np.all(np.diff([f.timestamp_s for f in frames]) >= 0)


def test_webcam_that_cannot_open():
    with pytest.raises(HardwareError, match="cannot open"):
        WebcamCamera("/nonexistent/video.avi").start()


def test_unknown_specs_are_refused():
    with pytest.raises(ConfigError, match="unknown camera"):
        open_camera("kinect")
    with pytest.raises(ConfigError, match=r"MODEL\.xml:CAMERA"):
        open_camera("sim:model.xml")
