"""Starting the `unsnap operator` / `unsnap controller` sides as separate processes, and
waiting on the lines they print (markers, not wall-clock bounds: robust under load)."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import time
from pathlib import Path


def start(side: str, *args: str, log: Path) -> subprocess.Popen:
    """`python -m unsnap.teleop.transport_cli <side> <args>` with output to `log`."""
    env = dict(os.environ, PYTHONUNBUFFERED="1", COLUMNS="120")
    f = open(log, "w")  # noqa: SIM115 - closed by the process's end (the child holds it)
    return subprocess.Popen(
        [sys.executable, "-m", "unsnap.teleop.transport_cli", side, *args],
        stdout=f,
        stderr=subprocess.STDOUT,
        env=env,
    )


def stop(p: subprocess.Popen) -> None:
    if p.poll() is None:
        p.kill()
        p.wait(5)


def wait_line(
    log: Path, pattern: str, proc: subprocess.Popen, *, after: int = 0, limit: float = 900.0
) -> tuple[re.Match[str], int]:
    """Wait until a line of `log` from line number `after` on matches `pattern` (a regex);
    returns the match and the number of the line after it. Raises AssertionError, with the
    log, if `proc` exits first. `limit` [s] only stops a hung run: it is no timing check."""
    rx = re.compile(pattern)
    deadline = time.monotonic() + limit
    while True:
        lines = log.read_text(errors="replace").splitlines()
        for i in range(after, len(lines)):
            m = rx.search(lines[i])
            if m is not None:
                return m, i + 1
        if proc.poll() is not None:
            # it may have printed the line just before exiting
            lines = log.read_text(errors="replace").splitlines()
            for i in range(after, len(lines)):
                m = rx.search(lines[i])
                if m is not None:
                    return m, i + 1
            raise AssertionError(
                f"exited ({proc.returncode}) before printing /{pattern}/:\n" + "\n".join(lines)
            )
        if time.monotonic() > deadline:
            raise AssertionError(f"no /{pattern}/ in {limit:g} s:\n" + "\n".join(lines))
        time.sleep(0.05)
