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


def test_a_folder_exports_its_interrupted_recording_as_one_episode(tmp_path):
    import numpy as np

    from unsnap.teleop.recorder import EpisodeRecorder

    make_episode(tmp_path / "runs" / "done", n=10)
    rec = EpisodeRecorder(period=0.02, stream_to=tmp_path / "runs" / "cut", flush_period=0.1)
    rec.add_start_meta({"arms": ["left", "right"]})
    src = make_episode(tmp_path / "tmp" / "src", n=30)
    rows = np.load(src)
    for i in range(30):  # the same series as a saved episode, streamed, never saved
        rec.record(
            float(rows["t"][i]), {k.replace("__", "/"): rows[k][i] for k in rows.files if k != "t"}
        )
    chunks = sorted((tmp_path / "runs" / "cut.parts").glob("chunk_*.npz"))
    assert len(chunks) >= 5  # every 0.1 s of the 0.58 s
    n_cut = sum(len(np.load(c)["t"]) for c in chunks)
    assert 20 < n_cut < 30  # up to the last flush
    r = runner.invoke(app, ["export", str(tmp_path / "runs"), "--out", str(tmp_path / "ds")])
    assert r.exit_code == 0, r.output
    assert (
        f"2 episodes (1 successful, 1 interrupted (recording cut off)), {10 + n_cut} samples"
        in re.sub(r"\s+", " ", r.output)
    )
    with h5py.File(tmp_path / "ds" / "demos.hdf5") as f:
        assert [f[f"data/demo_{i}"].attrs["source"] for i in range(2)] == ["cut.parts", "done.npz"]
        assert f["data/demo_0"].attrs["failure"] == "interrupted"
        assert list(f["mask/success"][()]) == [b"demo_1"]
