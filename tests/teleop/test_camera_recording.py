"""Camera frames recorded on their own timeline (a stand-in source, and the cell's simulated
camera through `build_session`), and exported as robomimic image / depth observations held
onto the exported timeline."""

import json

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from unsnap.cli import app
from unsnap.errors import ConfigError
from unsnap.teleop.build import build_session
from unsnap.teleop.export import ActionSpace, export_episodes
from unsnap.teleop.export.inputs import read_all
from unsnap.teleop.export.layout import Layout
from unsnap.teleop.export.lerobot import features
from unsnap.teleop.recorder import EpisodeRecorder, load_episode

H, W = 6, 8


class Counter:
    """A frame source whose frame k is filled with k (colour) and k / 10 m (depth)."""

    def __init__(self, name: str = "cam", period: float = 0.1) -> None:
        self.name, self.period, self.k, self.closed = name, period, 0, False

    def describe(self) -> dict:
        return {"period_s": self.period, "width": W, "height": H}

    def capture(self) -> dict[str, np.ndarray]:
        k, self.k = self.k, self.k + 1
        return {
            "rgb": np.full((H, W, 3), k, dtype=np.uint8),
            "depth": np.full((H, W), k / 10, dtype=np.float32),
        }

    def close(self) -> None:
        self.closed = True


def record(path, *, seconds=1.0, period=0.002, seed=0, stream=False, cam_period=0.1):
    """A 500 Hz episode of smooth joint series with a Counter camera; its saved path."""
    rng = np.random.default_rng(seed)
    src = Counter(period=cam_period)
    rec = EpisodeRecorder(
        period=period, frame_sources=[src], stream_to=path if stream else None, flush_period=0.25
    )
    for i in range(round(seconds / period) + 1):
        t = i * period
        rec.record(
            t,
            {
                "obs/right/q": np.full(7, t) + rng.normal(scale=1e-3, size=7),
                "action/right/q_cmd": np.full(7, t),
                "action/right/gripper_target": 0.02,
            },
        )
    return rec, src


def test_frames_run_on_their_own_timeline_at_the_camera_rate(tmp_path):
    rec, src = record(tmp_path / "ep")
    path = rec.save(tmp_path / "ep", {"success": True})
    assert src.closed
    ep = load_episode(path)
    assert ep.n == 501
    t = ep.series["camera/cam/t"]
    np.testing.assert_allclose(t, np.arange(11) * 0.1, atol=1e-9)
    rgb, depth = ep.series["camera/cam/rgb"], ep.series["camera/cam/depth"]
    assert rgb.shape == (11, H, W, 3) and rgb.dtype == np.uint8
    assert depth.shape == (11, H, W) and depth.dtype == np.float32
    assert list(rgb[:, 0, 0, 0]) == list(range(11))
    assert ep.meta["cameras"]["cam"]["period_s"] == 0.1


def test_an_interrupted_recording_keeps_its_frames(tmp_path):
    rec, _ = record(tmp_path / "ep", stream=True)
    rec.flush()  # as far as a run killed now would have left
    ep = load_episode(tmp_path / "ep")
    assert ep.meta["complete"] is False and "cam" in ep.meta["cameras"]
    t = ep.series["camera/cam/t"]
    np.testing.assert_allclose(t, np.arange(len(t)) * 0.1, atol=1e-9)
    assert len(t) >= 10 and len(ep.series["camera/cam/rgb"]) == len(t)


