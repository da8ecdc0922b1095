"""`unsnap experiment` over assembly files (issue 20): which files a folder or glob names,
the per-assembly report (success, failures, the release force measured against the
prediction), and a short run on a generated assembly through the command."""

from __future__ import annotations

import json
import math

import pytest
import typer
from typer.testing import CliRunner

from unsnap.errors import ConfigError
from unsnap.experiments.assemblies import (
    RELEASE_TOLERANCE,
    overall,
    resolve_assemblies,
    summarise_assemblies,
)
from unsnap.experiments.cli import experiment
from unsnap.experiments.generate import write_generated
from unsnap.experiments.methods import PROPOSED
from unsnap.experiments.trial import TrialRecord, TrialSpec, _error_record

app = typer.Typer(add_completion=False)
app.command()(experiment)
runner = CliRunner()


def test_a_folder_a_glob_or_a_file(tmp_path):
    for name in ("b.yaml", "a.yml", "notes.txt"):
        (tmp_path / name).write_text("x")
    assert resolve_assemblies(str(tmp_path)) == [str(tmp_path / "a.yml"), str(tmp_path / "b.yaml")]
    assert resolve_assemblies(str(tmp_path / "*.yaml")) == [str(tmp_path / "b.yaml")]
    assert resolve_assemblies(str(tmp_path / "b.yaml")) == [str(tmp_path / "b.yaml")]
    with pytest.raises(ConfigError, match=r"--assemblies: no \.yaml or \.yml file matches"):
        resolve_assemblies(str(tmp_path / "*.json"))
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ConfigError, match=r"has no \.yaml or \.yml file"):
        resolve_assemblies(str(empty))


def _record(assembly: str, seed: int, success: bool, measured: float, predicted: float):
    r = _error_record(TrialSpec(PROPOSED, seed, assembly=f"{assembly}.yaml"), RuntimeError("x"))
    r.assembly = assembly
    r.success = success
    r.failure = None if success else "mount_overload"
    r.peak_release_force_N = measured
    r.predicted_release_force_N = predicted
    r.peak_mount_force_disassembly_N = 100.0 + seed
    return r


def test_the_report_per_assembly_compares_measured_and_predicted_release():
    recs: list[TrialRecord] = [
        _record("a", 0, True, 50.0, 48.0),
        _record("a", 1, True, 54.0, 48.0),  # mean 52 / 48 = 1.083: agrees
        _record("b", 0, False, 30.0, 20.0),  # 1.5: does not
        _record("c", 0, True, math.nan, 20.0),  # no hook truth: no ratio
    ]
    rows = summarise_assemblies(recs)
    assert [r["assembly"] for r in rows] == ["a", "b", "c"]
    a, b, c = rows
    assert (a["trials"], a["successes"]) == (2, 2)
    assert a["release_ratio"] == pytest.approx(52.0 / 48.0)
    assert a["release_agrees"] and abs(a["release_ratio"] - 1) <= RELEASE_TOLERANCE
    assert b["failures"] == {"mount_overload": 1} and not b["release_agrees"]
    assert math.isnan(c["release_ratio"]) and not c["release_agrees"]
    o = overall(rows)["proposed"]
    assert o == {
        "assemblies": 3,
        "trials": 4,
        "successes": 3,
        "all_succeeded": 2,
        "release_agrees": 1,
    }


def test_assembly_and_assemblies_are_exclusive_and_a_bad_file_fails_first(tmp_path):
    r = runner.invoke(
        app, ["--assembly", "x.yaml", "--assemblies", "d", "--out", str(tmp_path / "o")]
    )
    assert r.exit_code == 2 and "give --assembly or --assemblies, not both" in r.output
    r = runner.invoke(
        app, ["--assembly", str(tmp_path / "none.yaml"), "--out", str(tmp_path / "o")]
    )
    assert r.exit_code == 2 and "none.yaml" in r.output and "no such assembly file" in r.output
    assert not (tmp_path / "o").exists()


@pytest.mark.slow
def test_a_run_over_a_generated_assembly_writes_the_per_assembly_report(tmp_path):
    folder = tmp_path / "gen"
    folder.mkdir()
    write_generated(1, folder / "g1.yaml")
    out = tmp_path / "exp"
    args = ["-m", "proposed", "--trials", "1", "--workers", "1", "--no-fiducial"]
    r = runner.invoke(app, [*args, "--assemblies", str(folder), "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert "generated_1" in r.output and "per assembly" in r.output
    res = json.loads((out / "assemblies.json").read_text())
    (row,) = res["assemblies"]
    assert row["assembly"] == "generated_1" and row["file"] == str(folder / "g1.yaml")
    assert row["successes"] == 1, row
    assert row["predicted_release_force_N"] > 5.0 and row["peak_release_force_N"] > 5.0
    trial = json.loads((out / "results.json").read_text())["trials"][0]
    assert trial["assembly"] == "generated_1"
    assert "| generated_1 | proposed | 1/1 |" in (out / "assemblies.md").read_text()
