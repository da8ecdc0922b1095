import numpy as np
import pytest
import yaml

from unsnap.errors import ConfigError, NotConnectedError
from unsnap.perception.frame import CameraFrame, FrameError
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.sources import open_camera
from unsnap.perception.sources.recorded import RecordedCamera, RecordingWriter

K = CameraIntrinsics(
    width=64,
    height=48,
    fx=60.5,
    fy=60.25,
    cx=31.7,
    cy=23.1,
    model="brown_conrady",
    coeffs=(0.1, -0.05, 0.001, 0.0002, 0.01),
)


def _frames(n=5, seed=0, depth=True):
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        color = rng.integers(0, 256, (48, 64, 3), dtype=np.uint8)
        d = None
        if depth:
            mm = rng.integers(0, 4000, (48, 64)).astype(np.uint16)  # 0 = holes
            d = mm.astype(np.float32) * np.float32(0.001)
        out.append(
            CameraFrame(timestamp_s=12.5 + i / 30 + 1e-9 * i, color=color, depth_m=d, intrinsics=K)
        )
    return out


def _assert_same(a, b):
    assert a.timestamp_s == b.timestamp_s
    np.testing.assert_array_equal(a.color, b.color)
    if a.depth_m is None:
        assert b.depth_m is None
    else:
        np.testing.assert_array_equal(a.depth_m, b.depth_m)
    assert a.intrinsics == b.intrinsics


def test_round_trip_is_exact(tmp_path):
    frames = _frames()
    with RecordingWriter(tmp_path / "rec", K) as w:
        for f in frames:
            w.write(f)
    with RecordedCamera(tmp_path / "rec") as cam:
        back = list(cam.frames())
        assert cam.read() is None  # end of the recording
    assert len(back) == len(frames)
    for a, b in zip(frames, back, strict=True):
        _assert_same(a, b)
    meta = yaml.safe_load((tmp_path / "rec" / "camera.yaml").read_text())
    assert meta["frame_count"] == 5 and meta["intrinsics"]["coeffs"] == list(K.coeffs)


def test_colour_only_recordings_and_jpeg(tmp_path):
    frames = _frames(3, depth=False)
    with RecordingWriter(
        tmp_path / "rec", K, has_depth=False, color_encoding="jpg", jpeg_quality=90
    ) as w:
        for f in frames:
            w.write(f)
    cam = open_camera(f"recorded:{tmp_path / 'rec'}")
    assert not cam.has_depth
    with cam:
        back = list(cam.frames())
    assert all(b.depth_m is None for b in back)
    # JPEG is lossy: close, not equal (random noise is JPEG's worst case).
    err = np.abs(back[0].color.astype(int) - frames[0].color.astype(int)).mean()
    assert 0 < err < 60


def test_depth_is_quantised_to_millimetres_and_bad_values_become_holes(tmp_path):
    color = np.zeros((48, 64, 3), np.uint8)
    depth = np.full((48, 64), 0.5004, np.float32)
    depth[0, :4] = [np.nan, -1.0, np.inf, 70.0]
    with RecordingWriter(tmp_path / "rec", K) as w:
        w.write(CameraFrame(timestamp_s=0.0, color=color, depth_m=depth, intrinsics=K))
    with RecordedCamera(tmp_path / "rec") as cam:
        d = cam.read().depth_m
    assert d[0, :4].tolist() == [0.0, 0.0, 0.0, 0.0]
    assert d[5, 5] == pytest.approx(0.500, abs=1e-6)


def test_loop_keeps_timestamps_increasing(tmp_path):
    with RecordingWriter(tmp_path / "rec", K) as w:
        for f in _frames(3):
            w.write(f)
    with RecordedCamera(tmp_path / "rec", loop=True) as cam:
        ts = [f.timestamp_s for f in cam.frames(7)]
    assert np.all(np.diff(ts) > 0)
    assert ts[3] - ts[2] == pytest.approx(ts[1] - ts[0], rel=1e-6)


def test_writer_refuses_mismatched_frames_and_non_empty_folders(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x.txt").write_text("x")
    with pytest.raises(ConfigError, match="not empty"):
        RecordingWriter(tmp_path / "full", K)
    w = RecordingWriter(tmp_path / "rec", K)
    other = CameraIntrinsics(width=64, height=48, fx=10, fy=10, cx=31.5, cy=23.5)
    with pytest.raises(FrameError, match="intrinsics"):
        w.write(
            CameraFrame(
                timestamp_s=0, color=np.zeros((48, 64, 3), np.uint8), depth_m=None, intrinsics=other
            )
        )
    with pytest.raises(FrameError, match="depth"):
        w.write(
            CameraFrame(
                timestamp_s=0, color=np.zeros((48, 64, 3), np.uint8), depth_m=None, intrinsics=K
            )
        )
    w.close()
    w.close()


def test_corrupt_recordings_name_file_and_field(tmp_path):
    with RecordingWriter(tmp_path / "rec", K) as w:
        w.write(_frames(1)[0])
    meta_path = tmp_path / "rec" / "camera.yaml"
    meta = yaml.safe_load(meta_path.read_text())
    meta["intrinsics"]["fx"] = -3
    meta_path.write_text(yaml.safe_dump(meta))
    with pytest.raises(ConfigError) as e:
        RecordedCamera(tmp_path / "rec")
    assert e.value.source == str(meta_path) and e.value.field == "intrinsics.fx"
    meta["intrinsics"]["fx"] = 60.5
    meta["version"] = 7
    meta_path.write_text(yaml.safe_dump(meta))
    with pytest.raises(ConfigError, match="unsupported version 7"):
        RecordedCamera(tmp_path / "rec")
    meta["version"] = 1
    meta_path.write_text(yaml.safe_dump(meta))
    (tmp_path / "rec" / "depth" / "000000.png").unlink()
    with (
        RecordedCamera(tmp_path / "rec") as cam,
        pytest.raises(ConfigError, match="missing or unreadable"),
    ):
        cam.read()


def test_read_before_start_is_an_error(tmp_path):
    with RecordingWriter(tmp_path / "rec", K) as w:
        w.write(_frames(1)[0])
    with pytest.raises(NotConnectedError):
        RecordedCamera(tmp_path / "rec").read()


def test_frames_are_validated():
    with pytest.raises(FrameError, match="RGB"):
        CameraFrame(timestamp_s=0, color=np.zeros((48, 64), np.uint8), depth_m=None, intrinsics=K)
    with pytest.raises(FrameError, match="aligned"):
        CameraFrame(
            timestamp_s=0,
            color=np.zeros((48, 64, 3), np.uint8),
            depth_m=np.zeros((4, 4)),
            intrinsics=K,
        )
    with pytest.raises(FrameError, match="intrinsics"):
        CameraFrame(
            timestamp_s=0, color=np.zeros((40, 64, 3), np.uint8), depth_m=None, intrinsics=K
        )
    f = CameraFrame(
        timestamp_s=0,
        color=np.zeros((48, 64, 3), np.uint8),
        depth_m=np.zeros((48, 64)),
        intrinsics=K,
    )
    assert f.depth_m.dtype == np.float32
