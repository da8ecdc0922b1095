"""Nobody else drives the robot, measured with real zenoh on loopback: the controller runs
with credentials from `unsnap link make-credentials`; a peer without credentials and one
with a wrong password cannot even open a link (zenoh refuses them, and the controller's log
shows it); an authenticated viewer can watch but its hand commands, sent all along, never
reach the session; the operator with its credentials drives the session to success."""

import json
import stat
import threading

import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from unsnap.geometry.se3 import make_transform
from unsnap.teleop.recorder import load_episode
from unsnap.teleop.transport.bus import ZenohBus
from unsnap.teleop.transport.channels import Inbox, Outbox
from unsnap.teleop.transport.config import LinkConfig
from unsnap.teleop.transport.credentials import LinkAuth
from unsnap.teleop.transport.errors import PeerUnreachableError
from unsnap.teleop.transport.messages import HAND_COMMAND, OPERATOR_VIEW, PHASE
from unsnap.teleop.transport_cli import link_app
from unsnap.teleop.view import HandCommand

from .ports import free_port
from .procs import start, stop, wait_line

pytest.importorskip("zenoh", reason="eclipse-zenoh (extra `zenoh`) not installed")

NS = "unsnap/authcell"
ROGUE_TARGET = make_transform(None, np.array([0.0, 0.0, 2.0]))  # 2 m up: obvious if applied


def _make(tmp_path):
    app = typer.Typer()
    app.add_typer(link_app, name="link")
    args = ["link", "make-credentials", str(tmp_path / "cell"), "--viewer", "screen"]
    r = CliRunner().invoke(app, args)
    assert r.exit_code == 0, r.output
    cell = tmp_path / "cell"
    for f in cell.iterdir():
        assert stat.S_IMODE(f.stat().st_mode) == 0o600, f
    return cell


@pytest.mark.slow
def test_only_the_authenticated_operator_drives(tmp_path):
    cell = _make(tmp_path)
    ep = f"tcp/127.0.0.1:{free_port()}"
    log = tmp_path / "ctrl.log"
    ctrl = start(
        "controller",
        *("--listen", ep, "--namespace", NS, "--credentials", str(cell / "controller.json")),
        *("--timeout", "60", "--wait-operator", "300"),
        *("--record", str(tmp_path / "ep"), "--json", str(tmp_path / "report.json")),
        log=log,
    )
    op = None
    viewer = None
    stop_rogue = threading.Event()
    th = None
    try:
        wait_line(log, r"waiting for the operator", ctrl)
        # No credentials, and the operator's name with a wrong password: no link at all.
        with pytest.raises(PeerUnreachableError, match="without credentials"):
            ZenohBus(LinkConfig(connect=(ep,), namespace=NS, connect_timeout=1.0))
        bad = tmp_path / "bad.json"
        bad.write_text(
            json.dumps(
                {
                    "user": "operator",
                    "password": "guess",
                    "dictionary_file": str(cell / "peers-accept.txt"),
                }
            )
        )
        with pytest.raises(PeerUnreachableError, match="may have refused them"):
            ZenohBus(
                LinkConfig(
                    connect=(ep,), namespace=NS, connect_timeout=1.0, auth=LinkAuth.load(bad)
                )
            )
        # zenoh's own log on the controller names both refusals.
        wait_line(log, r"UsrPwd extension - Recv InitSyn\. Expected extension", ctrl)
        wait_line(log, r"UsrPwd extension - Recv OpenSyn\. Invalid password", ctrl)
        # An authenticated viewer: it links and watches, and sends hand commands all along.
        viewer = ZenohBus(
            LinkConfig(
                connect=(ep,),
                namespace=NS,
                connect_timeout=20.0,
                auth=LinkAuth.load(cell / "viewer-screen.json"),
            )
        )
        views = Inbox(viewer, f"{NS}/view", OPERATOR_VIEW)
        phases = Inbox(viewer, f"{NS}/phase", PHASE)
        rogue = Outbox(viewer, f"{NS}/hand", HAND_COMMAND)
        sent = [0]

        def send_rogue():
            while not stop_rogue.is_set():
                v = views.latest()
                t = v.value.t if v is not None else 0.0
                rogue.send(HandCommand(t, ROGUE_TARGET, False, ""), reply_to=-1)
                sent[0] += 1
                stop_rogue.wait(0.01)

        th = threading.Thread(target=send_rogue, daemon=True)
        th.start()
        # While it sends, the controller goes on waiting: 40 more of its waiting views come
        # (it checks for a command before each) and the session never starts (t stays 0).
        seen = None
        for _ in range(40):
            seen = views.wait_newer(seen, 60.0)
            assert seen is not None and seen.value.t == 0.0, "the viewer's commands started it"
        assert sent[0] > 0
        assert "operator link connected" not in log.read_text()
        # The operator, with its credentials, drives; the viewer keeps sending throughout.
        op = start(
            "operator",
            *("--connect", ep, "--namespace", NS, "--connect-timeout", "60"),
            *("--credentials", str(cell / "operator.json")),
            log=tmp_path / "op.log",
        )
        code = ctrl.wait(600)
        op.wait(60)
    finally:
        stop_rogue.set()
        if th is not None:
            th.join(10)
        if viewer is not None:
            viewer.close()
        for p in (op, ctrl):
            if p is not None:
                stop(p)
    text = log.read_text()
    report = json.loads((tmp_path / "report.json").read_text())
    assert code == 0 and report["success"], text
    assert "authenticated as 'controller', hand commands from 'operator' only" in text
    # The controller took only the operator's commands: no more than the operator sent, and
    # never the viewer's target.
    m, _ = wait_line(tmp_path / "op.log", r"(\d+) commands out", op)
    assert 50 < report["link"]["commands_received"] <= int(m[1]), (report["link"], sent[0])
    assert sent[0] > 100
    ep_data = load_episode(tmp_path / "ep.npz")
    hand = ep_data.series["obs/hand/T_world_target"]
    z = hand[:, 2, 3][~np.isnan(hand[:, 2, 3])]
    assert z.size > 100 and z.max() < 1.5
    # ...while the viewer watched every phase (subscribing is allowed to any station in).
    assert phases.count >= 5 and phases.latest().value.phase.name == "DONE"
