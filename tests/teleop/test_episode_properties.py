"""Property tests of the episode loader: an episode whose files hold any bytes (a full disk,
a killed copy, a file from elsewhere), whose metadata is broken in one to three places, or
whose `.npz` is cut short, loads as an `Episode` or raises `ConfigError` naming the file,
never another exception. The same for the chunks a killed recording leaves."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.fuzz import PROPERTY_SETTINGS, broken
from unsnap.errors import ConfigError
from unsnap.teleop.recorder import FORMAT, FORMAT_VERSION, Episode, load_episode, save_episode

META = {"format": FORMAT, "version": FORMAT_VERSION, "rate_hz": 100.0, "complete": True}
SERIES = {"t": np.arange(5) * 0.01, "obs/right/q": np.zeros((5, 7))}


def _episode_files(folder: Path) -> Path:
    return save_episode(Episode(dict(SERIES), dict(META)), folder / "ep.npz")


def _load(path: Path) -> None:
    try:
        ep = load_episode(path)
    except ConfigError as e:
        assert str(path.parent) in str(e), e  # names the file (or the .parts folder)
        return
    assert isinstance(ep, Episode) and isinstance(ep.meta, dict)
    assert all(isinstance(v, np.ndarray) for v in ep.series.values())


ONE_BUG = settings(PROPERTY_SETTINGS, report_multiple_bugs=False)  # not an ExceptionGroup


@ONE_BUG
@given(data=st.binary(max_size=200))
def test_any_metadata_bytes_give_an_episode_or_a_config_error(tmp_path_factory, data):
    p = _episode_files(tmp_path_factory.mktemp("ep"))
    p.with_suffix(".json").write_bytes(data)
    _load(p)


@ONE_BUG
@given(data=st.data())
def test_broken_metadata_gives_an_episode_or_a_config_error(tmp_path_factory, data):
    p = _episode_files(tmp_path_factory.mktemp("ep"))
    p.with_suffix(".json").write_text(json.dumps(data.draw(broken(META))))
    _load(p)


@ONE_BUG
@given(data=st.binary(max_size=200), cut=st.integers(0, 4000))
def test_npz_bytes_or_a_cut_short_npz_give_an_episode_or_a_config_error(
    tmp_path_factory, data, cut
):
    p = _episode_files(tmp_path_factory.mktemp("ep"))
    whole = p.read_bytes()
    p.write_bytes(data if cut == 0 else whole[: cut % len(whole)])
    _load(p)


@ONE_BUG
@given(meta=st.binary(max_size=100), chunk=st.binary(max_size=100), which=st.booleans())
def test_a_killed_recordings_chunks_with_any_bytes_give_an_episode_or_a_config_error(
    tmp_path_factory, meta, chunk, which
):
    folder = tmp_path_factory.mktemp("ep")
    parts = folder / "ep.parts"
    parts.mkdir()
    good = _episode_files(folder / "src")
    # One of the two is garbage: the metadata, or the chunk beside valid metadata.
    (parts / "meta.json").write_bytes(json.dumps(META).encode() if which else meta)
    (parts / "chunk_000000.npz").write_bytes(chunk if which else good.read_bytes())
    _load(folder / "ep.npz")


def test_a_valid_episode_and_its_chunks_load(tmp_path):
    p = _episode_files(tmp_path)
    ep = load_episode(p)
    assert ep.meta == META and np.array_equal(ep.series["t"], SERIES["t"])
