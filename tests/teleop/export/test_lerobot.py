"""LeRobot export: exercised only where `lerobot` imports; elsewhere its absence must give a
clear error that says how to install it, and write nothing."""

import importlib.util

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
