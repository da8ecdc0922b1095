"""A killed recording is exportable through the CLI by the path given to `--record`:
`kill -9` of `unsnap demo --headless --record P` 3 s of wall time after its session's first
tick, then `unsnap export P` gives one interrupted, unsuccessful demo (issue 18, lost work)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

MARKER = "recording: first chunk written"


def _unsnap(*args: str, timeout: float = 120) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "unsnap.cli", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env={**os.environ, "COLUMNS": "200"},
    )


@pytest.fixture(scope="module")
def killed(tmp_path_factory) -> tuple[Path, float, float]:
    """(P, wall time from start to the first-tick marker [s], wall time of the kill)."""
    p = tmp_path_factory.mktemp("killed") / "P"
    t_start = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "unsnap.cli", "demo", "--headless", "--seed", "1"]
        + ["--timeout", "120", "--record", str(p)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env={**os.environ, "COLUMNS": "200"},
    )
    seen = threading.Event()
    lines: list[str] = []

    def read() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            lines.append(line)
            if MARKER in line:
                seen.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    try:
        # The marker, not a fixed sleep: start-up takes what it takes on a loaded machine.
        assert seen.wait(240), f"no first-tick marker; output: {''.join(lines)[-2000:]}"
        startup = time.monotonic() - t_start
        time.sleep(3.0)
        assert proc.poll() is None, f"the demo ended before the kill: {''.join(lines)[-3000:]}"
        proc.send_signal(signal.SIGKILL)
        killed_at = time.time()
        proc.wait(30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(30)
    reader.join(10)
    assert proc.returncode == -signal.SIGKILL
    assert not p.with_suffix(".npz").exists()
    return p, startup, killed_at


def _one_demo(out: Path) -> tuple[h5py.Group, dict]:
    f = h5py.File(out / "demos.hdf5", "r")
    assert list(f["data"].keys()) == ["demo_0"]
    return f["data/demo_0"], json.loads(f["data/demo_0"].attrs["meta"])


@pytest.mark.slow
def test_a_demo_killed_3_s_after_its_first_tick_exports_as_one_episode(killed, tmp_path):
    p, startup, killed_at = killed
    chunks = sorted((p.parent / "P.parts").glob("chunk_*.npz"))
    # A chunk at the first tick and at least every second of wall time: 3 s give >= 2 more
    # than the first, and the last one is at most about a second old at the kill (1 s of
    # slack for a loaded machine's scheduling).
    assert len(chunks) >= 3, [c.name for c in chunks]
    assert killed_at - chunks[-1].stat().st_mtime < 2.0
    r = _unsnap("export", str(p), "--format", "robomimic", "--out", str(tmp_path / "D"))
    assert r.returncode == 0, r.stdout + r.stderr
    assert "Traceback" not in r.stdout + r.stderr
    assert "1 episodes (0 successful, 1 interrupted" in r.stdout
    g, meta = _one_demo(tmp_path / "D")
    with g.file:
        t = g["timestamps"][()]
        assert g.attrs["success"] == False  # noqa: E712 (numpy bool)
        assert g.attrs["failure"] == "interrupted" and meta["complete"] is False
        assert meta["method"] == "proposed" and meta["arms"] == ["left", "right"]
        # A sane timeline: from the first tick, at the recorded rate (the control rate),
        # without a gap, up to the last chunk's sample.
        assert t[0] == 0.0 and len(t) >= 10 and meta["period_s"] == meta["control_period_s"]
        np.testing.assert_allclose(np.diff(t), meta["period_s"], atol=1e-9)
        with np.load(chunks[-1]) as last:
            assert t[-1] == last["t"][-1]
        assert g["actions"].shape[0] == len(t) and g["obs/left_q"].shape == (len(t), 7)
    # What was written checks out as a dataset.
    r = _unsnap("export", "--check", str(tmp_path / "D"))
    assert r.returncode == 0 and "every check passed" in r.stdout, r.stdout + r.stderr
    print(f"start-up to the first tick: {startup:.1f} s; {len(chunks)} chunks, {t[-1]:.2f} s")


@pytest.mark.slow
def test_the_parts_folder_and_the_npz_name_give_the_same_one_episode(killed, tmp_path):
    p, _, _ = killed
    outs = []
    for i, given in enumerate((p.parent / "P.parts", p.with_suffix(".npz"), p.parent)):
        out = tmp_path / f"D{i}"
        r = _unsnap("export", str(given), "--out", str(out), "--rate", "10")
        assert r.returncode == 0, r.stdout + r.stderr
        assert "1 episodes (0 successful, 1 interrupted" in r.stdout, given
        g, _ = _one_demo(out)
        with g.file:
            outs.append(g["actions"][()])
    assert all(np.array_equal(outs[0], o) for o in outs[1:])
