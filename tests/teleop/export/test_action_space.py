"""The action spaces: values from the recorded commands, ee_delta replayed from the first
command reproduces the commanded path, and the exported file's actions, stats and masks."""

import json

import h5py
import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.teleop.export import ActionSpace, RobomimicOptions, export_episodes
from unsnap.teleop.export.action_space import integrate_ee_delta
from unsnap.teleop.export.resample import resample
from unsnap.teleop.export.rotations import rot6d_from_matrix
from unsnap.teleop.recorder import load_episode

from .episodes import make_episode, make_smooth_episode


@pytest.fixture
def ep(tmp_path):
    return load_episode(make_smooth_episode(tmp_path / "e", n=501))


def test_ee_abs_is_position_6d_and_gripper_per_arm(ep):
    out, keys = ActionSpace("ee_abs").apply(ep)
    assert keys == [
        f"action/{a}/{c}" for a in ("left", "right") for c in ("abs_pos", "abs_rot_6d", "gripper")
    ]
    T = ep.series["action/right/T_world_cmd"]
    np.testing.assert_array_equal(out.series["action/right/abs_pos"], T[:, :3, 3])
    np.testing.assert_array_equal(
        out.series["action/right/abs_rot_6d"], rot6d_from_matrix(T[:, :3, :3])
    )
    assert out.series["action/right/gripper"].shape == (ep.n, 1)
    assert not [k for k in out.series if k.endswith(("q_cmd", "T_world_cmd", "gripper_target"))]
    assert (
        out.meta["action_space"] == "ee_abs" and "6D" in out.meta["units"]["action/left/abs_rot_6d"]
    )


def test_joint_is_q_cmd_and_gripper(ep):
    out, keys = ActionSpace("joint", arms=("right",)).apply(ep)
    assert keys == ["action/right/q_cmd", "action/right/gripper"]
    np.testing.assert_array_equal(out.series["action/right/q_cmd"], ep.series["action/right/q_cmd"])


def test_ee_delta_replayed_from_the_first_command_reproduces_the_commanded_path(ep):
    r = resample(ep, 20.0)
    out, _ = ActionSpace("ee_delta", arms=("right",)).apply(r)
    T = r.series["action/right/T_world_cmd"]
    p, R = integrate_ee_delta(
        T[0, :3, 3],
        T[0, :3, :3],
        out.series["action/right/rel_pos"],
        out.series["action/right/rel_rot_6d"],
    )
    np.testing.assert_allclose(p, T[:, :3, 3], atol=1e-12)
    np.testing.assert_allclose(R, T[:, :3, :3], atol=1e-10)
    np.testing.assert_array_equal(out.series["action/right/rel_pos"][-1], 0.0)  # hold at the end
    np.testing.assert_array_equal(out.series["action/right/rel_rot_6d"][-1], [1, 0, 0, 0, 1, 0])


def test_missing_series_unknown_arm_and_space_are_named(tmp_path, ep):
    with pytest.raises(ConfigError, match="unknown action space 'polar'"):
        ActionSpace("polar")
    with pytest.raises(ConfigError, match=r"arms: unknown arms \['middle'\]"):
        ActionSpace("joint", arms=("middle",)).apply(ep)
    del ep.series["action/left/T_world_cmd"]
    with pytest.raises(
        ConfigError, match=r"x\.npz: action/left/T_world_cmd: action space ee_abs needs"
    ):
        ActionSpace("ee_abs").apply(ep, source="x.npz")
    a = make_episode(tmp_path / "a")
    with pytest.raises(ConfigError, match="raw action space, not joint"):
        export_episodes(
            [a],
            out=tmp_path / "x",
            action_space=ActionSpace("joint"),
            actions=["action/right/q_cmd"],
        )


def test_two_demos_at_20_hz_ee_delta_normalised_with_stats_and_masks(tmp_path):
    paths = [
        make_smooth_episode(tmp_path / "in" / "a", n=501),
        make_smooth_episode(tmp_path / "in" / "b", n=376, success=False, t0=0.3),
    ]
    out = tmp_path / "ds"
    export_episodes(
        paths,
        out=out,
        rate=20.0,
        action_space=ActionSpace("ee_delta", arms=("right",)),
        robomimic=RobomimicOptions(normalize=True),
    )
    stats = json.loads((out / "stats.json").read_text())
    norm = stats["normalization"]
    scale, offset = np.array(norm["scale"]), np.array(norm["offset"])
    with h5py.File(out / "demos.hdf5", "r") as f:
        counts = [f[f"data/demo_{i}"].attrs["num_samples"] for i in range(2)]
        assert counts == [21, 16] and f["data"].attrs["total"] == 37
        kw = json.loads(f["data"].attrs["env_args"])["env_kwargs"]
        assert kw["sample_rate_hz"] == pytest.approx(20) and kw[
            "recorded_rate_hz"
        ] == pytest.approx(500)
        assert kw["action_space"] == "ee_delta" and kw["action_layout"][-1]["stop"] == 10
        acts = np.concatenate([f[f"data/demo_{i}/actions"][()] for i in range(2)])
        assert acts.shape == (37, 10)
        assert acts.min() >= -1 - 1e-12 and acts.max() <= 1 + 1e-12
        raw = np.concatenate(
            [
                np.concatenate(
                    [
                        f[f"data/demo_{i}/action_dict/right_{c}"][()]
                        for c in ("rel_pos", "rel_rot_6d", "gripper")
                    ],
                    axis=1,
                )
                for i in range(2)
            ]
        )
        np.testing.assert_allclose(acts * scale + offset, raw, atol=1e-12)
        assert np.all(raw.max(0) - raw.min(0) > 0)  # no constant dimension
        np.testing.assert_allclose(stats["actions"]["mean"], raw.mean(0), atol=1e-12)
        np.testing.assert_allclose(stats["actions"]["max"], raw.max(0))
        g = f["data/demo_0/obs"]
        assert g["phase"].shape == (21, 1) and g["right_T_world_tcp_pos"].shape == (21, 3)
        valid = g["hand_T_world_target_valid"][()]
        assert valid.dtype == np.bool_ and valid.shape == (21, 1)
        assert valid[:, 0].tolist() == [not (2 <= k <= 3) for k in range(21)]
        pos = g["hand_T_world_target_pos"][()]
        np.testing.assert_array_equal(pos[2], pos[1])  # the last valid value
        np.testing.assert_array_equal(pos[3], pos[1])
        assert all(np.all(np.isfinite(o[()])) and o.ndim == 2 for o in g.values())
        assert [x.decode() for x in f["mask/success"][()]] == ["demo_0"]
        assert (
            "hand_T_world_target_pos" in stats["obs"]
            and "hand_T_world_target_valid" not in stats["obs"]
        )


def test_normalising_a_lerobot_export_is_refused(tmp_path):
    a = make_episode(tmp_path / "a")
    with pytest.raises(ConfigError, match="normalize: normalising is for robomimic"):
        export_episodes(
            [a], out=tmp_path / "x", format="lerobot", robomimic=RobomimicOptions(normalize=True)
        )
