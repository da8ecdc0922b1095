"""Conversions between SI values and the Hand-E's byte-valued registers.

Position counts run from 0 (open) to 255 (closed), but the fingers only travel between
about 13 (fully open, the software limit) and about 230 (fully closed); `count_open` and
`count_closed` are those two readings of gPO, measured by `HandE.calibrate()`. Speed and
force bytes map linearly onto the datasheet ranges (20-150 mm/s, 20-185 N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from unsnap.errors import ConfigError

HANDE_STROKE = 0.050  # [m] jaw opening range (25 mm per finger)
HANDE_SPEED_RANGE = (0.020, 0.150)  # [m/s] datasheet
HANDE_FORCE_RANGE = (20.0, 185.0)  # [N] datasheet grip force
DEFAULT_COUNT_OPEN = 13
DEFAULT_COUNT_CLOSED = 230


@dataclass(frozen=True)
class HandECalibration:
    """mm <-> count and speed/force <-> byte maps of one gripper.

    count_open, count_closed: gPO at the fully open and fully closed positions [count].
    stroke: opening between the pads when fully open [m]; fully closed is 0 m.
    speed_range [m/s] and force_range [N]: what bytes 0 and 255 mean.
    """

    count_open: int = DEFAULT_COUNT_OPEN
    count_closed: int = DEFAULT_COUNT_CLOSED
    stroke: float = HANDE_STROKE
    speed_range: tuple[float, float] = HANDE_SPEED_RANGE
    force_range: tuple[float, float] = HANDE_FORCE_RANGE

    def __post_init__(self) -> None:
        if not 0 <= self.count_open < self.count_closed <= 255:
            raise ConfigError(
                f"need 0 <= count_open < count_closed <= 255, got {self.count_open}, "
                f"{self.count_closed}",
                field="calibration",
            )
        if not (math.isfinite(self.stroke) and self.stroke > 0):
            raise ConfigError(
                f"stroke must be > 0 m, got {self.stroke}", field="calibration.stroke"
            )
        for name, (lo, hi) in (
            ("speed_range", self.speed_range),
            ("force_range", self.force_range),
        ):
            if not (0 <= lo < hi and math.isfinite(hi)):
                raise ConfigError(
                    f"need 0 <= low < high, got ({lo}, {hi})", field=f"calibration.{name}"
                )

    @property
    def metres_per_count(self) -> float:
        return self.stroke / (self.count_closed - self.count_open)

    def count_to_width(self, count: float) -> float:
        """Jaw opening [m] for a position reading [count], clipped to [0, stroke]."""
        w = (self.count_closed - count) * self.metres_per_count
        return min(max(w, 0.0), self.stroke)

    def width_to_count(self, width: float) -> int:
        """Position request [count] for an opening [m]. The ends of the range map to 0 and
        255 so that "fully open" and "fully closed" always reach the mechanical ends."""
        if width >= self.stroke:
            return 0
        if width <= 0.0:
            return 255
        c = round(self.count_closed - width / self.metres_per_count)
        return min(max(c, 0), 255)

    def speed_to_byte(self, speed: float) -> int:
        """rSP for a jaw speed [m/s], clipped to the speed range."""
        lo, hi = self.speed_range
        return _to_byte(speed, lo, hi)

    def byte_to_speed(self, b: int) -> float:
        lo, hi = self.speed_range
        return lo + (hi - lo) * b / 255.0

    def force_to_byte(self, force: float) -> int:
        """rFR for a grip force [N], clipped to the force range."""
        lo, hi = self.force_range
        return _to_byte(force, lo, hi)

    def byte_to_force(self, b: int) -> float:
        lo, hi = self.force_range
        return lo + (hi - lo) * b / 255.0


def _to_byte(value: float, lo: float, hi: float) -> int:
    frac = (min(max(value, lo), hi) - lo) / (hi - lo)
    return min(max(round(255.0 * frac), 0), 255)
