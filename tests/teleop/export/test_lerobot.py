"""LeRobot export. In the main suite: the exporter drives a stand-in with LeRobot's checks
(3-channel uint8 images, a 'task' in every frame), the writer script's plan and exit codes,
and the refusals when no LeRobot environment is set up. Against real LeRobot only where
UNSNAP_LEROBOT_PYTHON names a Python with `lerobot[dataset]` (docs/lerobot.md): LeRobot
needs numpy >= 2 and so cannot be installed beside unsnap."""

import ast
import importlib.util
import json
import os
import re
import subprocess
import sys
from pathlib import Path
from typing import ClassVar

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from unsnap.errors import ConfigError, MissingDependencyError
from unsnap.teleop.export import export_episodes, lerobot_writer
from unsnap.teleop.export import lerobot as lr
from unsnap.teleop.export.layout import flat_name
from unsnap.teleop.export_cli import export
from unsnap.teleop.recorder import EpisodeRecorder, load_episode

from .episodes import make_episode

HAVE_LEROBOT_HERE = importlib.util.find_spec("lerobot") is not None
LEROBOT_PYTHON = os.environ.get(lr.PYTHON_ENV)
CAMERAS = {"obs/grey/image": 1, "obs/camera/rgb": 3, "obs/wrist/image": 4}  # key: channels


def camera_episode(path: Path, *, n: int, seed: int) -> Path:
    """An episode with a grey, an RGB and an RGBA camera (12 x 16), joints and a lost hand."""
    rng = np.random.default_rng(seed)
    rec = EpisodeRecorder(period=0.02, units={"obs/right/q": "rad", "action/right/q_cmd": "rad"})
    for i in range(n):
        s = {
            "obs/right/q": rng.normal(size=7),
            "obs/hand/grip": np.nan if i % 3 == 1 else rng.uniform(),
            "action/right/q_cmd": rng.normal(size=7),
        }
        for k, c in CAMERAS.items():
            s[k] = rng.integers(0, 256, size=(12, 16, c))
        rec.record(i * 0.02, s)
    return rec.save(path, {"success": True, "task": f"task of episode {seed}"})


def image_feature(key: str) -> str:
    return f"observation.images.{flat_name(key)}"


def expected_rgb(frames: np.ndarray) -> np.ndarray:
    """What the export promises for recorded frames (n, H, W, C): grey replicated, RGBA's
    alpha dropped, written independently of the exporter's code."""
    c = frames.shape[-1]
    rgb = np.concatenate([frames] * 3, axis=-1) if c == 1 else frames[..., :3]
    return rgb.astype(np.uint8)


@pytest.fixture
def no_lerobot_env(monkeypatch):
    monkeypatch.delenv(lr.PYTHON_ENV, raising=False)


@pytest.mark.skipif(HAVE_LEROBOT_HERE, reason="lerobot imports in this interpreter")
def test_missing_lerobot_says_how_to_set_it_up_and_writes_nothing(tmp_path, no_lerobot_env):
    a = make_episode(tmp_path / "a")
    with pytest.raises(MissingDependencyError, match=r"numpy >= 2.*UNSNAP_LEROBOT_PYTHON"):
        export_episodes([a], out=tmp_path / "ds", format="lerobot")
    assert not (tmp_path / "ds").exists()


@pytest.mark.skipif(HAVE_LEROBOT_HERE, reason="lerobot imports in this interpreter")
def test_the_cli_prints_the_install_command_whole(tmp_path, no_lerobot_env):
    app = typer.Typer()
    app.command()(export)
    a = make_episode(tmp_path / "a")
    r = CliRunner().invoke(app, [str(a), "--format", "lerobot", "--out", str(tmp_path / "ds")])
    assert r.exit_code == 2
    assert "pip install 'lerobot[dataset]>=0.7.1,<0.8'" in re.sub(r"\s+", " ", r.output)


def test_a_python_without_lerobot_is_refused_by_its_path(tmp_path, monkeypatch):
    if HAVE_LEROBOT_HERE:
        pytest.skip("this interpreter has lerobot")
    monkeypatch.setenv(lr.PYTHON_ENV, sys.executable)
    a = make_episode(tmp_path / "a")
    with pytest.raises(MissingDependencyError, match=f"with {sys.executable}.*lerobot"):
        export_episodes([a], out=tmp_path / "ds", format="lerobot")
    assert not (tmp_path / "ds").exists()


