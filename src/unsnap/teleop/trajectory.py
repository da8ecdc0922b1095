"""Minimum-jerk motion between poses (Flash & Hogan 1985), the usual model of a human reach."""

from __future__ import annotations

import numpy as np

from unsnap.geometry.se3 import F64, make_transform, matrix_to_quat, quat_slerp, quat_to_matrix


def min_jerk(s: float) -> float:
    """Normalised minimum-jerk profile: 0 -> 1 as s goes 0 -> 1, zero velocity and
    acceleration at both ends."""
    s = min(max(s, 0.0), 1.0)
    return s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)


def min_jerk_peak_speed(distance: float, duration: float) -> float:
    """[m/s] peak speed of a minimum-jerk reach: 1.875 distance / duration."""
    return 1.875 * distance / duration


class MinJerkReach:
    """A reach from T_start to T_goal over `duration` [s] starting at `t0` [s]."""

    def __init__(self, T_start: F64, T_goal: F64, t0: float, duration: float):
        if duration <= 0:
            raise ValueError(f"duration must be > 0 s, got {duration}")
        self.T_start = np.asarray(T_start, float)
        self.T_goal = np.asarray(T_goal, float)
        self.t0 = t0
        self.duration = duration
        self._q0 = matrix_to_quat(self.T_start[:3, :3])
        self._q1 = matrix_to_quat(self.T_goal[:3, :3])

    def done(self, t: float) -> bool:
        return t >= self.t0 + self.duration

    def __call__(self, t: float) -> F64:
        s = min_jerk((t - self.t0) / self.duration)
        p = (1 - s) * self.T_start[:3, 3] + s * self.T_goal[:3, 3]
        return make_transform(quat_to_matrix(quat_slerp(self._q0, self._q1, s)), p)
