"""Episodes survive a kill, load back, and replay the recorded joint trajectory."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from unsnap.teleop.build import build_session
from unsnap.teleop.recorder import load_episode
from unsnap.teleop.replay import replay
from unsnap.teleop.session_config import SessionConfig


@pytest.mark.slow
def test_replay_reproduces_the_recorded_joint_trajectory(tmp_path):
    s = build_session(SessionConfig(timeout=3.0), seed=1, record=tmp_path / "ep")
    while s.t < 2.5:
        s.tick()
    path = s.recorder.save(tmp_path / "ep", s.record_meta())
    ep = load_episode(path)
    assert ep.meta["complete"] is True
    assert not (tmp_path / "ep.parts").exists()  # chunks removed once complete
    fresh = build_session(SessionConfig(timeout=3.0), seed=1)
    r = replay(ep, fresh.cell, t0=fresh.t0)
    moved = max(np.ptp(q, axis=0).max() for q in r.q_recorded.values())
    assert moved > 0.1  # the arms really moved in the recorded run
    assert r.max_error() < 1e-6


@pytest.mark.slow
def test_an_episode_killed_mid_run_loads_up_to_about_its_last_second(tmp_path):
    ep_path = tmp_path / "killed"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "unsnap.cli",
            "demo",
            "--headless",
            "--seed",
            "1",
            "--record",
            str(ep_path),
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    parts = tmp_path / "killed.parts"
    deadline = time.monotonic() + 240
    try:
        while time.monotonic() < deadline and len(list(parts.glob("chunk_*.npz"))) < 3:
            time.sleep(0.2)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
    finally:
        if proc.poll() is None:
            proc.kill()
    chunks = sorted(parts.glob("chunk_*.npz"))
    assert len(chunks) >= 3, "the run wrote no chunks before it was killed"
    ep = load_episode(ep_path)
    assert ep.meta["complete"] is False and ep.meta["method"] == "proposed"
    t = ep.series["t"]
    assert np.all(np.diff(t) > 0)
    # A chunk at least every second of session time (and of wall time): nothing written is
    # lost, and each chunk ends under a second of session time after the one before.
    ends = [float(np.load(c)["t"][-1]) for c in chunks]
    assert t[-1] == ends[-1] and ends[0] == t[0]
    assert np.all(np.diff(ends) <= 1.0 + 1e-6)
    assert all(v.shape[0] == ep.n for v in ep.series.values())
    # The interrupted episode still replays exactly as far as it goes.
    fresh = build_session(SessionConfig(), seed=1)
    assert replay(ep, fresh.cell, t0=fresh.t0).max_error() < 1e-6
