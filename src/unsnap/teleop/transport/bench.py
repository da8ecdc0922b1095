"""Measure the link on this machine: `python -m unsnap.teleop.transport.bench`.

Starts `unsnap operator` (simulated hand) as a separate process linked over loopback zenoh,
sends it views at the view rate for a few seconds from this process (the controller side),
and prints the view -> command round trip measured on this side's clock, the message sizes
and the encode/decode cost per message.
"""

from __future__ import annotations

import argparse
import socket
import subprocess
import sys
import time

import numpy as np

from unsnap.geometry.se3 import make_transform
from unsnap.teleop.phases import Phase
from unsnap.teleop.transport.bus import ZenohBus
from unsnap.teleop.transport.config import LinkConfig
from unsnap.teleop.transport.messages import HAND_COMMAND, OPERATOR_VIEW
from unsnap.teleop.transport.remote_operator import RemoteOperator
from unsnap.teleop.view import Arrow, Candidate, HandCommand, OperatorView


def _view(t: float, n_candidates: int) -> OperatorView:
    rng = np.random.default_rng(0)
    cands = tuple(
        Candidate(make_transform(p=rng.uniform(-0.5, 0.5, 3)), float(rng.uniform()), 0.03)
        for _ in range(n_candidates)
    )
    return OperatorView(
        t=t,
        phase=Phase.DISASSEMBLY_APPROACH,
        active_arm="right",
        T_world_tcp={
            "left": make_transform(p=(-0.5, -0.2, 0.7)),
            "right": make_transform(p=(0.5, -0.2, 0.7)),
        },
        candidates=cands,
        arrows=(Arrow(np.zeros(3), np.array([0.0, -1.0, 0.0]), 0.05),),
    )


def _codec_us(value: object, schema: object, n: int = 300) -> tuple[float, float, int]:
    data = schema.encode(value)  # type: ignore[attr-defined]
    t0 = time.perf_counter()
    for _ in range(n):
        schema.encode(value)  # type: ignore[attr-defined]
    enc = (time.perf_counter() - t0) / n * 1e6
    t0 = time.perf_counter()
    for _ in range(n):
        schema.decode(data)  # type: ignore[attr-defined]
    dec = (time.perf_counter() - t0) / n * 1e6
    return enc, dec, len(data)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--view-rate", type=float, default=60.0)
    ap.add_argument("--candidates", type=int, default=20)
    a = ap.parse_args(argv)

    v = _view(0.0, a.candidates)
    cmd = HandCommand(0.0, make_transform(p=(0.1, 0.2, 0.3)), True, "right")
    for name, value, schema in (("view", v, OPERATOR_VIEW), ("hand command", cmd, HAND_COMMAND)):
        enc, dec, size = _codec_us(value, schema)
        print(f"{name:13s}: {size:6d} bytes, encode {enc:7.1f} us, decode {dec:7.1f} us")

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    ep = f"tcp/127.0.0.1:{port}"
    bus = ZenohBus(LinkConfig(listen=(ep,), namespace="unsnap/bench"))
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "unsnap.teleop.transport_cli",
            "operator",
            "--connect",
            ep,
            "--namespace",
            "unsnap/bench",
            "--connect-timeout",
            "20",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        remote = RemoteOperator(bus, namespace="unsnap/bench", view_rate=a.view_rate)
        if not remote.wait_for_operator(v, 30.0):
            raise SystemExit("the operator process did not answer")
        remote.round_trips.clear()
        dt = 1.0 / a.view_rate
        n = round(a.seconds / dt)
        for k in range(n):
            remote.act(_view(k * dt, a.candidates))
        rep = remote.report()
        rt = np.asarray(remote.round_trips) * 1000
        print(
            f"round trip view -> operator process -> command over loopback zenoh, {rt.size} samples "
            f"at {a.view_rate:g} Hz: median {np.median(rt):.2f} ms, p95 {np.percentile(rt, 95):.2f} ms, "
            f"max {rt.max():.2f} ms; stale holds {rep['held_for_stale_s']:.2f} s"
        )
        done = OperatorView(
            t=n * dt, phase=Phase.DONE, active_arm="right", T_world_tcp=v.T_world_tcp
        )
        for _ in range(3):  # the operator process stops when it sees the session end
            remote.feed.publish_view(done, force=True)
            time.sleep(0.02)
    finally:
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            proc.kill()
        bus.close()


if __name__ == "__main__":
    main()