def test_a_python_that_does_not_exist_is_a_config_error(tmp_path, monkeypatch):
    monkeypatch.setenv(lr.PYTHON_ENV, str(tmp_path / "no-such-python"))
    with pytest.raises(ConfigError, match=r"no-such-python: UNSNAP_LEROBOT_PYTHON: cannot run"):
        export_episodes([make_episode(tmp_path / "a")], out=tmp_path / "ds", format="lerobot")


class _StandIn:
    """LeRobotDataset as the exporter uses it (lerobot's v3 dataset API, 0.4 to 0.7:
    create(repo_id, fps, features, root, robot_type, use_videos), add_frame(frame with a
    'task'), save_episode(), finalize()), with the checks LeRobot makes on a frame:
    exactly the features plus 'task', each of its declared shape, and images only as
    (H, W, 3) uint8 (image_writer.image_array_to_pil_image refuses 1 and 4 channels)."""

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
        assert isinstance(frame["task"], str) and frame["task"]
        assert set(frame) - {"task"} == set(feats)
        for k, v in frame.items():
            if k == "task":
                continue
            assert tuple(v.shape) == tuple(feats[k]["shape"]), k
            if feats[k]["dtype"] == "image":
                assert v.dtype == np.uint8 and v.shape[-1] == 3, (k, v.dtype, v.shape)
            else:
                assert v.dtype == np.dtype(feats[k]["dtype"]), k
        self.frames.append(frame)

    def save_episode(self):
        self.episodes.append(self.frames)
        self.frames = []
        (self.args["root"] / f"episode_{len(self.episodes) - 1}").write_text("saved")

    def finalize(self):
        self.finalized = True


@pytest.fixture
def stand_in(monkeypatch):
    monkeypatch.setattr(lr, "require_lerobot", lambda: lr.Backend(python=None))
    monkeypatch.setattr(lerobot_writer, "import_lerobot_dataset", lambda: _StandIn)
    _StandIn.made.clear()
    return _StandIn


def test_exporter_drives_the_lerobot_api_as_documented(tmp_path, stand_in):
    paths = [make_episode(tmp_path / "e0", n=10, seed=0, camera=True)]
    paths += [make_episode(tmp_path / "e1", n=7, seed=1, camera=True)]
    out = tmp_path / "ds"
    export_episodes(paths, out=out, format="lerobot", actions=["action/right/q_cmd"])
    ds = stand_in.made[0]
    assert ds.finalized and ds.args["fps"] == 50 and ds.args["use_videos"] is False
    feats = ds.args["features"]
    assert feats["action"]["shape"] == (7,) and feats["action"]["names"][0] == "right_q_cmd.0"
    assert feats["observation.images.camera_rgb"]["dtype"] == "image"
    assert "info" not in feats["observation.images.camera_rgb"]  # 3 channels: nothing changed
    assert "observation.missing.hand_T_world_target" in feats  # a lost hand is flagged
    assert [len(e) for e in ds.episodes] == [10, 7]
    ep = load_episode(paths[1])
    f = ds.episodes[1][3]  # sample 3 of e1: the hand was lost there (3 % 7 == 3)
    np.testing.assert_array_equal(
        f["action"], ep.series["action/right/q_cmd"][3].astype(np.float32)
    )
    assert f["observation.missing.hand_T_world_target"][0] == 1.0
    assert np.all(np.isfinite(f["observation.state"]))
    np.testing.assert_array_equal(
        f["observation.images.camera_rgb"], ep.series["obs/camera/rgb"][3].astype(np.uint8)
    )
    assert sorted(p.name for p in out.iterdir()) == ["episode_0", "episode_1"]
    assert not list(tmp_path.glob(".ds.partial-*"))  # the plan went with the staging folder


