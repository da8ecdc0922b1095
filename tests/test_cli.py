"""Smoke tests of the `unsnap` command: help, and the README's main command."""

import re
import shlex
import subprocess
import sys
from pathlib import Path

from typer.testing import CliRunner

from unsnap.cli import _mount_subapps, app

runner = CliRunner()
README = Path(__file__).resolve().parents[1] / "README.md"


def test_help_lists_commands():
    _mount_subapps()
    r = runner.invoke(app, ["--help"])
    assert r.exit_code == 0, r.output
    for cmd in ("demo", "cell"):
        assert cmd in r.output


def test_demo_headless_reports_both_arms_and_the_appliance():
    r = runner.invoke(app, ["demo", "--headless", "--seconds", "1"])
    assert r.exit_code == 0, r.output
    assert "left" in r.output and "right" in r.output
    assert "housing" in r.output and "real time" in r.output


def test_demo_rejects_out_of_range_duration():
    r = runner.invoke(app, ["demo", "--seconds", "-1"])
    assert r.exit_code != 0
    assert "seconds" in r.output


def test_readme_main_command_runs():
    text = README.read_text()
    m = re.search(r"<!-- main-command -->\n```\n(.+)\n```", text)
    assert m, "README has no main command"
    # Run the unsnap part of it with this interpreter (the venv set-up is CI's job).
    unsnap_part = m.group(1).split("&&")[-1].strip()
    args = shlex.split(unsnap_part)
    assert args[0].endswith("unsnap")
    out = subprocess.run(
        [sys.executable, "-m", "unsnap.cli", *args[1:]], capture_output=True, text=True, timeout=300
    )
    assert out.returncode == 0, out.stderr
    assert "simulated" in out.stdout
