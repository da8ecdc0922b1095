"""`unsnap teleop --robot iiwa --gripper hande --cell FILE`: what it refuses, and that a
missing pyFRI surfaces before any camera or device is opened."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from unsnap.robots.cell_config import EXAMPLE_CELL_YAML
from unsnap.robots.kuka.bindings import PYFRI_MODULES
from unsnap.teleop.teleop_cli import EXIT_USAGE, teleop

HW = ["--robot", "iiwa", "--gripper", "hande"]


@pytest.fixture(scope="module")
def cli() -> typer.Typer:
    app = typer.Typer()
    app.command("teleop")(teleop)
    app.command("other")(lambda: None)  # two commands: `teleop` stays a sub-command
    return app


@pytest.fixture
def cell_file(tmp_path: Path) -> Path:
    p = tmp_path / "cell.yaml"
    p.write_text(EXAMPLE_CELL_YAML, encoding="utf-8")
    return p


def _run(cli: typer.Typer, tmp_path: Path, *args: str):
    # A camera that cannot be opened: an error about pyFRI or the cell file proves the
    # hardware is checked before the camera.
    camera = str(tmp_path / "no-such-recording")
    return CliRunner().invoke(cli, ["teleop", "--camera", camera, *args])


def test_missing_pyfri_fails_before_the_camera_with_exit_2(cli, tmp_path, cell_file):
    if any(importlib.util.find_spec(m) for m in PYFRI_MODULES):
        pytest.skip("pyFRI is installed here")
    r = _run(cli, tmp_path, *HW, "--cell", str(cell_file), "--headless")
    assert r.exit_code == EXIT_USAGE, r.output
    assert "pyFRI" in r.output and "not installed" in r.output
    assert "recording folder" not in r.output  # the camera was never opened


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (HW + ["--headless"], "needs --cell FILE"),
        (["--robot", "iiwa", "--headless"], "--cell"),
        (["--gripper", "hande", "--headless"], "--cell"),
        (HW + ["--cell", "{cell}"], "--headless"),
        (["--robot", "iiwa", "--cell", "{cell}", "--headless"], "simulated gripper needs"),
        (["--gripper", "hande", "--cell", "{cell}", "--headless"], "simulated arms are not"),
        (["--cell", "{cell}", "--headless"], "--cell is read with --robot iiwa"),
        (HW + ["--cell", "{missing}", "--headless"], "cannot read the cell file"),
    ],
)
def test_refuses_what_it_cannot_run(cli, tmp_path, cell_file, args, message):
    args = [a.format(cell=cell_file, missing=tmp_path / "nope.yaml") for a in args]
    r = _run(cli, tmp_path, *args)
    assert r.exit_code == EXIT_USAGE, r.output
    assert message in r.output


def test_a_bad_cell_file_names_the_file_and_the_field(cli, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(EXAMPLE_CELL_YAML.replace("sample_time: 0.005", "sample_time: 0.003", 1))
    r = _run(cli, tmp_path, *HW, "--cell", str(bad), "--headless")
    assert r.exit_code == EXIT_USAGE, r.output
    assert "bad.yaml" in r.output and "arms.left.iiwa.sample_time" in r.output


def test_help_names_the_cell_option(cli):
    r = CliRunner().invoke(cli, ["teleop", "--help"])
    assert r.exit_code == 0, r.output
    assert "--cell" in r.output and "pyFRI" in r.output
