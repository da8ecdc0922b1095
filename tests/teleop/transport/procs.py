"""Starting the `unsnap operator` / `unsnap controller` sides as separate processes."""

from __future__ import annotations

import os
import subprocess
import sys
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
