"""`unsnap export`: help with an example, a dataset written, bad inputs refused by name."""

import re

import h5py
import typer
from typer.testing import CliRunner

from unsnap.teleop.export_cli import export

from .episodes import make_episode

app = typer.Typer()
app.command()(export)
app.command("noop")(lambda: None)  # two commands: `export` is then a sub-command by name
runner = CliRunner()


def test_help_has_an_example():
    r = runner.invoke(app, ["export", "--help"], env={"COLUMNS": "200"})
    assert r.exit_code == 0
    assert "Example: unsnap export runs/*.npz --format robomimic --out" in re.sub(
        r"\s+", " ", r.output
    )


def test_export_writes_a_robomimic_file_and_reports_it(tmp_path):
    eps = [make_episode(tmp_path / f"ep{i}", n=15, seed=i) for i in range(3)]
    out = tmp_path / "ds"
    r = runner.invoke(
        app, ["export", *map(str, eps), "--out", str(out), "--valid-fraction", "0.34"]
    )
    assert r.exit_code == 0, r.output
    assert "3 episodes (3 successful), 45 samples" in re.sub(r"\s+", " ", r.output)
    with h5py.File(out / "demos.hdf5") as f:
        assert f["data"].attrs["total"] == 45 and len(f["mask/valid"]) == 1


def test_bad_input_exits_2_naming_the_file(tmp_path):
    good = make_episode(tmp_path / "ep0")
    junk = tmp_path / "junk.csv"
    junk.write_text("a,b\n")
    r = runner.invoke(app, ["export", str(good), str(junk), "--out", str(tmp_path / "ds")])
    assert r.exit_code == 2
    assert "junk.csv" in r.output and "not an unsnap episode" in r.output
    assert not (tmp_path / "ds").exists()
    r = runner.invoke(app, ["export", str(good), "--format", "zarr", "--out", str(tmp_path / "ds")])
    assert r.exit_code == 2 and "unknown format 'zarr'" in r.output


def test_rate_action_space_arm_and_normalize(tmp_path):
    from .episodes import make_smooth_episode

    eps = [make_smooth_episode(tmp_path / "in" / f"e{i}", n=251) for i in range(2)]
    out = tmp_path / "ds"
    r = runner.invoke(
        app,
        ["export", str(tmp_path / "in"), "--out", str(out), "--rate", "20"]
        + ["--action-space", "ee_delta", "--arm", "right", "--normalize"],
    )
    assert r.exit_code == 0, r.output
    assert "2 episodes (2 successful), 22 samples" in re.sub(r"\s+", " ", r.output)
    with h5py.File(out / "demos.hdf5") as f:
        assert f["data/demo_0/actions"].shape == (11, 10)
    assert (out / "stats.json").exists() and len(eps) == 2
    r = runner.invoke(
        app, ["export", *map(str, eps), "--out", str(tmp_path / "x"), "--rate", "900"]
    )
    assert r.exit_code == 2 and "above the recorded 500 Hz" in r.output
    r = runner.invoke(
        app, ["export", str(eps[0]), "--out", str(tmp_path / "x"), "--action-space", "polar"]
    )
    assert r.exit_code == 2 and "unknown action space 'polar'" in r.output