def test_grey_and_rgba_frames_become_three_channels_and_the_features_say_so(tmp_path, stand_in):
    path = camera_episode(tmp_path / "cams", n=4, seed=3)
    export_episodes([path], out=tmp_path / "ds", format="lerobot")
    ds = stand_in.made[0]
    feats = ds.args["features"]
    for name, c in (("grey_image", 1), ("camera_rgb", 3), ("wrist_image", 4)):
        assert feats[f"observation.images.{name}"]["shape"] == (12, 16, 3)
        info = feats[f"observation.images.{name}"].get("info")
        assert (info is None) == (c == 3)
        if info:
            assert info["unsnap.recorded_channels"] == c
    assert "replicated" in feats["observation.images.grey_image"]["info"]["unsnap.conversion"]
    assert "alpha dropped" in feats["observation.images.wrist_image"]["info"]["unsnap.conversion"]
    ep = load_episode(path)
    for key in CAMERAS:
        got = np.stack([f[image_feature(key)] for f in ds.episodes[0]])
        np.testing.assert_array_equal(got, expected_rgb(ep.series[key]), err_msg=key)
    assert ds.episodes[0][0]["task"] == "task of episode 3"


def test_camera_values_outside_0_255_are_refused_by_name(tmp_path, stand_in):
    rec = EpisodeRecorder(period=0.02, units={})
    for i in range(3):
        rec.record(
            i * 0.02, {"obs/q": [0.0], "action/q": [0.0], "obs/cam/rgb": np.full((4, 4, 3), 300)}
        )
    path = rec.save(tmp_path / "hot", {"success": True})
    with pytest.raises(ConfigError, match=r"hot\.npz: obs/cam/rgb: .*\[0, 255\]"):
        export_episodes([path], out=tmp_path / "ds", format="lerobot")
    assert not (tmp_path / "ds").exists()


def _plan(tmp_path: Path) -> Path:
    """A plan written by the exporter's own code, for the writer tests."""
    from unsnap.teleop.export.inputs import read_all
    from unsnap.teleop.export.layout import Layout

    sources = read_all([camera_episode(tmp_path / "p", n=3, seed=0)])
    folder = tmp_path / "plan"
    folder.mkdir()
    lr.write_plan(sources, Layout.of(sources), folder, repo_id="unsnap/demos")
    return folder


def test_the_writer_reads_back_the_plan_the_exporter_wrote(tmp_path):
    plan = lerobot_writer.load_plan(_plan(tmp_path))
    assert plan.fps == 50 and plan.robot_type == lr.ROBOT_TYPE and len(plan.episodes) == 1
    arrays = lerobot_writer.episode_arrays(plan, plan.episodes[0])
    assert arrays["observation.images.wrist_image"].shape == (3, 12, 16, 3)
    assert arrays["observation.images.wrist_image"].dtype == np.uint8
    assert plan.features["observation.state"]["shape"] == (8,)  # a tuple again, as LeRobot wants


def test_the_writer_refuses_a_plan_of_another_version(tmp_path, capsys):
    folder = _plan(tmp_path)
    doc = json.loads((folder / "plan.json").read_text())
    (folder / "plan.json").write_text(json.dumps({**doc, "version": 99}))
    assert lerobot_writer.main([str(folder), str(tmp_path / "ds")]) == lerobot_writer.EXIT_BAD_PLAN
    assert "not a version-1 unsnap-lerobot-plan" in capsys.readouterr().err
    assert not (tmp_path / "ds").exists()


def test_the_writer_script_runs_alone_and_says_when_lerobot_is_missing(tmp_path):
    if HAVE_LEROBOT_HERE:
        pytest.skip("this interpreter has lerobot")
    script = Path(lerobot_writer.__file__)
    tree = ast.parse(script.read_text())
    top = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)]
    names = {a.name.split(".")[0] for n in top if isinstance(n, ast.Import) for a in n.names}
    names |= {(n.module or "").split(".")[0] for n in top if isinstance(n, ast.ImportFrom)}
    assert names <= {"__future__", "json", "sys", "dataclasses", "pathlib", "typing", "numpy"}
    done = subprocess.run(
        [sys.executable, "-I", str(script), str(_plan(tmp_path)), str(tmp_path / "ds")],
        capture_output=True,
        text=True,
    )
    assert done.returncode == lerobot_writer.EXIT_NO_LEROBOT, done.stderr
    assert "lerobot is not installed" in done.stderr


