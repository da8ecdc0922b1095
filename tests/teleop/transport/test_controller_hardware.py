"""`unsnap controller --robot iiwa --gripper hande --cell FILE` against the fake FRI client
(a stand-in `pyfri` module on the path: each arm's FRI process gets its own scripted robot)
and simulated Hand-Es over Modbus TCP, driven by `unsnap operator` in another process over
zenoh on loopback: the remote hand moves the fixation arm to a grasp (the controller prints
the phase), the Ticks go out to a viewer, and the session ends by its timeout with every
device disconnected; --record saves the episode from the session's Ticks. What it refuses, and that it refuses before connecting anything."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from tests.teleop.fake_pyfri import write_pyfri
from unsnap.robots.cell_config import EXAMPLE_CELL_YAML
from unsnap.robots.robotiq.sim_device import SimulatedHandE
from unsnap.robots.robotiq.sim_model import HandESimModel
from unsnap.teleop.recorder import load_episode

from .ports import free_port
from .procs import start, stop, wait_line

NS = "unsnap/hw"
HW = ["--robot", "iiwa", "--gripper", "hande"]

# A robot that commands for 10 minutes (tests/teleop/fake_pyfri.py).
COMMANDING_SCRIPT = (
    "FakeRobotScript(phases=default_phases(commanding=600.0), sample_time=0.005, realtime=True)"
)


def _cell(tmp_path: Path, hande_ports: dict[str, int]) -> Path:
    arms = {}
    for name, x, port in (("left", -0.55, 30200), ("right", 0.55, 30201)):
        arms[name] = {
            "base": {"position": [x, -0.75, 0.0], "rpy_deg": [0.0, 0.0, 90.0]},
            "iiwa": {
                "host": "127.0.0.1",
                "port": port,
                "sample_time": 0.005,
                "stale_timeout": 1.0,  # two cores shared with the test: no stale-state trips
            },
            "hande": {"transport": "tcp", "host": "127.0.0.1", "port": hande_ports[name]},
        }
    p = tmp_path / "cell.yaml"
    p.write_text(yaml.safe_dump({"name": "fake-cell", "arms": arms}), encoding="utf-8")
    return p


@pytest.mark.slow  # two processes, the affordances, the FRI processes' start
def test_the_controller_drives_the_hardware_cell_for_a_remote_operator(tmp_path, monkeypatch):
    pytest.importorskip("zenoh", reason="eclipse-zenoh (extra `zenoh`) not installed")
    # The stand-in goes first on the child processes' path, before site-packages: it is
    # the one they import even where the real pyFRI is installed.
    site = write_pyfri(tmp_path / "site", COMMANDING_SCRIPT)
    monkeypatch.setenv("PYTHONPATH", f"{site}:{':'.join(sys.path)}")
    sims = {
        n: SimulatedHandE(HandESimModel(activation_time=0.03, t0=time.monotonic())).start()
        for n in ("left", "right")
    }
    ep = f"tcp/127.0.0.1:{free_port()}"
    clog = tmp_path / "ctrl.log"
    report_path = tmp_path / "report.json"
    try:
        cell = _cell(tmp_path, {n: s.port for n, s in sims.items()})
        ctrl = start(
            "controller",
            *("--listen", ep, "--namespace", NS, *HW, "--cell", str(cell)),
            *("--timeout", "8", "--wait-operator", "300", "--json", str(report_path)),
            *("--record", str(tmp_path / "ep")),
            log=clog,
        )
        op = start(
            "operator",
            *("--connect", ep, "--namespace", NS, "--connect-timeout", "120"),
            *("--first-view-timeout", "300", "--seed", "3"),
            log=tmp_path / "op.log",
        )
        try:
            wait_line(clog, r"phase fixation grasp", ctrl)
            code = ctrl.wait(300)
            op.wait(60)
        finally:
            stop(op)
            stop(ctrl)
        requests = {n: s.requests for n, s in sims.items()}
    finally:
        for s in sims.values():
            s.stop()
    text = clog.read_text()
    report = json.loads(report_path.read_text())
    link = report["link"]
    print(
        f"exit {code}; {link['commands_received']} hand commands; "
        f"{link['tick_feed']['messages']} ticks, {link['tick_feed']['bytes_per_s'] / 1000:.0f} "
        f"kB/s; Hand-E requests {requests}; transitions "
        f"{[t['to'] for t in report['transitions']]}"
    )
    assert code == 1, text  # the timeout ends it: no part comes off a fake cell
    assert report["failure"] == "timeout", text
    assert link["commands_received"] > 50, text
    assert report["transitions"][0]["to"] == "fixation grasp", report["transitions"]
    assert link["tick_feed"]["messages"] > 50
    assert all(n > 0 for n in requests.values())  # both grippers were driven over Modbus
    assert "hardware fault" not in text
    # --record: the episode of the hardware session, from its Ticks (no ground truth)
    episode = load_episode(report["episode"])
    assert episode.meta["complete"] and episode.meta["failure"] == "timeout"
    assert not any(k.startswith("truth/") for k in episode.series)
    q = episode.series["obs/left/q"]
    assert episode.n > 100 and q.shape == (episode.n, 7)
    assert np.abs(q[-1] - q[0]).max() > 0.01  # the fixation arm moved toward its grasp
    assert (np.diff(episode.series["t"]) > 0).all()  # one sample per tick (hardware time)
    widths = episode.series["obs/left/gripper_width"]
    assert np.isfinite(widths).all() and 0.0 <= widths.min() <= widths.max() <= 0.051


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--cell", "{cell}"], "--cell is read with --robot iiwa"),
        (HW, "needs --cell FILE"),
        (["--robot", "iiwa", "--cell", "{cell}"], "simulated gripper needs"),
    ],
)
def test_the_controller_refuses_what_it_cannot_run(tmp_path, args, message):
    import typer

    from unsnap.teleop.transport_cli import EXIT_USAGE, controller

    cell = tmp_path / "cell.yaml"
    cell.write_text(EXAMPLE_CELL_YAML, encoding="utf-8")
    app = typer.Typer()
    app.command("controller")(controller)
    app.command("other")(lambda: None)
    args = [a.format(cell=cell, tmp=tmp_path) for a in args]
    r = CliRunner().invoke(
        app, ["controller", "--listen", "tcp/127.0.0.1:1", *args], env={"COLUMNS": "200"}
    )
    assert r.exit_code == EXIT_USAGE, r.output
    assert message in r.output, r.output
