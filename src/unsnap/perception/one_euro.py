"""One Euro filters (Casiez, Roussel, Vogel 2012) for a position vector and for a unit
quaternion.

Each sample is smoothed by a first-order low-pass whose cutoff rises with the (smoothed)
speed: cutoff = min_cutoff + beta * |speed|. At rest it removes jitter; in fast motion it
lags little. The quaternion version works on the rotation between the filtered and the new
orientation (a rotation vector), so it never leaves the unit sphere and ignores the q / -q
sign ambiguity. Timestamps drive the filter; a repeated or older timestamp returns the last
output unchanged.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.geometry.se3 import quat_mul, quat_normalize, quat_to_rotvec, rotvec_to_quat
from unsnap.perception.config import OneEuroConfig

F64 = NDArray[np.float64]


def smoothing_factor(cutoff_hz: float, dt_s: float) -> float:
    """Exponential-smoothing weight of a first-order low-pass at `cutoff_hz` over `dt_s`."""
    r = 2.0 * math.pi * cutoff_hz * dt_s
    return r / (r + 1.0)


class OneEuroFilter:
    """One Euro filter of a vector (a position [m], any length); the cutoff follows the norm
    of the velocity, so all components share one cutoff and the direction is kept."""

    def __init__(self, config: OneEuroConfig | None = None) -> None:
        self.config = config or OneEuroConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the history; the next sample passes through unchanged."""
        self._x: F64 | None = None
        self._dx: F64 | None = None
        self._t = -math.inf

    @property
    def value(self) -> F64 | None:
        return None if self._x is None else self._x.copy()

    def __call__(self, t_s: float, x: ArrayLike) -> F64:
        """Filter sample `x` taken at time `t_s` [s]; returns the filtered value."""
        xv = np.asarray(x, dtype=float)
        if self._x is None or self._dx is None:
            self._x, self._dx, self._t = xv.copy(), np.zeros_like(xv), t_s
            return xv.copy()
        dt = t_s - self._t
        if not dt > 0:
            return self._x.copy()
        c = self.config
        dx = (xv - self._x) / dt
        self._dx = self._dx + smoothing_factor(c.d_cutoff_hz, dt) * (dx - self._dx)
        cutoff = c.min_cutoff_hz + c.beta * float(np.linalg.norm(self._dx))
        self._x = self._x + smoothing_factor(cutoff, dt) * (xv - self._x)
        self._t = t_s
        return self._x.copy()


class OneEuroQuaternionFilter:
    """One Euro filter of an orientation, unit quaternion (w, x, y, z); `beta` in [s/rad]."""

    def __init__(self, config: OneEuroConfig | None = None) -> None:
        self.config = config or OneEuroConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the history; the next sample passes through unchanged."""
        self._q: F64 | None = None
        self._w = np.zeros(3)
        self._t = -math.inf

    @property
    def value(self) -> F64 | None:
        return None if self._q is None else self._q.copy()

    def __call__(self, t_s: float, q: ArrayLike) -> F64:
        """Filter orientation `q` taken at `t_s` [s]; returns a unit quaternion with w >= 0."""
        qn = quat_normalize(q)
        if self._q is None:
            self._q, self._w, self._t = qn, np.zeros(3), t_s
            return qn.copy()
        dt = t_s - self._t
        if not dt > 0:
            return self._q.copy()
        c = self.config
        # Rotation from the filtered orientation to the sample, in the filtered body frame.
        delta = quat_to_rotvec(quat_mul(np.array([self._q[0], *(-self._q[1:])]), qn))
        self._w = self._w + smoothing_factor(c.d_cutoff_hz, dt) * (delta / dt - self._w)
        cutoff = c.min_cutoff_hz + c.beta * float(np.linalg.norm(self._w))
        step = smoothing_factor(cutoff, dt) * delta
        self._q = quat_normalize(quat_mul(self._q, rotvec_to_quat(step)))
        self._t = t_s
        return self._q.copy()