READ_BACK = r"""
import sys
import numpy as np
from lerobot.datasets.lerobot_dataset import LeRobotDataset

ds = LeRobotDataset("unsnap/demos", root=sys.argv[1])
items = [ds[i] for i in range(len(ds))]
out = {"num_episodes": np.array(ds.num_episodes), "task": np.array([it["task"] for it in items])}
for k in items[0]:
    if k != "task":
        out[k] = np.stack([it[k].numpy() for it in items])
np.savez(sys.argv[2], **out)
"""


@pytest.mark.slow
@pytest.mark.skipif(
    not LEROBOT_PYTHON,
    reason="needs a LeRobot environment: set UNSNAP_LEROBOT_PYTHON to a Python 3.12 with "
    "lerobot[dataset] (it needs numpy >= 2, unsnap numpy < 2; see docs/lerobot.md)",
)
def test_real_lerobot_reads_back_what_was_exported(tmp_path):
    paths = [
        camera_episode(tmp_path / "e0", n=8, seed=0),
        camera_episode(tmp_path / "e1", n=5, seed=1),
    ]
    out = tmp_path / "ds"
    summary = export_episodes(paths, out=out, format="lerobot")
    assert summary.episodes == 2 and summary.samples == 13
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["fps"] == 50 and info["total_episodes"] == 2 and info["total_frames"] == 13
    grey = info["features"]["observation.images.grey_image"]
    assert grey["shape"] == [12, 16, 3] and grey["info"]["unsnap.recorded_channels"] == 1

    dump = tmp_path / "read_back.npz"
    done = subprocess.run(
        [LEROBOT_PYTHON, "-I", "-c", READ_BACK, str(out), str(dump)],
        capture_output=True,
        text=True,
        env={**os.environ, "HF_HUB_OFFLINE": "1"},
    )
    assert done.returncode == 0, done.stderr[-3000:]
    got = np.load(dump)
    assert int(got["num_episodes"]) == 2
    np.testing.assert_array_equal(got["episode_index"], [0] * 8 + [1] * 5)
    eps = [load_episode(p) for p in paths]
    assert list(got["task"]) == ["task of episode 0"] * 8 + ["task of episode 1"] * 5
    want_action = np.concatenate([e.series["action/right/q_cmd"] for e in eps]).astype(np.float32)
    np.testing.assert_array_equal(got["action"], want_action)
    grip = np.concatenate([e.series["obs/hand/grip"] for e in eps])
    q = np.concatenate([e.series["obs/right/q"] for e in eps])
    want_state = np.concatenate([np.nan_to_num(grip, nan=0.0)[:, None], q], axis=1)  # sorted keys
    np.testing.assert_array_equal(got["observation.state"], want_state.astype(np.float32))
    # a (1,) feature comes back from LeRobot as one number per frame
    np.testing.assert_array_equal(got["observation.missing.hand_grip"].reshape(13), np.isnan(grip))
    for key in CAMERAS:
        name = image_feature(key)
        images = got[name]  # LeRobot gives (C, H, W) float in [0, 1]
        assert images.shape == (13, 3, 12, 16), name
        pixels = np.rint(images * 255).astype(np.uint8).transpose(0, 2, 3, 1)
        want = np.concatenate([expected_rgb(e.series[key]) for e in eps])
        np.testing.assert_array_equal(pixels, want, err_msg=name)


def test_rate_and_action_space_reach_the_lerobot_dataset(tmp_path, stand_in):
    from unsnap.teleop.export import ActionSpace

    from .episodes import make_smooth_episode

    path = make_smooth_episode(tmp_path / "s", n=251)
    export_episodes(
        [path],
        out=tmp_path / "ds",
        format="lerobot",
        rate=20.0,
        action_space=ActionSpace("ee_abs", arms=("right",)),
    )
    ds = stand_in.made[0]
    assert ds.args["fps"] == 20 and [len(e) for e in ds.episodes] == [11]
    names = ds.args["features"]["action"]["names"]
    assert len(names) == 10 and names[0] == "right_abs_pos.0" and names[-1] == "right_gripper.0"
