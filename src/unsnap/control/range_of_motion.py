"""The "range of motion exceeded" monitor (one of the paper's failure modes).

The arm is out of its range when the IK cannot reach the command although it tries: a
joint position limit or the singularity damping shapes the step (`joint_limited` or
`damped` of `IKResult`; a joint speed limit alone is a tracking lag, not a range problem),
and the remaining error stays above tolerance, for `ticks` consecutive control ticks. The
flag clears after the error has been under tolerance for `clear_ticks` ticks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from unsnap.errors import check_range


@dataclass(frozen=True)
class RangeOfMotionConfig:
    """position_tolerance [m], orientation_tolerance [rad], ticks / clear_ticks [-]."""

    position_tolerance: float = 1e-3
    orientation_tolerance: float = math.radians(0.5)
    ticks: int = 50
    clear_ticks: int = 50

    def __post_init__(self) -> None:
        check_range(
            self.position_tolerance,
            field="position_tolerance",
            low=0.0,
            low_inclusive=False,
            unit="m",
        )
        check_range(
            self.orientation_tolerance,
            field="orientation_tolerance",
            low=0.0,
            low_inclusive=False,
            unit="rad",
        )
        check_range(self.ticks, field="ticks", low=1, high=100000)
        check_range(self.clear_ticks, field="clear_ticks", low=1, high=100000)


class RangeOfMotionMonitor:
    """`update(limited, position_error, orientation_error)` per tick; `exceeded` latches
    while the condition persists."""

    def __init__(self, config: RangeOfMotionConfig | None = None):
        self.config = config or RangeOfMotionConfig()
        self.exceeded = False
        self._bad = 0
        self._good = 0

    def reset(self) -> None:
        self.exceeded = False
        self._bad = self._good = 0

    def update(self, limited: bool, position_error: float, orientation_error: float) -> bool:
        c = self.config
        off = position_error > c.position_tolerance or orientation_error > c.orientation_tolerance
        if limited and off:
            self._bad += 1
            self._good = 0
        elif not off:
            self._good += 1
            self._bad = 0
        if self._bad >= c.ticks:
            self.exceeded = True
        elif self._good >= c.clear_ticks:
            self.exceeded = False
        return self.exceeded
