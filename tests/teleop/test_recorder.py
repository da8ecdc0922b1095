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


def test_streaming_writes_at_the_first_sample_and_every_wall_second(tmp_path):
    """A session slower than real time still flushes every second of wall time; a killed
    run's chunks load as one interrupted, unsuccessful episode."""
    wall = [100.0]
    flushed = []
    rec = EpisodeRecorder(
        period=0.01, stream_to=tmp_path / "ep", clock=lambda: wall[0], start_meta={"seed": 3}
    )
    rec.on_flush.append(lambda path, i, t: flushed.append((path.name, i, round(t, 6))))
    rec.add_start_meta({"arms": ["right"]})
    for k in range(40):  # 0.4 s of session time over 10 s of wall time
        wall[0] = 100.0 + 0.25 * k
        rec.record(k * 0.01, {"obs/x": float(k)})
    assert flushed[0] == ("chunk_000000.npz", 0, 0.0)  # at the first sample
    assert [i for _, i, _ in flushed] == list(range(10))  # then every 1 s of wall time
    assert [t for _, _, t in flushed] == [round(0.04 * i, 6) for i in range(10)]
    with pytest.raises(ConfigError, match="first chunk is already written"):
        rec.add_start_meta({"late": True})
    ep = load_episode(tmp_path / "ep.parts")  # the folder itself, or the recorded path
    assert ep.n == 37 and ep.series["obs/x"][-1] == 36.0  # up to the last flush
    assert ep.meta["complete"] is False and ep.meta["success"] is False
    assert ep.meta["failure"] == "interrupted"
    assert ep.meta["seed"] == 3 and ep.meta["arms"] == ["right"]
    assert load_episode(tmp_path / "ep").n == 37


def test_session_time_still_flushes_when_the_wall_clock_stands_still(tmp_path):
    rec = EpisodeRecorder(period=0.01, stream_to=tmp_path / "ep", clock=lambda: 0.0)
    for k in range(250):  # 2.5 s of session time in no wall time (faster than real time)
        rec.record(k * 0.01, {"obs/x": float(k)})
    assert len(list((tmp_path / "ep.parts").glob("chunk_*.npz"))) == 3  # t = 0, 1, 2 s
