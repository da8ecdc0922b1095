"""A simulated session through zenoh: `unsnap controller` and `unsnap operator` as two
processes; killing the operator mid-pull makes the robot hold and the session report it."""

import json
import signal
import time

import numpy as np
import pytest

from unsnap.teleop.phases import Phase
from unsnap.teleop.recorder import load_episode
from unsnap.teleop.transport.bus import ZenohBus
from unsnap.teleop.transport.channels import Inbox
from unsnap.teleop.transport.config import LinkConfig
from unsnap.teleop.transport.messages import PHASE

from .ports import free_port
from .procs import start, stop

pytest.importorskip("zenoh", reason="eclipse-zenoh (extra `zenoh`) not installed")

NS = "unsnap/sess"


@pytest.mark.slow
def test_session_through_zenoh_and_operator_killed_mid_pull(tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    ctrl = start(
        "controller",
        *("--listen", ep, "--namespace", NS, "--timeout", "25", "--lost-timeout", "1.5"),
        *("--record", str(tmp_path / "ep"), "--json", str(tmp_path / "report.json")),
        log=tmp_path / "ctrl.log",
    )
    op = start(
        "operator",
        *("--connect", ep, "--namespace", NS, "--connect-timeout", "20", "--seed", "0"),
        log=tmp_path / "op.log",
    )
    watcher = None
    killed_at = None  # [s] session time of the last phase message before the kill
    try:
        watcher = ZenohBus(LinkConfig(connect=(ep,), namespace=NS, connect_timeout=20.0))
        phases = Inbox(watcher, f"{NS}/phase", PHASE)
        deadline = time.monotonic() + 40.0
        seen = None
        while time.monotonic() < deadline:
            seen = phases.wait_newer(seen, 0.5) or seen
            if seen is None:
                continue
            if seen.value.phase is Phase.PULL:
                op.send_signal(signal.SIGKILL)
                killed_at = phases.latest().value.t
                break
            if seen.value.phase.terminal:
                break
        code = ctrl.wait(40)
    finally:
        if watcher is not None:
            watcher.close()
        stop(op)
        stop(ctrl)
    log = (tmp_path / "ctrl.log").read_text()
    report = json.loads((tmp_path / "report.json").read_text())
    # The remote hand drove the session: commands came back for every view, with round trips.
    link = report["link"]
    assert link["commands_received"] > 50, log
    assert link["round_trip"]["n"] > 50 and link["round_trip"]["median_ms"] < 25.0
    assert report["transitions"] and report["transitions"][0]["from"] == "fixation approach"
    ep_data = load_episode(tmp_path / "ep.npz")
    assert ep_data.n > 10 and ep_data.meta["link"]["commands_received"] > 50
    if killed_at is None:
        pytest.skip(
            f"the session ended ({report['failure_reason']}) before the pull phase, so the "
            "kill-mid-pull part was not exercised"
        )
    # Killed mid-pull: the session reports the link lost during the pull, the robot holds
    # still, and the session stops after --lost-timeout (unless the physics ended it first).
    lost = [e for e in link["events"] if e["kind"] == "lost"]
    stale = ("hand-command stream lost", "hand commands answer views that are too old")
    assert lost and lost[-1]["reason"] in stale, link["events"]
    assert lost[-1]["t"] >= killed_at
    assert any("phase pull: operator link lost" in n for n in report["notes"]), report["notes"]
    if report["failure"] == "estop":
        assert code == 1, log
        assert any("session stopped with the robot holding" in n for n in report["notes"])
        assert link["held_for_stale_s"] > 1.0
    # From the loss on, the session was told to hold: no hand target reached it.
    t = ep_data.series["t"]
    after = t > lost[-1]["t"]
    assert after.sum() >= 5
    assert np.isnan(ep_data.series["obs/hand/T_world_target"][after]).all()
    # And the arm should stand still meanwhile (a few mm of admittance give at most).
    p = ep_data.series["obs/right/T_world_tcp"][:, :3, 3]
    hold = t > lost[-1]["t"] + 0.2
    drift = np.linalg.norm(p[hold] - p[hold][0], axis=1).max() if hold.sum() >= 5 else 0.0
    # (When the physics ended the session first, e.g. the guard retreating from an overload,
    # the arm was commanded to move: the stand-still check applies to a held session only.)
    assert report["failure"] != "estop" or drift < 0.005, (
        f"the right TCP moved {drift * 1000:.1f} mm while the target was held "
        f"(session ended: {report['failure_reason']})"
    )
