"""Arm modes and bumpless switching between them.

- POSITION: x_ref = x_hat (the operator target).
- HYBRID: x_ref = x_hat (+) x, x the admittance correction (started at rest, x = 0).
- LOCKED: x_ref = the reference at the moment of locking, whatever the operator does (the
  fixation arm after grasping).

Switching never makes the reference jump: at a switch the offset between the last output
and the new mode's reference is captured (translation [m] and rotation vector [rad]) and
faded to zero over `blend_time` with a quintic smoothstep, so position and velocity stay
continuous (the safety layer's limits then bound whatever motion remains).
"""

from __future__ import annotations

from enum import StrEnum

import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.fast_so3 import exp_rotvec, rotvec_between
from unsnap.errors import check_range
from unsnap.geometry.se3 import F64


class ArmMode(StrEnum):
    POSITION = "position"
    HYBRID = "hybrid"
    LOCKED = "locked"


def smoothstep5(s: float) -> float:
    """Quintic 0 -> 1 on [0, 1] with zero first and second derivatives at both ends."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 1.0
    return s * s * s * (10.0 + s * (-15.0 + 6.0 * s))


class BumplessBlend:
    """Fades a captured pose offset to zero after a mode switch.

    `start(T_world_last, T_world_new, t)` records offset = T_last (-) T_new at time t [s];
    `apply(T_world_raw, t)` returns T_raw (+) (1 - smoothstep5((t - t0) / blend_time)) offset.
    """

    def __init__(self, blend_time: float):
        self.blend_time = check_range(blend_time, field="blend_time", low=0.0, high=10.0, unit="s")
        self._dp = np.zeros(3)
        self._dr = np.zeros(3)
        self._t0 = -np.inf
        self.active = False

    def start(self, T_world_last: ArrayLike, T_world_new: ArrayLike, t: float) -> None:
        Tl = np.asarray(T_world_last, dtype=float)
        Tn = np.asarray(T_world_new, dtype=float)
        self._dp = Tl[:3, 3] - Tn[:3, 3]
        self._dr = np.array(rotvec_between(Tl[:3, :3], Tn[:3, :3]))
        self._t0 = t
        self.active = self.blend_time > 0.0 and bool(
            np.any(self._dp != 0.0) or np.any(self._dr != 0.0)
        )

    def apply(self, T_world_raw: ArrayLike, t: float) -> F64:
        T = np.asarray(T_world_raw, dtype=float)
        if not self.active:
            return T
        s = 1.0 - smoothstep5((t - self._t0) / self.blend_time)
        if s <= 0.0:
            self.active = False
            return T
        out = T.copy()
        out[:3, 3] += s * self._dp
        x, y, z = (float(c) for c in s * self._dr)
        out[:3, :3] = exp_rotvec(x, y, z).dot(T[:3, :3])
        return out
