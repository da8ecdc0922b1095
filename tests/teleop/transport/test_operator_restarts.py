"""An operator station killed (SIGKILL) and restarted mid-pull up to five times in a row,
on loopback: each time the link is lost once and resumed once (debounced, no flapping), the
hand is re-anchored to the held pose (the first target after the resume is the one before
the loss), the commanded TCP makes no jump, the mount stays under 150 N, and the session
succeeds. The pull may end first: the arm holds its command while the link is lost, but
its admittance still pulls with the lead it had, so the last hook can let go while no
operator is connected (then that loss has no resume). At least three restarts must fit.

It waits on the lines the controller prints (phases, link losses and resumes) and on the
session time in its robot-state messages, never on wall-clock time, so it runs the same
with both cores busy (the simulation then runs slower than real time); its wall time is
printed. Each kill comes 0.5 s of session time into the pull or 0.3 s after the last
resume: after the controller's 0.3 s mode blend into the pull (a hold that interrupts
that blend leaves a few mm of it to finish after the resume: the controller's, not the
link's)."""

import json
import signal
import time

import numpy as np
import pytest

from unsnap.teleop.recorder import load_episode
from unsnap.teleop.transport.bus import ZenohBus
from unsnap.teleop.transport.channels import Inbox
from unsnap.teleop.transport.config import LinkConfig
from unsnap.teleop.transport.messages import ROBOT_STATE

from .ports import free_port
from .procs import start, stop, wait_line

pytest.importorskip("zenoh", reason="eclipse-zenoh (extra `zenoh`) not installed")

NS = "unsnap/restarts"
T = r"t=(\d+\.\d+) s"
RESTARTS = 5
JUMP_WINDOW = 0.2  # [s] a target step of a few mm shows in full within this (2 m/s^2 limit)


def _until(states, t, proc) -> bool:
    """Wait until the controller's robot state reaches session time `t` [s]; False if the
    controller ended first."""
    seen = None
    while seen is None or seen.value.t < t:
        seen = states.wait_newer(seen, 1.0) or seen
        if proc.poll() is not None:
            return False
    return True


def _operator(ep, log, seed):
    return start(
        "operator",
        *("--connect", ep, "--namespace", NS, "--connect-timeout", "120", "--seed", str(seed)),
        *("--lost-timeout", "60"),
        log=log,
    )


@pytest.mark.slow
def test_operator_killed_and_restarted_mid_pull_five_times(tmp_path):
    wall0 = time.monotonic()
    ep = f"tcp/127.0.0.1:{free_port()}"
    log = tmp_path / "ctrl.log"
    ctrl = start(
        "controller",
        *("--listen", ep, "--namespace", NS, "--timeout", "300", "--lost-timeout", "60"),
        *("--record", str(tmp_path / "ep"), "--json", str(tmp_path / "report.json")),
        log=log,
    )
    ops = [_operator(ep, tmp_path / "op0.log", 0)]
    losses, resumes = [], []
    watcher = None
    try:
        watcher = ZenohBus(LinkConfig(connect=(ep,), namespace=NS, connect_timeout=60.0))
        states = Inbox(watcher, f"{NS}/state", ROBOT_STATE)
        m, n = wait_line(log, rf"^{T}: phase pull\b", ctrl)
        next_kill = float(m[1]) + 0.5
        for k in range(1, RESTARTS + 1):
            if not _until(states, next_kill, ctrl):
                break  # the pull ended before this kill
            ops[-1].send_signal(signal.SIGKILL)
            ops[-1].wait(10)
            m, n = wait_line(log, rf"^{T}, phase (.+?): operator link lost", ctrl, after=n)
            losses.append((float(m[1]), m[2]))
            ops.append(_operator(ep, tmp_path / f"op{k}.log", k))
            m, n = wait_line(
                log,
                rf"^(?:{T}, phase (.+?): operator link resumed|{T}: phase part released)",
                ctrl,
                after=n,
            )
            if m[1] is None:
                break  # the held arm's admittance pulled the last hook off meanwhile
            resumes.append((float(m[1]), m[2]))
            next_kill = float(m[1]) + 0.3  # the restarted operator drives the pull a little
        code = ctrl.wait(600)
    finally:
        if watcher is not None:
            watcher.close()
        for p in ops:
            stop(p)
        stop(ctrl)
    wall = time.monotonic() - wall0
    text = log.read_text()
    report = json.loads((tmp_path / "report.json").read_text())
    peak = max(report["peak_mount_force_N"].values())
    kinds = [e["kind"] for e in report["link"]["events"]]
    ep_data = load_episode(tmp_path / "ep.npz")
    t = ep_data.series["t"]
    hand = ep_data.series["obs/hand/T_world_target"]
    valid = ~np.isnan(hand[:, 0, 0])
    p_cmd = ep_data.series["action/right/T_world_cmd"][:, :3, 3]
    jumps, anchor_err = [], []
    for t_lost, _ in losses[: len(resumes)]:
        # Re-anchored: the first hand target after the loss is the last one before it.
        before = np.flatnonzero(valid & (t < t_lost))[-1]
        after = np.flatnonzero(valid & (t > t_lost))[0]
        anchor_err.append(float(np.abs(hand[after] - hand[before]).max()))
        # The commanded TCP (the controller's own, after its limits) from the resume on.
        w = (t >= t[after]) & (t <= t[after] + JUMP_WINDOW)
        jumps.append(float(np.linalg.norm(p_cmd[w] - p_cmd[after], axis=1).max()))
    duration = report["duration_s"]
    print(
        f"\n{len(resumes)} restarts: {report['failure'] or 'success'}; peak mount force "
        + ", ".join(f"{a} {f:.1f} N" for a, f in report["peak_mount_force_N"].items())
        + f"; commanded TCP within {JUMP_WINDOW} s of each resume moved at most "
        + f"{max(jumps) * 1000:.2f} mm ({', '.join(f'{j * 1000:.2f}' for j in jumps)} mm); "
        + f"first target after each loss off the last before it by {max(anchor_err):.2g} m; "
        + f"link events {len(kinds)}; held {report['link']['held_for_stale_s']:.1f} s; "
        + f"session {duration:.1f} s, wall {wall:.1f} s (x{duration / wall:.2f} real time)"
    )
    # Every kill and every restart happened in the pull, at least three of them.
    n_res = len(resumes)
    assert n_res >= 3 and len(losses) in (n_res, n_res + 1), text
    assert [ph for _, ph in losses] == ["pull"] * len(losses), text
    assert [ph for _, ph in resumes] == ["pull"] * n_res, text
    # The session succeeded, the mount never near its rating.
    assert code == 0 and report["success"] and report["failure"] is None, text
    assert peak < 150.0, report["peak_mount_force_N"]
    # One loss and one resume per kill: no flapping.
    unresumed = ["lost"] * (len(losses) - n_res)
    assert kinds == ["connected"] + ["lost", "resumed"] * n_res + unresumed, report["link"]
    assert len(report["link"]["resumes"]) == n_res
    assert max(anchor_err) < 1e-9, anchor_err
    assert max(jumps) < 0.005, [f"{j * 1000:.2f} mm" for j in jumps]
