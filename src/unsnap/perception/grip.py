"""Grip command from the thumb-tip to index-tip distance: a continuous closure in [0, 1]
and an open/closed state with hysteresis, so a pinch held near the threshold does not
chatter the gripper."""

from __future__ import annotations

import math
from dataclasses import dataclass

from unsnap.perception.config import GripConfig


@dataclass(frozen=True)
class GripReading:
    """value: closure in [0, 1] (0 open, 1 closed). closed: hysteresis state.
    distance_m: the thumb-index distance used [m], None when it was not measured this
    frame (the previous value and state are held)."""

    value: float
    closed: bool
    distance_m: float | None


class GripEstimator:
    """Stateful grip estimate; `update` once per frame."""

    def __init__(self, config: GripConfig | None = None) -> None:
        self.config = config or GripConfig()
        self.reset()

    def reset(self) -> None:
        """Back to open."""
        self._value = 0.0
        self._closed = False

    def closure(self, distance_m: float) -> float:
        """Continuous closure of a thumb-index distance [m], clipped to [0, 1]."""
        c = self.config
        s = (c.open_distance_m - distance_m) / (c.open_distance_m - c.closed_distance_m)
        return min(1.0, max(0.0, s))

    def update(self, distance_m: float | None) -> GripReading:
        """New distance [m] (None or NaN: not measured, hold)."""
        if distance_m is None or not math.isfinite(distance_m):
            return GripReading(self._value, self._closed, None)
        c = self.config
        if self._closed and distance_m > c.open_above_m:
            self._closed = False
        elif not self._closed and distance_m < c.close_below_m:
            self._closed = True
        self._value = self.closure(distance_m)
        return GripReading(self._value, self._closed, float(distance_m))
