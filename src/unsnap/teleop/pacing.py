"""Real-time pacing: a session driven by a person (or by a process that lives in wall-clock
time) must not run its simulated clock ahead of the wall clock. Used by the camera-driven
session (`teleop_cli.run_realtime`) and the remote operator (`transport`); on hardware the
backend's own pacer (`teleop/backend.py`) sets the period instead."""

from __future__ import annotations

import time
from collections.abc import Callable


class RealTimePacer:
    """`wait(t)` sleeps until `t` [s] of session time have also passed on the monotonic clock
    since the first call. It never sleeps when the session is behind; `lag` [s] says how far
    behind the last call was (positive: slower than real time)."""

    def __init__(
        self,
        *,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
        slack: float = 0.001,
    ):
        self._clock = clock
        self._sleep = sleep
        self._slack = slack  # [s] sleeping less than this costs more than it paces
        self._origin: float | None = None
        self.lag = 0.0

    def restart(self) -> None:
        """The next `wait(t)` starts the schedule again from then (after a pause, whose wall
        time the session must not catch up on)."""
        self._origin = None

    def wait(self, t: float) -> None:
        now = self._clock()
        if self._origin is None:
            self._origin = now - t
        ahead = self._origin + t - now
        self.lag = -ahead
        if ahead > self._slack:
            self._sleep(ahead)
