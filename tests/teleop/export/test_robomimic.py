"""Export to the robomimic HDF5 layout, reload with h5py: the same values, the layout and the
metadata a trainer needs."""

import json

import h5py
import numpy as np
import pytest

from unsnap.teleop.export import RobomimicOptions, export_episodes
from unsnap.teleop.export.layout import flat_name
from unsnap.teleop.recorder import load_episode

from .episodes import make_episode


@pytest.fixture
def two(tmp_path):
    a = make_episode(tmp_path / "in" / "ep0", n=40, seed=1, success=True)
    b = make_episode(tmp_path / "in" / "ep1", n=25, seed=2, success=False)
    return a, b


def test_values_layout_and_metadata_round_trip(tmp_path, two):
    out = tmp_path / "ds"
    summary = export_episodes(list(two), out=out)
    assert summary.episodes == 2 and summary.samples == 65 and summary.successes == 1
    eps = [load_episode(p) for p in two]
    with h5py.File(out / "demos.hdf5", "r") as f:
        data = f["data"]
        assert data.attrs["total"] == 65
        assert sorted(data) == ["demo_0", "demo_1"]
        args = json.loads(data.attrs["env_args"])
        kw = args["env_kwargs"]
        assert kw["sample_rate_hz"] == pytest.approx(50.0) and kw["control_period_s"] == 0.002
        assert kw["units"]["obs/right/q"] == "rad" and "quaternions w, x, y, z" in kw["frames"]
        layout = kw["action_layout"]
        assert [s["key"] for s in layout] == sorted(
            k for k in eps[0].series if k.startswith("action/")
        )
        for name, ep in zip(("demo_0", "demo_1"), eps, strict=True):
            g = data[name]
            n = ep.n
            assert g.attrs["num_samples"] == n
            for k, v in ep.series.items():
                if k.startswith("obs/") and k != "obs/hand/T_world_target":
                    if k.rsplit("/", 1)[-1].startswith("T_"):  # (N, 3) + (N, 6)
                        got = g["obs"][flat_name(k) + "_pos"][()]
                        np.testing.assert_array_equal(got, v[:, :3, 3])
                        rot = g["obs"][flat_name(k) + "_rot_6d"][()]
                        np.testing.assert_array_equal(rot[:, :3], v[:, :3, 0])
                        np.testing.assert_array_equal(rot[:, 3:], v[:, :3, 1])
                    else:
                        got = g["obs"][flat_name(k)][()]
                        np.testing.assert_array_equal(got, v.reshape(n, -1))  # (N,) -> (N, 1)
                    assert got.dtype == np.float64 and got.ndim == 2
            for obs in g["obs"].values():
                assert obs.ndim == 2 and np.all(np.isfinite(obs[()]))
            acts = g["actions"][()]
            assert acts.shape == (n, layout[-1]["stop"])
            for s in layout:
                np.testing.assert_array_equal(
                    acts[:, s["start"] : s["stop"]], ep.series[s["key"]].reshape(n, -1)
                )
                np.testing.assert_array_equal(
                    g["action_dict"][flat_name(s["key"])][()], ep.series[s["key"]].reshape(n, -1)
                )
            np.testing.assert_array_equal(g["states"][()], ep.series["truth/front_cover/pose"])
            np.testing.assert_array_equal(g["timestamps"][()], ep.series["t"])
            assert g["dones"][()].tolist() == [0] * (n - 1) + [1]
            meta = json.loads(g.attrs["meta"])
            assert meta["seed"] == ep.meta["seed"]
        assert data["demo_0"].attrs["success"] and not data["demo_1"].attrs["success"]
        assert data["demo_1"].attrs["failure"] == "SLIPPED"
        assert data["demo_0"]["rewards"][-1] == 1.0 and data["demo_1"]["rewards"][()].sum() == 0.0
        assert [x.decode() for x in f["mask"]["success"][()]] == ["demo_0"]
        assert "next_obs" not in data["demo_0"]


def test_options_next_obs_float32_split_and_action_subset(tmp_path):
    paths = [make_episode(tmp_path / f"e{i}", n=10, seed=i) for i in range(5)]
    out = tmp_path / "ds"
    export_episodes(
        paths,
        out=out,
        actions=["action/right/q_cmd", "action/right/gripper_target"],
        robomimic=RobomimicOptions(next_obs=True, float32=True, valid_fraction=0.4, seed=3),
    )
    ep = load_episode(paths[0])
    with h5py.File(out / "demos.hdf5", "r") as f:
        g = f["data/demo_0"]
        assert g["actions"].shape == (10, 8) and g["actions"].dtype == np.float32
        q = ep.series["obs/right/q"]
        np.testing.assert_array_equal(
            g["next_obs/right_q"][()], np.vstack([q[1:], q[-1:]]).astype(np.float32)
        )
        train = {x.decode() for x in f["mask/train"][()]}
        valid = {x.decode() for x in f["mask/valid"][()]}
        assert (
            len(valid) == 2
            and train | valid == {f"demo_{i}" for i in range(5)}
            and not train & valid
        )


def test_camera_frames_become_uint8_images(tmp_path):
    p = make_episode(tmp_path / "cam", n=6, camera=True)
    export_episodes([p], out=tmp_path / "ds")
    with h5py.File(tmp_path / "ds" / "demos.hdf5", "r") as f:
        img = f["data/demo_0/obs/camera_rgb"]
        assert (
            img.dtype == np.uint8 and img.shape == (6, 12, 16, 3) and img.chunks == (1, 12, 16, 3)
        )
        np.testing.assert_array_equal(img[()], load_episode(p).series["obs/camera/rgb"])


def test_a_folder_of_episodes_and_dropping_failed_ones(tmp_path, two):
    s = export_episodes([two[0].parent], out=tmp_path / "all")
    assert s.episodes == 2
    s = export_episodes([two[0].parent], out=tmp_path / "ok", include_failed=False)
    assert s.episodes == 1 and s.successes == 1


def test_units_missing_from_the_metadata_are_filled_by_naming_convention(tmp_path):
    p = make_episode(tmp_path / "a")
    export_episodes([p], out=tmp_path / "ds")
    with h5py.File(tmp_path / "ds" / "demos.hdf5", "r") as f:
        units = json.loads(f["data"].attrs["env_args"])["env_kwargs"]["units"]
    assert units["obs/right/q"] == "rad"  # given by the recorder
    assert units["obs/left/dq"] == "rad/s"  # inferred
    assert units["obs/left/wrench_world"].startswith("N, N m")
    assert units["action/left/T_world_cmd"].startswith("4x4 homogeneous transform")
    assert (
        "w, x, y, z" in units["truth/front_cover/pose"]
        or units["truth/front_cover/pose"] == "m, wxyz"
    )
