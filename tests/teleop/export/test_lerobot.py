"""LeRobot export: exercised only where `lerobot` imports; elsewhere its absence must give a
clear error that says how to install it, and write nothing."""

import importlib.util
from typing import ClassVar

import numpy as np
import pytest

from unsnap.errors import MissingDependencyError
from unsnap.teleop.export import export_episodes
from unsnap.teleop.recorder import load_episode

from .episodes import make_episode

HAVE_LEROBOT = importlib.util.find_spec("lerobot") is not None


@pytest.mark.skipif(HAVE_LEROBOT, reason="lerobot is installed here")
def test_missing_lerobot_says_how_to_install_and_writes_nothing(tmp_path):
    a = make_episode(tmp_path / "a")
    with pytest.raises(MissingDependencyError, match=r"lerobot.*download\.pytorch\.org/whl/cpu"):
        export_episodes([a], out=tmp_path / "ds", format="lerobot")
    assert not (tmp_path / "ds").exists()


@pytest.mark.skipif(
    not HAVE_LEROBOT,
    reason="lerobot is not installed (optional; it pulls torch: see unsnap/teleop/export/lerobot.py)",
)
def test_lerobot_export_reloads_with_the_same_values(tmp_path):
    from unsnap.teleop.export.lerobot import import_lerobot_dataset

    paths = [make_episode(tmp_path / f"e{i}", n=12, seed=i) for i in range(2)]
    out = tmp_path / "ds"
    export_episodes(paths, out=out, format="lerobot", actions=["action/right/q_cmd"])
    ds = import_lerobot_dataset()("unsnap/demos", root=out)
    assert ds.num_episodes == 2 and len(ds) == 24
    ep = load_episode(paths[1])
    item = ds[12 + 5]
    np.testing.assert_allclose(
        item["action"].numpy(), ep.series["action/right/q_cmd"][5].astype(np.float32)
    )


class _StandIn:
    """Records how the exporter drives LeRobotDataset (the API of lerobot's v3 dataset:
    create(repo_id, fps, features, root, robot_type, use_videos), add_frame(frame with a
    'task'), save_episode(), finalize())."""

    made: ClassVar[list["_StandIn"]] = []

    @classmethod
    def create(cls, *, repo_id, fps, features, root, robot_type, use_videos):
        root.mkdir(parents=True, exist_ok=False)  # lerobot refuses an existing root too
        ds = cls()
        ds.args = dict(
            repo_id=repo_id, fps=fps, features=features, root=root, use_videos=use_videos
        )
        ds.frames, ds.episodes, ds.finalized = [], [], False
        cls.made.append(ds)
        return ds

    def add_frame(self, frame):
        feats = self.args["features"]
        for k, v in frame.items():
            if k != "task":
                assert k in feats and tuple(v.shape) == tuple(feats[k]["shape"]), k
        self.frames.append(frame)

    def save_episode(self):
        self.episodes.append(self.frames)
        self.frames = []
        (self.args["root"] / f"episode_{len(self.episodes) - 1}").write_text("saved")

    def finalize(self):
        self.finalized = True


def test_exporter_drives_the_lerobot_api_as_documented(tmp_path, monkeypatch):
    import unsnap.teleop.export.lerobot as lr

    monkeypatch.setattr(lr, "import_lerobot_dataset", lambda: _StandIn)
    _StandIn.made.clear()
    paths = [make_episode(tmp_path / f"e{i}", n=10, seed=i, camera=i == 0) for i in range(1)]
    paths += [make_episode(tmp_path / "e1", n=7, seed=1, camera=True)]
    out = tmp_path / "ds"
    export_episodes(paths, out=out, format="lerobot", actions=["action/right/q_cmd"])
    ds = _StandIn.made[0]
    assert ds.finalized and ds.args["fps"] == 50 and ds.args["use_videos"] is False
    feats = ds.args["features"]
    assert feats["action"]["shape"] == (7,) and feats["action"]["names"][0] == "right_q_cmd.0"
    assert feats["observation.images.camera_rgb"]["dtype"] == "image"
    assert "observation.missing.hand_T_world_target" in feats  # a lost hand is flagged
    assert [len(e) for e in ds.episodes] == [10, 7]
    ep = load_episode(paths[1])
    f = ds.episodes[1][3]  # sample 3 of e1: the hand was lost there (3 % 7 == 3)
    np.testing.assert_array_equal(
        f["action"], ep.series["action/right/q_cmd"][3].astype(np.float32)
    )
    assert f["observation.missing.hand_T_world_target"][0] == 1.0
    assert np.all(np.isfinite(f["observation.state"]))
    assert f["task"] and f["observation.images.camera_rgb"].dtype == np.uint8
    assert sorted(p.name for p in out.iterdir()) == ["episode_0", "episode_1"]
