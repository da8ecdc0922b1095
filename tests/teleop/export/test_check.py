"""`unsnap export --check`: a good export passes; a file corrupted by hand (a wrong shape, a
NaN, a statistic that no longer matches, a wrong rate, a mask that is not boolean) fails,
exit 1, naming the file and the key."""

import json
import re

import h5py
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from unsnap.teleop.export_cli import export

from .episodes import make_episode, make_smooth_episode

app = typer.Typer()
app.command()(export)
app.command("noop")(lambda: None)
runner = CliRunner()


def _flat(output: str) -> str:
    return re.sub(r"\s+", " ", output)


@pytest.fixture(scope="module")
def good(tmp_path_factory):
    """A 20 Hz ee_delta export, normalised, of two demos with a lost hand (a mask)."""
    d = tmp_path_factory.mktemp("check")
    for i in range(2):
        make_smooth_episode(d / "in" / f"e{i}", n=251)
    r = runner.invoke(
        app,
        ["export", str(d / "in"), "--out", str(d / "ds"), "--rate", "20"]
        + ["--action-space", "ee_delta", "--normalize"],
    )
    assert r.exit_code == 0, r.output
    return d / "ds"


def _copy(good, tmp_path):
    import shutil

    out = tmp_path / "ds"
    shutil.copytree(good, out)
    return out


def _check(path) -> tuple[int, str]:
    r = runner.invoke(app, ["export", "--check", str(path)])
    assert "Traceback" not in r.output
    return r.exit_code, _flat(r.output)


def test_a_good_export_passes_every_check(good):
    code, out = _check(good)
    assert code == 0, out
    assert "every check passed" in out and "2 demos, 22 samples" in out
    for kind in ("shapes", "rate", "masks", "finite", "filters", "stats", "normalization"):
        assert re.search(rf"{kind} \S+ \d+ \S+ 0 ", out), kind
    code, out = _check(good / "demos.hdf5")  # the file itself
    assert code == 0, out


def test_raw_float32_export_with_next_obs_and_a_split_passes(tmp_path):
    eps = [make_episode(tmp_path / f"e{i}", n=20, seed=i, success=i == 0) for i in range(3)]
    r = runner.invoke(
        app,
        ["export", *map(str, eps), "--out", str(tmp_path / "ds"), "--float32", "--next-obs"]
        + ["--valid-fraction", "0.34"],
    )
    assert r.exit_code == 0, r.output
    code, out = _check(tmp_path / "ds")
    assert code == 0, out


def test_a_wrong_shape_is_named(good, tmp_path):
    ds = _copy(good, tmp_path)
    with h5py.File(ds / "demos.hdf5", "r+") as f:
        a = f["data/demo_1/obs/right_q"][()]
        del f["data/demo_1/obs/right_q"]
        f["data/demo_1/obs/right_q"] = a.reshape(-1)  # (N, 7) flattened to (7N,)
    code, out = _check(ds)
    assert code == 1
    assert "shapes: demos.hdf5: data/demo_1/obs/right_q: expected (11, 7), found (77,)" in out


def test_a_nan_is_named(good, tmp_path):
    ds = _copy(good, tmp_path)
    with h5py.File(ds / "demos.hdf5", "r+") as f:
        f["data/demo_0/obs/hand_T_world_target_pos"][3, 1] = np.nan
    code, out = _check(ds)
    assert code == 1
    assert (
        "finite: demos.hdf5: data/demo_0/obs/hand_T_world_target_pos: expected no NaN or inf, "
        "found 1 non-finite values" in out
    )


def test_a_statistic_that_does_not_match_the_data_is_named(good, tmp_path):
    ds = _copy(good, tmp_path)
    stats = json.loads((ds / "stats.json").read_text())
    stats["obs"]["left_q"]["mean"][2] += 0.01
    (ds / "stats.json").write_text(json.dumps(stats))
    code, out = _check(ds)
    assert code == 1
    assert "stats: stats.json: obs.left_q.mean[2]: expected" in out
    assert "(recomputed from the data)" in out
    assert out.count("FAILED") == 1  # nothing else is blamed


def test_actions_outside_the_normalised_range_are_named(good, tmp_path):
    ds = _copy(good, tmp_path)
    with h5py.File(ds / "demos.hdf5", "r+") as f:
        f["data/demo_0/actions"][0, 0] = 1.5
    code, out = _check(ds)
    assert code == 1
    assert "normalization: demos.hdf5: data/demo_0/actions: expected within [-1, 1]" in out


def test_a_wrong_rate_and_a_non_boolean_mask_are_named(good, tmp_path):
    ds = _copy(good, tmp_path)
    with h5py.File(ds / "demos.hdf5", "r+") as f:
        args = json.loads(f["data"].attrs["env_args"])
        args["env_kwargs"]["sample_period_s"] = 0.02  # says 50 Hz; the data is 20 Hz
        f["data"].attrs["env_args"] = json.dumps(args)
        m = f["data/demo_1/obs/hand_T_world_target_valid"][()]
        del f["data/demo_1/obs/hand_T_world_target_valid"]
        f["data/demo_1/obs/hand_T_world_target_valid"] = m.astype(np.float64)
    code, out = _check(ds)
    assert code == 1
    assert "rate: demos.hdf5: data/demo_0/timestamps: expected spacing 0.02 s (50 Hz)" in out
    assert "within 0.001 s, found 0.05 s between samples" in out
    assert "masks: demos.hdf5: data/demo_1/obs/hand_T_world_target_valid: expected bool" in out


def test_not_a_dataset_exits_2_naming_it(tmp_path):
    code, out = _check(tmp_path)
    assert code == 2 and "no demos.hdf5 (robomimic) in this folder" in out
    (tmp_path / "x.hdf5").write_text("not hdf5")
    code, out = _check(tmp_path / "x.hdf5")
    assert code == 2 and "x.hdf5" in out and "cannot be opened as HDF5" in out
    (tmp_path / "lr" / "meta").mkdir(parents=True)
    (tmp_path / "lr" / "meta" / "info.json").write_text("{}")
    code, out = _check(tmp_path / "lr")
    assert code == 2 and "this is a LeRobot dataset; --check reads robomimic HDF5 only" in out
    r = runner.invoke(app, ["export", str(tmp_path), "--check", str(tmp_path)])
    assert r.exit_code == 2 and "--check takes no episodes" in _flat(r.output)
