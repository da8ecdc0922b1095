"""Stale-input watchdog: an input older than its timeout makes the controller hold."""

from __future__ import annotations

import math

from unsnap.errors import check_range


class Watchdog:
    """Tracks when an input last changed. `fresh(now, stamp)` [s] is False when the input
    is older than `timeout` [s], or when its stamp is missing, non-finite or in the future
    by more than the timeout (a clock mix-up is treated like a stale input)."""

    def __init__(self, timeout: float, *, name: str = "input"):
        self.timeout = check_range(
            timeout, field=f"{name}_timeout", low=0.0, low_inclusive=False, high=10.0, unit="s"
        )
        self.name = name
        self.stale = False

    def fresh(self, now: float, stamp: float | None) -> bool:
        ok = (
            stamp is not None
            and math.isfinite(stamp)
            and math.isfinite(now)
            and abs(now - stamp) <= self.timeout
        )
        self.stale = not ok
        return ok
