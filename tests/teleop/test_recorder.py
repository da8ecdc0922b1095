"""Episodes round-trip exactly and bad files fail with clear errors."""

import json

import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.teleop.recorder import EpisodeRecorder, load_episode


def test_episode_round_trips_exactly(tmp_path):
    rec = EpisodeRecorder(period=0.01, units={"obs/right/q": "rad"})
    rng = np.random.default_rng(0)
    rows = []
    for k in range(50):
        t = k * 0.004
        if rec.due(t):
            s = {
                "obs/right/q": rng.normal(size=7),
                "obs/hand/T_world_target": np.full((4, 4), np.nan),
            }
            rows.append((t, s))
            rec.record(t, s)
    path = rec.save(tmp_path / "ep0", {"success": True, "failure": None})
    ep = load_episode(path)
    assert ep.n == len(rows) == 17  # every third 4 ms tick is >= 10 ms after the last
    np.testing.assert_array_equal(ep.series["t"], [t for t, _ in rows])
    np.testing.assert_array_equal(
        ep.series["obs/right/q"], np.stack([s["obs/right/q"] for _, s in rows])
    )
    assert np.isnan(ep.series["obs/hand/T_world_target"]).all()
    assert ep.meta["success"] is True and ep.meta["units"]["obs/right/q"] == "rad"


def test_changing_keys_mid_episode_is_refused():
    rec = EpisodeRecorder()
    rec.record(0.0, {"a": 1.0})
    with pytest.raises(ConfigError, match="keys changed"):
        rec.record(0.1, {"b": 1.0})


def test_missing_or_foreign_files_give_clear_errors(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_episode(tmp_path / "nope.npz")
    rec = EpisodeRecorder()
    rec.record(0.0, {"a": 1.0})
    p = rec.save(tmp_path / "x", {})
    meta = json.loads(p.with_suffix(".json").read_text())
    meta["format"] = "something-else"
    p.with_suffix(".json").write_text(json.dumps(meta))
    with pytest.raises(ConfigError, match="format"):
        load_episode(p)
