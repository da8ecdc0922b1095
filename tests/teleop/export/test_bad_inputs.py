"""Bad inputs fail with a message naming the file, and nothing is written."""

import sys

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

import unsnap.teleop.export.robomimic as rm
from unsnap.errors import ConfigError, MissingDependencyError
from unsnap.teleop.export import export_episodes
from unsnap.teleop.export.inputs import read_all
from unsnap.teleop.export.lerobot import fixed_rate
from unsnap.teleop.export_cli import export

from .episodes import make_episode


def _nothing_written(parent, out):
    assert not out.exists()
    assert not [p for p in parent.iterdir() if p.name.startswith(f".{out.name}.partial-")]


def test_a_non_episode_file_among_the_inputs_names_it_and_writes_nothing(tmp_path):
    good = make_episode(tmp_path / "ep0")
    notes = tmp_path / "notes.txt"
    notes.write_text("hello")
    out = tmp_path / "ds"
    with pytest.raises(ConfigError, match=r"notes\.txt: not an unsnap episode"):
        export_episodes([good, notes], out=out)
    _nothing_written(tmp_path, out)


def test_corrupt_npz_foreign_json_and_missing_sidecar(tmp_path):
    good = make_episode(tmp_path / "ep0")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a zip")
    bad.with_suffix(".json").write_text(good.with_suffix(".json").read_text())
    with pytest.raises(ConfigError, match=r"bad\.npz: not an unsnap episode \(cannot be read"):
        export_episodes([good, bad], out=tmp_path / "a")
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    other.with_suffix(".json").write_text('{"format": "something"}')
    with pytest.raises(ConfigError, match=r"other\.json: format: not an unsnap episode"):
        export_episodes([other], out=tmp_path / "b")
    lone = tmp_path / "lone.npz"
    np.savez(lone, t=np.zeros(3))
    with pytest.raises(ConfigError, match=r"lone\.json.*not found"):
        export_episodes([lone], out=tmp_path / "c")
    broken = tmp_path / "broken.npz"
    np.savez(broken, t=np.zeros(3))
    broken.with_suffix(".json").write_text("{nope")
    with pytest.raises(ConfigError, match=r"broken\.npz: not an unsnap episode"):
        export_episodes([broken], out=tmp_path / "d")
    for d in "abcd":
        _nothing_written(tmp_path, tmp_path / d)


def test_episodes_that_disagree_are_refused(tmp_path):
    a = make_episode(tmp_path / "a")
    b = make_episode(tmp_path / "b", extra_key="obs/extra")
    with pytest.raises(ConfigError, match=r"b\.npz: series differ from a\.npz's: \['obs/extra'\]"):
        read_all([a, b])
    with pytest.raises(ConfigError, match="given twice"):
        read_all([a, a])
    assert len(read_all([a, a.with_suffix(".json")])) == 1  # both files of one episode
    with pytest.raises(ConfigError, match="no episode"):
        (tmp_path / "empty").mkdir()
        read_all([tmp_path / "empty"])


def test_unknown_format_action_and_existing_output(tmp_path):
    a = make_episode(tmp_path / "a")
    with pytest.raises(ConfigError, match="unknown format 'zarr'"):
        export_episodes([a], out=tmp_path / "x", format="zarr")
    with pytest.raises(ConfigError, match=r"unknown action series \['action/nope'\]"):
        export_episodes([a], out=tmp_path / "x", actions=["action/nope"])
    _nothing_written(tmp_path, tmp_path / "x")
    out = tmp_path / "ds"
    export_episodes([a], out=out)
    before = (out / "demos.hdf5").read_bytes()
    with pytest.raises(ConfigError, match="not empty; choose another --out or pass --overwrite"):
        export_episodes([a, make_episode(tmp_path / "b")], out=out)
    assert (out / "demos.hdf5").read_bytes() == before
    s = export_episodes([a, make_episode(tmp_path / "b")], out=out, overwrite=True)
    assert s.episodes == 2


def test_an_error_while_writing_leaves_nothing_and_keeps_the_old_output(tmp_path, monkeypatch):
    a = make_episode(tmp_path / "a")
    out = tmp_path / "deep" / "er" / "ds"
    real = rm._dataset
    calls = {"n": 0}

    def failing(*args, **kw):
        calls["n"] += 1
        if calls["n"] > 5:
            raise OSError("disk full")
        return real(*args, **kw)

    monkeypatch.setattr(rm, "_dataset", failing)
    with pytest.raises(OSError, match="disk full"):
        export_episodes([a], out=out)
    assert not (tmp_path / "deep").exists()  # the parents it made are gone too
    monkeypatch.setattr(rm, "_dataset", real)
    export_episodes([a], out=out)
    before = (out / "demos.hdf5").read_bytes()
    monkeypatch.setattr(rm, "_dataset", failing)
    calls["n"] = 0
    with pytest.raises(OSError, match="disk full"):
        export_episodes([a], out=out, overwrite=True)
    assert (out / "demos.hdf5").read_bytes() == before
    assert [p.name for p in out.parent.iterdir()] == ["ds"]


def test_missing_h5py_names_the_extra(tmp_path, monkeypatch):
    a = make_episode(tmp_path / "a")
    monkeypatch.setitem(sys.modules, "h5py", None)
    with pytest.raises(MissingDependencyError, match=r"unsnap\[dataset\]"):
        export_episodes([a], out=tmp_path / "ds")
    _nothing_written(tmp_path, tmp_path / "ds")


def test_fixed_rate_for_lerobot(tmp_path):
    a = read_all([make_episode(tmp_path / "a", period=0.02)])
    assert fixed_rate(a) == 50
    odd = read_all([make_episode(tmp_path / "b", period=0.03)])
    with pytest.raises(ConfigError, match="not 1/integer Hz"):
        fixed_rate(odd)


def test_the_cli_without_h5py_exits_2_naming_the_extra(tmp_path, monkeypatch):
    a = make_episode(tmp_path / "a")
    app = typer.Typer()
    app.command()(export)
    app.command("noop")(lambda: None)  # two commands: `export` is then a sub-command by name
    monkeypatch.setitem(sys.modules, "h5py", None)  # `import h5py` now raises ImportError
    r = CliRunner().invoke(
        app,
        ["export", str(a), "--format", "robomimic", "--out", str(tmp_path / "ds")],
        env={"COLUMNS": "200"},
    )
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    assert r.exit_code == 2, r.output
    out = " ".join(r.output.split())
    assert "pip install 'unsnap[dataset]'" in out and "'h5py'" in out, out
    assert "Traceback" not in r.output
    _nothing_written(tmp_path, tmp_path / "ds")
