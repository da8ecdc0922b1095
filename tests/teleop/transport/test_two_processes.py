"""The two sides as separate processes over loopback zenoh: views and commands cross, killing
the operator makes the robot side hold (grip kept) and a restarted operator resumes it."""

import signal
import time

import numpy as np
import pytest

from unsnap.teleop.phases import Phase
from unsnap.teleop.transport.bus import ZenohBus
from unsnap.teleop.transport.config import FreshnessConfig, LinkConfig
from unsnap.teleop.transport.freshness import HoldReason
from unsnap.teleop.transport.remote_operator import RemoteOperator
from unsnap.teleop.view import Candidate, OperatorView

from .ports import free_port
from .procs import start, stop

pytest.importorskip("zenoh", reason="eclipse-zenoh (extra `zenoh`) not installed")

NS = "unsnap/proc"


def _view(t, phase=Phase.DISASSEMBLY_APPROACH):
    tcp = np.eye(4)
    tcp[:3, 3] = (0.5, -0.4, 0.6)
    goal = np.eye(4)
    goal[:3, 3] = (0.4, -0.2, 0.5)
    return OperatorView(
        t=t,
        phase=phase,
        active_arm="right",
        T_world_tcp={"right": tcp},
        candidates=(Candidate(goal, 0.9),),
    )


def _drive(remote, t0, seconds, phase=Phase.DISASSEMBLY_APPROACH, dt=0.01):
    """Run `seconds` of 100 Hz ticks from session time t0, paced to the wall clock; returns
    (t_end, holds per tick)."""
    holds = []
    t = t0
    start = time.monotonic()
    for k in range(round(seconds / dt)):
        cmd = remote.act(_view(t, phase))
        holds.append(cmd.T_world_target is None)
        t += dt
        # Paced to the wall clock, like a live session: unpaced, session time would run
        # ahead of the operator's answers and every command would look too old.
        delay = start + (k + 1) * dt - time.monotonic()
        if delay > 0:
            time.sleep(delay)
    return t, holds


@pytest.mark.slow
def test_hold_when_the_operator_process_dies_and_resume_when_one_returns(tmp_path):
    ep = f"tcp/127.0.0.1:{free_port()}"
    bus = ZenohBus(LinkConfig(listen=(ep,), namespace=NS))
    ops = []
    try:
        remote = RemoteOperator(bus, namespace=NS, freshness=FreshnessConfig(max_age=0.3))
        args = ("--connect", ep, "--namespace", NS, "--lost-timeout", "3")
        ops.append(start("operator", *args, "--seed", "1", log=tmp_path / "op1.log"))
        assert remote.wait_for_operator(_view(0.0), 20.0), (tmp_path / "op1.log").read_text()
        t, holds = _drive(remote, 0.0, 0.6)
        # After the operator's own latency at the start (~0.1 s) the hand is followed; on a
        # loaded machine a scheduling hiccup may stale one or two commands, no more.
        assert sum(holds[15:]) <= 0.1 * len(holds[15:]), holds
        rep = remote.report()
        assert rep["round_trip"]["n"] > 20 and rep["round_trip"]["median_ms"] < 25.0
        ops[0].send_signal(signal.SIGKILL)
        ops[0].wait(5)
        t, holds = _drive(remote, t, 0.6)
        assert all(holds[40:])  # 0.4 s after the kill: holding
        assert remote.hold_reason is HoldReason.LOST
        assert [e.kind for e in remote.events][-1] == "lost"
        ops.append(start("operator", *args, "--seed", "2", log=tmp_path / "op2.log"))
        deadline = time.monotonic() + 20.0
        while remote.holding and time.monotonic() < deadline:
            t, _ = _drive(remote, t, 0.1)
        assert not remote.holding, (tmp_path / "op2.log").read_text()
        assert [e.kind for e in remote.events][-2:] == ["lost", "resumed"]
        # The session ends: the operator process sees it and exits cleanly.
        for _ in range(5):
            remote.act(_view(t, Phase.DONE))
            t += 0.01
        assert ops[1].wait(10) == 0
        assert "operator station ended: done" in (tmp_path / "op2.log").read_text()
    finally:
        for p in ops:
            stop(p)
        bus.close()
