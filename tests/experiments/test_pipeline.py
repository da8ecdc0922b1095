"""End to end on tiny runs: the command writes every output; failures are classified on
forced failures; worker processes give the same records as this process."""

import csv
import json
import math

import pytest
import typer
from typer.testing import CliRunner

from unsnap.errors import ConfigError
from unsnap.experiments.cli import experiment
from unsnap.experiments.fiducial import FiducialConfig
from unsnap.experiments.methods import BASELINE
from unsnap.experiments.report import summarise
from unsnap.experiments.runner import ExperimentConfig, run_trials
from unsnap.experiments.trial import TrialSpec, run_trial
from unsnap.teleop.session_config import MonitorConfig

app = typer.Typer(add_completion=False)
app.command()(experiment)
runner = CliRunner()

OUTPUTS = (
    "results.json",
    "results.csv",
    "summary.md",
    "summary.csv",
    "summary.json",
    "deviation.png",
    "deviation_means.png",
    "success.png",
    "peak_forces.png",
    "marker_deviation.png",
)


def test_help_has_an_example():
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0, r.output
    assert "Example: unsnap experiment" in r.output and "--ablation" in r.output


def test_unknown_method_is_a_clear_error():
    r = runner.invoke(app, ["--methods", "fancy", "--trials", "1"])
    assert r.exit_code == 2
    assert "unknown method 'fancy'" in r.output and "baseline" in r.output


def test_one_trial_writes_every_output(tmp_path):
    out = tmp_path / "exp"
    args = ["-m", "baseline", "--trials", "1", "--workers", "1", "--timeout", "1"]
    r = runner.invoke(app, [*args, "--fiducial-period", "0.25", "--out", str(out)])
    assert r.exit_code == 0, r.output
    for name in OUTPUTS:
        assert (out / name).stat().st_size > 0, name
    for png in out.glob("*.png"):
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    res = json.loads((out / "results.json").read_text())
    (trial,) = res["trials"]
    # Forced failure: 1 s is too short to grasp the cover, so the session times out.
    assert trial["method"] == "baseline" and trial["seed"] == 0
    assert not trial["success"] and trial["failure"] == "timeout"
    assert trial["duration_s"] == pytest.approx(1.0, abs=0.01)
    assert len(trial["deviation_scaled"]) == len(res["scaled_time_s"]) == 161
    assert trial["marker_frames"] >= 4 and trial["marker_detection_rate"] == 1.0
    assert trial["marker_deviation_error_rms"] < 0.004
    summary = json.loads((out / "summary.json").read_text())
    (s,) = summary["methods"]
    assert s["failures"]["timeout"] == 1 and s["success_rate"] == 0.0
    assert s["disassembly_time_s"]["n"] == 0 and s["peak_mount_force_disassembly_N"]["n"] == 1
    with (out / "results.csv").open() as fh:
        (row,) = list(csv.DictReader(fh))
    assert row["failure"] == "timeout" and float(row["peak_mount_force_disassembly_N"]) >= 0.0
    md = (out / "summary.md").read_text()
    assert "| baseline | single | yes | position | 0/1 (0 %) | timeout 1 |" in md
    assert "unsnap experiment --methods baseline --trials 1" in md


def test_a_mount_overload_is_classified_and_counted():
    # any motion of the gripper exceeds 0.05 N m (a force limit below the predicted pull
    # is refused before the session: teleop.fit)
    monitors = MonitorConfig(mount_torque_limit=0.05)
    rec = run_trial(TrialSpec(BASELINE, 0, timeout=3.0, fiducial=None, monitors=monitors))
    assert not rec.success and rec.failure == "mount_overload", rec.failure_note
    assert rec.mount_torque_limit_Nm == 0.05 and "N m at the mount" in rec.failure_note
    assert math.isnan(rec.peak_mount_force_fixation_N)  # single arm: no fixing arm
    (s,) = summarise([rec], [BASELINE])
    assert s["failures"]["mount_overload"] == 1 and s["successes"] == 0


def test_a_trial_that_raises_is_recorded_not_lost():
    rec = run_trial(TrialSpec(BASELINE, 0, timeout=1.0, fiducial=FiducialConfig(body="nope")))
    assert rec.failure == "error" and "nope" in (rec.failure_reason or "")


def test_experiment_config_checks_its_inputs():
    with pytest.raises(ConfigError, match="trials"):
        ExperimentConfig(methods=(BASELINE,), trials=0)
    with pytest.raises(ConfigError, match="methods"):
        ExperimentConfig(methods=())
    with pytest.raises(ConfigError, match="workers"):
        run_trials([], workers=0)


@pytest.mark.slow
def test_worker_processes_give_the_records_of_this_process():
    specs = [TrialSpec(BASELINE, s, timeout=0.5, fiducial=None) for s in (0, 1)]
    spawned = run_trials(specs, workers=2)
    assert [r.seed for r in spawned] == [0, 1]
    here = run_trial(specs[1]).row()
    there = spawned[1].row()
    here.pop("wall_time_s"), there.pop("wall_time_s")
    assert json.dumps(here, sort_keys=True) == json.dumps(there, sort_keys=True)  # NaN == NaN
