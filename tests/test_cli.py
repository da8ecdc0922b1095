"""Smoke tests of the `unsnap` command: help of every command, and the README's main command."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from unsnap.cli import _mount_subapps, app

runner = CliRunner()
README = Path(__file__).resolve().parents[1] / "README.md"
COMMANDS = (
    "demo",
    "cell",
    "view",
    "operator",
    "controller",
    "export",
    "record-camera",
    "experiment",
    "teleop",
    "collect",
)


def test_help_lists_commands():
    _mount_subapps()
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0, r.output
    for cmd in COMMANDS:
        assert cmd in r.output


@pytest.mark.parametrize("cmd", [*COMMANDS, "affordance directions", "affordance grasps"])
def test_every_command_has_help_with_an_example(cmd):
    _mount_subapps()
    r = runner.invoke(app, [*cmd.split(), "--help"])
    assert r.exit_code == 0, r.output
    assert "Example" in r.output or "example" in r.output


def test_install_hints_in_help_keep_their_extra():
    """rich reads [ray] as markup and would print `pip install 'unsnap'`: the extra stays."""
    _mount_subapps()
    r = runner.invoke(app, ["collect", "--help"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    assert "pip install 'unsnap[ray]'" in r.output


def test_demo_rejects_an_unknown_method_naming_the_choices():
    r = runner.invoke(app, ["demo", "--headless", "--method", "magic"])
    assert r.exit_code == 2
    assert "proposed" in r.output and "baseline" in r.output


def test_cell_lists_both_arms_and_the_appliance():
    r = runner.invoke(app, ["cell"])
    assert r.exit_code == 0, r.output
    assert "left" in r.output and "right" in r.output and "front_cover" in r.output


@pytest.mark.slow
def test_readme_main_command_runs_a_whole_disassembly():
    text = README.read_text()
    m = re.search(r"<!-- main-command -->\n```\n(.+)\n```", text)
    assert m, "README has no main command"
    # Run the unsnap part of it with this interpreter (the venv set-up is CI's job).
    unsnap_part = m.group(1).split("&&")[-1].strip()
    args = shlex.split(unsnap_part)
    assert args[0].endswith("unsnap")
    out = subprocess.run(
        [sys.executable, "-m", "unsnap.cli", *args[1:]], capture_output=True, text=True, timeout=600
    )
    assert out.returncode == 0, out.stdout + out.stderr
    assert "SUCCESS" in out.stdout and "part released" in out.stdout


def _no_session(*args, **kwargs):
    pytest.fail("the session was built: the bad input should have been refused before it")


@pytest.mark.parametrize("cmd", [["demo", "--headless"], ["cell"], ["teleop", "--headless"]])
def test_a_negative_seed_is_refused_naming_the_flag_and_range(cmd, monkeypatch):
    monkeypatch.setattr("unsnap.teleop.build.build_session", _no_session)
    _mount_subapps()
    r = runner.invoke(app, [*cmd, "--seed", "-1"])
    assert r.exit_code == 2, r.output
    assert "--seed" in r.output and "greater than or equal to 0" in r.output
    assert "Traceback" not in r.output


def test_demo_record_under_a_file_is_refused_before_the_session(tmp_path, monkeypatch):
    monkeypatch.setattr("unsnap.teleop.build.build_session", _no_session)
    blocker = tmp_path / "notes.txt"
    blocker.write_text("a file, not a folder")
    r = runner.invoke(app, ["demo", "--headless", "--record", str(blocker / "runs" / "ep")])
    assert r.exit_code == 2, r.output
    flat = " ".join(r.output.split())
    assert "--record" in flat and "notes.txt" in flat and "is a file, not a folder" in flat
    assert "Traceback" not in r.output


def test_demo_record_where_no_file_can_be_made_is_refused_before_the_session(monkeypatch):
    monkeypatch.setattr("unsnap.teleop.build.build_session", _no_session)
    r = runner.invoke(app, ["demo", "--headless", "--record", "/proc/unsnap_episode"])
    assert r.exit_code == 2, r.output
    flat = " ".join(r.output.split())
    assert (
        "--record" in flat
        and "cannot create a file in '/proc'" in flat
        and "unsnap_episode" in flat
    )


def test_demo_on_a_missing_assembly_file_names_it():
    r = runner.invoke(app, ["demo", "--headless", "--assembly", "no/such/unit.yaml"])
    assert r.exit_code == 2
    assert "no such assembly file" in r.output and "unit.yaml" in r.output


def test_demo_refuses_an_assembly_that_does_not_fit_before_the_session(tmp_path):
    """A cover of 20 kg: the arm's payload and the mount's rating are named, by part."""
    from unsnap.assembly.builtin import builtin_path

    text = builtin_path().read_text()
    assert text.count("mass: 1.5\n") == 1
    path = tmp_path / "heavy_cover.yaml"
    path.write_text(text.replace("mass: 1.5\n", "mass: 20.0\n"))
    r = runner.invoke(app, ["demo", "--headless", "--assembly", str(path)])
    assert r.exit_code == 2, r.output
    out = " ".join(r.output.split())
    assert "heavy_cover.yaml" in out and "does not fit the cell" in out
    assert "front_cover: 20.0 kg" in out and "payload of 14 kg" in out
    assert "SUCCESS" not in out and "FAILED" not in out  # no session ran