@pytest.mark.parametrize("rate", [None, 20.0, 10.0, 7.0])
def test_robomimic_holds_each_frame_onto_the_exported_timeline(tmp_path, rate):
    paths = []
    for i in range(2):
        rec, _ = record(tmp_path / f"ep{i}", seconds=1.0 - 0.3 * i, seed=i)
        paths.append(rec.save(tmp_path / f"ep{i}", {"success": True}))
    out = tmp_path / "ds"
    export_episodes(paths, out=out, rate=rate, action_space=ActionSpace("joint"))
    with h5py.File(out / "demos.hdf5", "r") as f:
        for i in range(len(paths)):
            g = f[f"data/demo_{i}"]
            ts = g["timestamps"][()]
            img, depth = g["obs/cam_image"][()], g["obs/cam_depth"][()]
            n = len(ts)
            assert n == (
                501 - 150 * i if rate is None else int(np.floor((1.0 - 0.3 * i) * rate + 1e-6)) + 1
            )
            assert img.shape == (n, H, W, 3) and img.dtype == np.uint8
            assert depth.shape == (n, H, W, 1) and depth.dtype == np.float32
            assert g["actions"].shape[0] == n and g["obs/right_q"].shape == (n, 7)
            k = np.floor(ts / 0.1 + 1e-6).astype(int)  # the last frame at or before each sample
            np.testing.assert_array_equal(img[:, 0, 0, 0], k)
            np.testing.assert_allclose(depth[:, 0, 0, 0], k / 10, rtol=1e-6)
        kw = json.loads(f["data"].attrs["env_args"])["env_kwargs"]
        assert kw["cameras"]["cam"]["period_s"] == 0.1
        assert kw["units"]["obs/cam/depth"].startswith("m")


def test_lerobot_features_take_the_colour_and_leave_depth_out_of_the_state(tmp_path):
    rec, _ = record(tmp_path / "ep")
    path = rec.save(tmp_path / "ep", {"success": True})
    from unsnap.teleop.export import prepare

    sources, keys = prepare(read_all([path]), rate=10.0, action_space=ActionSpace())
    feats, state_keys, image_keys, _ = features(sources, Layout.of(sources, keys))
    assert image_keys == ["obs/cam/image"]
    assert feats["observation.images.cam_image"]["shape"] == (H, W, 3)
    assert state_keys == ["obs/right/q"]


def test_a_frame_count_that_disagrees_with_its_times_is_refused(tmp_path):
    rec, _ = record(tmp_path / "ep")
    ep = rec.episode({"success": True})
    ep.series["camera/cam/rgb"] = ep.series["camera/cam/rgb"][:-1]
    from unsnap.teleop.recorder import save_episode

    path = save_episode(ep, tmp_path / "bad")
    with pytest.raises(ConfigError, match="frames"):
        read_all([path])


def _control_series(session) -> dict[str, np.ndarray]:
    ep = session.recorder.episode({})
    return {k: v for k, v in ep.series.items() if not k.startswith("camera/")}


def test_the_cells_camera_records_at_its_rate_and_leaves_the_session_unchanged():
    with_cam = build_session(seed=0, record=True, camera_rate=10.0)
    with_cam.run(max_ticks=300)  # 0.6 s at 500 Hz
    plain = build_session(seed=0, record=True)
    plain.run(max_ticks=300)
    ep = with_cam.recorder.episode({})
    with_cam.recorder.close()
    np.testing.assert_allclose(ep.series["camera/overview/t"], np.arange(6) * 0.1, atol=1e-9)
    rgb, depth = ep.series["camera/overview/rgb"], ep.series["camera/overview/depth"]
    assert rgb.shape == (6, 96, 128, 3) and rgb.dtype == np.uint8 and rgb.std() > 5
    assert depth.shape == (6, 96, 128) and depth.dtype == np.float32
    valid = depth[depth > 0]
    assert valid.size and 0.5 < np.median(valid) < 6.0  # the cell lies ~1-3 m from the camera
    cam = ep.meta["cameras"]["overview"]
    assert (cam["width"], cam["height"], cam["period_s"]) == (128, 96, 0.1)
    a, b = _control_series(with_cam), _control_series(plain)
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_a_camera_rate_needs_a_recording_and_at_most_its_rate():
    with pytest.raises(ConfigError, match="record"):
        build_session(seed=0, camera_rate=10.0)
    with pytest.raises(ConfigError, match="above"):
        build_session(seed=0, record=True, camera_rate=1000.0)
    with pytest.raises(ConfigError, match="0"):
        build_session(seed=0, record=True, camera_rate=-1.0)


def test_demo_camera_rate_without_record_is_refused_before_the_session():
    r = CliRunner().invoke(app, ["demo", "--headless", "--camera-rate", "10"])
    assert r.exit_code == 2, r.output
    assert "--record" in " ".join(r.output.split()) and "Traceback" not in r.output
