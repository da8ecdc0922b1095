"""A simulated session through zenoh: `unsnap controller` and `unsnap operator` as two
processes; killing the operator mid-pull makes the robot hold, and once the operator has
been gone --lost-timeout the session ends as operator_lost (not as an e-stop).

The test waits on the lines the controller prints (the phase it enters, the link's loss),
never on wall-clock time, so it runs the same with both cores busy."""

import json
import signal

import numpy as np
import pytest

from unsnap.teleop.recorder import load_episode
from unsnap.teleop.transport.freshness import HoldReason

from .ports import free_port
from .procs import start, stop, wait_line

pytest.importorskip("zenoh", reason="eclipse-zenoh (extra `zenoh`) not installed")

NS = "unsnap/sess"
T = r"t=(\d+\.\d+) s"


@pytest.mark.slow
def test_session_through_zenoh_and_operator_killed_mid_pull(tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    log = tmp_path / "ctrl.log"
    ctrl = start(
        "controller",
        *("--listen", ep, "--namespace", NS, "--timeout", "60", "--lost-timeout", "1.5"),
        *("--record", str(tmp_path / "ep"), "--json", str(tmp_path / "report.json")),
        log=log,
    )
    op = start(
        "operator",
        *("--connect", ep, "--namespace", NS, "--connect-timeout", "60", "--seed", "0"),
        log=tmp_path / "op.log",
    )
    try:
        m, n = wait_line(log, rf"^{T}: phase pull\b", ctrl)
        pull_t = float(m[1])
        op.send_signal(signal.SIGKILL)
        op.wait(10)
        m, n = wait_line(log, rf"^{T}, phase pull: operator link lost", ctrl, after=n)
        lost_t = float(m[1])
        wait_line(log, rf"^{T}: operator gone for 1.5 s", ctrl, after=n)
        code = ctrl.wait(120)
    finally:
        stop(op)
        stop(ctrl)
    text = log.read_text()
    report = json.loads((tmp_path / "report.json").read_text())
    # The remote hand drove the session up to the pull: commands came back for the views.
    link = report["link"]
    assert link["commands_received"] > 50, text
    assert link["round_trip"]["n"] > 50
    assert report["transitions"][0]["from"] == "fixation approach"
    # Killed mid-pull: the loss is seen in the pull, the robot holds, and after
    # --lost-timeout (session time) the session ends as operator_lost, exit 1.
    assert lost_t >= pull_t
    assert code == 1, text
    assert report["failure"] == "operator_lost", text
    assert report["failure_reason"] == "operator stream lost"
    assert "e-stop" not in text
    lost = [e for e in link["events"] if e["kind"] == "lost"]
    assert [e["kind"] for e in link["events"]] == ["connected", "lost"], link["events"]
    # Either stale limit may trip first: the newest command's age on the wall clock
    # (max_age 0.25 s) or its lag behind the views in session time (max_lag 0.3 s). Which
    # one wins is a race that the sim's speed against the wall clock decides.
    assert lost[0]["reason"] in (HoldReason.LOST.value, HoldReason.LAGGING.value), lost
    assert lost[0]["t"] == pytest.approx(lost_t, abs=1e-3)
    assert report["duration_s"] == pytest.approx(lost_t + 1.5, abs=0.05)
    assert link["held_for_stale_s"] == pytest.approx(1.5, abs=0.05)
    assert any("phase pull: operator link lost" in x for x in report["notes"]), report["notes"]
    # From the loss on, no hand target reached the session, and the arm stood still (a few
    # mm of admittance give at most).
    ep_data = load_episode(tmp_path / "ep.npz")
    assert ep_data.meta["link"]["commands_received"] > 50
    t = ep_data.series["t"]
    after = t > lost_t
    assert after.sum() >= 5
    assert np.isnan(ep_data.series["obs/hand/T_world_target"][after]).all()
    p = ep_data.series["obs/right/T_world_tcp"][:, :3, 3]
    hold = t > lost_t + 0.2
    assert hold.sum() >= 5
    drift = np.linalg.norm(p[hold] - p[hold][0], axis=1).max()
    assert drift < 0.005, f"the right TCP moved {drift * 1000:.1f} mm while held"
