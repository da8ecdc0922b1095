"""`unsnap teleop --robot iiwa --gripper hande --cell FILE`: what it refuses, that a
missing pyFRI surfaces before any camera or device is opened, and that a robot that never
sends an FRI packet ends the command with exit status 2 and its address, not a hang."""

from __future__ import annotations

import importlib.util
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import typer
import yaml
from typer.testing import CliRunner

from tests.teleop.fake_pyfri import write_pyfri
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.sources.recorded import RecordingWriter
from unsnap.robots.cell_config import EXAMPLE_CELL_YAML
from unsnap.robots.kuka.bindings import PYFRI_MODULES
from unsnap.robots.robotiq.sim_device import SimulatedHandE
from unsnap.robots.robotiq.sim_model import HandESimModel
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


@pytest.mark.parametrize("viewer", [[], ["--headless"]])
def test_missing_pyfri_fails_before_the_camera_with_exit_2(cli, tmp_path, cell_file, viewer):
    # with the viewer too: it draws the hardware cell from the session's Ticks
    if any(importlib.util.find_spec(m) for m in PYFRI_MODULES):
        pytest.skip("pyFRI is installed here")
    r = _run(cli, tmp_path, *HW, "--cell", str(cell_file), *viewer)
    assert r.exit_code == EXIT_USAGE, r.output
    assert "pyFRI" in r.output and "not installed" in r.output
    assert "recording folder" not in r.output  # the camera was never opened


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (HW + ["--headless"], "needs --cell FILE"),
        (["--robot", "iiwa", "--headless"], "--cell"),
        (["--gripper", "hande", "--headless"], "--cell"),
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


# ---------------------------------------------------------------------- a silent robot

# A robot that never sends a packet (tests/teleop/fake_pyfri.py).
SILENT_SCRIPT = "FakeRobotScript(phases=())"
RECEIVE_TIMEOUT_S = 0.5
CONNECT_TIMEOUT_S = 60.0


def _silent_cell(tmp_path: Path, hande_ports: dict[str, int]) -> Path:
    arms = {}
    for name, x, host, port in (
        ("left", -0.55, "192.0.2.10", 30200),
        ("right", 0.55, "192.0.2.11", 30201),
    ):
        arms[name] = {
            "base": {"position": [x, -0.75, 0.0], "rpy_deg": [0.0, 0.0, 90.0]},
            "iiwa": {
                "host": host,  # TEST-NET-1: nothing answers there
                "port": port,
                "sample_time": 0.005,
                "receive_timeout": RECEIVE_TIMEOUT_S,
                "connect_timeout": CONNECT_TIMEOUT_S,
            },
            "hande": {"transport": "tcp", "host": "127.0.0.1", "port": hande_ports[name]},
        }
    p = tmp_path / "silent-cell.yaml"
    p.write_text(yaml.safe_dump({"name": "silent", "arms": arms}), encoding="utf-8")
    return p


def _grey_recording(tmp_path: Path, frames: int = 60) -> Path:
    k = CameraIntrinsics(width=320, height=240, fx=300.0, fy=300.0, cx=159.5, cy=119.5)
    out = tmp_path / "cam"
    grey = np.full((k.height, k.width, 3), 128, np.uint8)
    wall = np.full((k.height, k.width), 1.0, np.float32)
    with RecordingWriter(out, k) as w:
        for i in range(frames):
            w.write(CameraFrame(timestamp_s=i / 30.0, color=grey, depth_m=wall, intrinsics=k))
    return out


@pytest.mark.slow  # MediaPipe loads, the affordances, one FRI process start
def test_a_silent_robot_exits_2_naming_its_address(cli, tmp_path, monkeypatch):
    if any(importlib.util.find_spec(m) for m in PYFRI_MODULES):
        pytest.skip("pyFRI is installed here: the stand-in would shadow it")
    fake_site = write_pyfri(tmp_path / "site", SILENT_SCRIPT)
    monkeypatch.syspath_prepend(str(fake_site))  # the spawned FRI process inherits sys.path
    sims = {
        n: SimulatedHandE(HandESimModel(activation_time=0.03, t0=time.monotonic())).start()
        for n in ("left", "right")
    }
    try:
        cell = _silent_cell(tmp_path, {n: s.port for n, s in sims.items()})
        camera = _grey_recording(tmp_path)
        r = CliRunner().invoke(
            cli, ["teleop", "--camera", str(camera), *HW, "--cell", str(cell), "--headless"]
        )
    finally:
        for s in sims.values():
            s.stop()
        sys.modules.pop("pyfri", None)
    assert r.exit_code == EXIT_USAGE, r.output
    assert "192.0.2.10:30200" in r.output  # the robot's address
    # what ended the wait: the receive timeout, not the connect timeout (nor a hang)
    assert f"receive timeout ({RECEIVE_TIMEOUT_S:g} s)" in r.output
