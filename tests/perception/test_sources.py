"""Camera adapters without hardware: the SDK modules are replaced by fakes faithful to
pyrealsense2 / pyorbbecsdk at the level our adapters use (tests/perception/fake_*.py cite the
SDK sources they mirror); a webcam reads a video file."""

import sys

import cv2
import numpy as np
import pytest

from tests.perception import fake_pyorbbecsdk as fake_ob
from tests.perception import fake_pyrealsense2 as fake_rs
from unsnap.errors import ConfigError, HardwareError, MissingDependencyError
from unsnap.perception.camera import FrameTimeoutError
from unsnap.perception.sources import open_camera
from unsnap.perception.sources.orbbec import COLOR_FORMATS, OrbbecCamera
from unsnap.perception.sources.realsense import RealSenseCamera
from unsnap.perception.sources.webcam import WebcamCamera

W, H = 64, 48


def _scene():
    return fake_rs.color_image(W, H), fake_rs.depth_raw(W // 2, H // 2)


def _aligned_depth_m(scale_m):
    """What aligning the fakes' half-size depth to colour gives [m], hole included."""
    raw = fake_rs.depth_raw(W // 2, H // 2)
    return raw[np.arange(H)[:, None] // 2, np.arange(W)[None, :] // 2] * np.float32(scale_m)


# ---------------------------------------------------------------- pyrealsense2


def test_realsense_adapter_aligns_depth_and_converts_units(monkeypatch):
    rs = fake_rs.make(depth_scale=0.00025)
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    with RealSenseCamera("123", width=W, height=H, fps=15) as cam:
        frame = cam.read()
        cam.read()
    assert rs.last_config.device == "123"
    assert rs.last_config.streams[rs.stream.color] == (W, H, rs.format.rgb8, 15)
    assert frame.depth_m.shape == (H, W)  # aligned to colour by rs.align, from half size
    np.testing.assert_allclose(frame.depth_m, _aligned_depth_m(0.00025))
    assert frame.depth_m[0, 0] == 0.0  # a hole reads as 0
    np.testing.assert_array_equal(frame.color, _scene()[0])
    K = frame.intrinsics
    assert (K.width, K.height, K.model, K.coeffs[4]) == (W, H, "inverse_brown_conrady", 0.003)
    assert rs.waits == [5000, 1000]  # the SDK's 5 s for the first frame set, then 1 s
    assert rs.starts == rs.stops == 1


def test_realsense_first_frame_may_take_seconds_and_a_late_one_times_out(monkeypatch):
    rs = fake_rs.make(arrival_ms=(3000, 33, 2500))
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)
    with RealSenseCamera(width=W, height=H) as cam:
        assert cam.read() is not None  # 3 s: within the first frame's 5 s
        assert cam.read() is not None
        for _ in range(2):  # 2.5 s: two 1 s waits time out...
            with pytest.raises(FrameTimeoutError, match="Frame didn't arrive within 1000"):
                cam.read()
        assert cam.read() is not None  # ...and the stream goes on
    assert rs.waits == [5000, 1000, 1000, 1000, 1000]


def test_realsense_releases_the_pipeline_when_start_fails_part_way(monkeypatch):
    rs = fake_rs.make()
    monkeypatch.setitem(sys.modules, "pyrealsense2", rs)

    def unplugged(self):
        raise RuntimeError("No device connected")

    monkeypatch.setattr(rs.pipeline_profile, "get_device", unplugged)
    cam = RealSenseCamera(width=W, height=H)
    with pytest.raises(RuntimeError, match="No device connected"):
        cam.start()
    assert not cam.started and rs.starts == rs.stops == 1


def test_realsense_refuses_a_mode_it_does_not_offer_and_bad_timeouts(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", fake_rs.make())
    with pytest.raises(HardwareError, match="failed to start 320x240@30: Couldn't resolve"):
        RealSenseCamera(width=320, height=240).start()
    with pytest.raises(ConfigError, match="timeout_s"):
        RealSenseCamera(timeout_s=0.0)
    with pytest.raises(ConfigError, match="first_frame_timeout_s"):
        RealSenseCamera(first_frame_timeout_s=100.0)


def test_realsense_without_a_device_or_sdk(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyrealsense2", fake_rs.make(devices=0))
    with pytest.raises(HardwareError, match="no RealSense device"):
        RealSenseCamera().start()
    monkeypatch.setitem(sys.modules, "pyrealsense2", None)  # import fails
    with pytest.raises(MissingDependencyError, match=r"unsnap\[realsense\]"):
        RealSenseCamera().start()


# ---------------------------------------------------------------- pyorbbecsdk


def _check_orbbec_frame(frame, *, exact=True):
    color = _scene()[0]
    if exact:
        np.testing.assert_array_equal(frame.color, color)
    else:  # 4:2:2 / 4:2:0 chroma subsampling and YUV rounding
        err = np.abs(frame.color.astype(int) - color.astype(int))
        assert err.mean() < 3.0 and frame.color.shape == color.shape
    np.testing.assert_allclose(frame.depth_m, _aligned_depth_m(0.5e-3))  # 0.5 mm units
    K = frame.intrinsics
    assert K.model == "brown_conrady" and K.coeffs == pytest.approx(
        (0.1, -0.2, 0.001, -0.002, 0.05, 0.01, -0.02, 0.03)
    )


def test_orbbec_adapter_takes_the_rgb_profile_a_camera_offers(monkeypatch):
    ob = fake_ob.make()
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", ob)
    with OrbbecCamera(width=W, height=H) as cam:
        frame = cam.read()
        cam.read()
    color_profile = ob.enabled[0]
    assert (color_profile.get_width(), color_profile.get_height()) == (W, H)
    assert color_profile.get_format() is ob.OBFormat.RGB
    _check_orbbec_frame(frame)
    assert ob.waits[:2] == [5000, 1000] and ob.starts == ob.stops == 1


@pytest.mark.parametrize("fmt", [f for f in COLOR_FORMATS if f != "RGB"])
def test_orbbec_converts_every_format_the_default_profile_can_have(monkeypatch, fmt):
    # No RGB profile at the requested size: the adapter takes the default profile.
    ob = fake_ob.make(color_profiles=((1280, 720, "MJPG", 30),), default_format=fmt)
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", ob)
    with OrbbecCamera(width=W, height=H) as cam:
        frame = cam.read()
    assert ob.enabled[0].get_format() is ob.OBFormat[fmt]
    _check_orbbec_frame(frame, exact=fmt in ("BGR", "BGRA", "RGBA", "MJPG"))


def test_orbbec_refuses_a_colour_format_it_cannot_convert_by_name(monkeypatch):
    ob = fake_ob.make(color_profiles=(), default_format="H264")
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", ob)
    with OrbbecCamera(width=W, height=H) as cam, pytest.raises(HardwareError, match="H264"):
        cam.read()


def test_orbbec_first_frame_may_take_seconds_and_a_late_one_times_out(monkeypatch):
    ob = fake_ob.make(arrival_ms=(4000, 33, 1500))
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", ob)
    with OrbbecCamera(width=W, height=H) as cam:
        assert cam.read() is not None  # 4 s: within the first frame's 5 s
        assert cam.read() is not None
        with pytest.raises(FrameTimeoutError, match="no frame set in 1 s"):
            cam.read()  # 1.5 s
        assert cam.read() is not None  # the rest of it arrives within the next 1 s


def test_orbbec_releases_the_pipeline_when_start_fails_part_way(monkeypatch):
    ob = fake_ob.make(camera_param_error=True)
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", ob)
    cam = OrbbecCamera(width=W, height=H)
    with pytest.raises(HardwareError, match="no camera parameters"):
        cam.start()
    assert not cam.started and ob.starts == ob.stops == 1


def test_orbbec_without_a_device_or_sdk(monkeypatch):
    monkeypatch.setitem(sys.modules, "pyorbbecsdk", fake_ob.make(no_device=True))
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
