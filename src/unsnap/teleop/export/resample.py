"""Resampling an episode onto a regular, slower timeline `t0 + k / rate` (k = 0, 1, ... while
within the recording), for policies trained at 10-50 Hz from a 500 Hz recording.

How each series is carried to an output time t (i: the last recorded sample at or before t,
j = i + 1, s: t's fraction of the way from t_i to t_j):
- held (zero-order hold: sample i): the gripper command (`.../gripper_target`), the phase
  (`obs/phase`), the hand's grip (`.../grip_closed`), booleans and camera frames: a command
  or a label is what it was last set to, never a blend of two;
- 4x4 transforms (`.../T_*`): position linear, rotation by slerp;
- poses (`.../pose`, position + quaternion w, x, y, z): position linear, quaternion slerp;
- everything else (joint positions and velocities, wrenches, widths, joint commands):
  linear.
An interpolated value whose neighbour is not finite (a lost hand's NaN pose) is held
instead, so a lost sample never leaks into its neighbours and is never invented. Values are
point samples: nothing is low-pass filtered before downsampling.
"""

from __future__ import annotations

import numpy as np

from unsnap.errors import ConfigError
from unsnap.teleop.export.layout import is_depth, is_image
from unsnap.teleop.export.rotations import slerp_matrices, slerp_quats
from unsnap.teleop.recorder import Episode

HELD_LEAVES = ("gripper_target", "phase", "grip_closed")
_TOL = 1e-9  # [s] an output time this close after a recorded one counts as at it


def how(key: str, sample_shape: tuple[int, ...], dtype: np.dtype) -> str:
    """'held', 'transform', 'pose' or 'linear': how `resample` carries the series."""
    leaf = key.rsplit("/", 1)[-1]
    if (
        leaf in HELD_LEAVES
        or dtype == np.bool_
        or is_image(key, sample_shape)
        or is_depth(key, sample_shape)
    ):
        return "held"
    if leaf.startswith("T_") and sample_shape == (4, 4):
        return "transform"
    if leaf == "pose" and sample_shape == (7,):
        return "pose"
    return "linear"


def output_times(t: np.ndarray, rate_hz: float) -> np.ndarray:
    """(m,) [s]: t[0] + k / rate_hz for every k that stays within the recording."""
    step = 1.0 / rate_hz
    m = int(np.floor((t[-1] - t[0]) / step + 1e-6)) + 1
    return t[0] + np.arange(m) * step


def recorded_rate(ep: Episode) -> float:
    """[Hz] the episode's sample rate: 1 / meta period_s, else from its median time step."""
    period = float(ep.meta.get("period_s", 0.0) or 0.0)
    if period <= 0 and ep.n > 1:
        period = float(np.median(np.diff(ep.series["t"])))
    return 1.0 / period if period > 0 else float("inf")


def resample(ep: Episode, rate_hz: float, *, source: str | None = None) -> Episode:
    """The episode at `rate_hz` [Hz] (at most its recorded rate: upsampling would invent
    samples); meta gets `period_s` = 1 / rate_hz and keeps the recorded one as
    `recorded_period_s`."""
    if not np.isfinite(rate_hz) or rate_hz <= 0:
        raise ConfigError(f"{rate_hz:g} Hz is not a positive rate", source=source, field="rate")
    have = recorded_rate(ep)
    if rate_hz > have * (1 + 1e-6):
        raise ConfigError(
            f"{rate_hz:g} Hz is above the recorded {have:g} Hz (resampling only slows down)",
            source=source,
            field="rate",
        )
    t = ep.series["t"]
    tq = output_times(t, rate_hz)
    i = np.clip(np.searchsorted(t, tq + _TOL, side="right") - 1, 0, len(t) - 1)
    j = np.minimum(i + 1, len(t) - 1)
    span = t[j] - t[i]
    s = np.where(span > 0, (tq - t[i]) / np.where(span > 0, span, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    out = {"t": tq}
    for k, a in ep.series.items():
        if k != "t":
            out[k] = _carry(a, how(k, a.shape[1:], a.dtype), i, j, s)
    meta = {
        **ep.meta,
        "period_s": 1.0 / rate_hz,
        "recorded_period_s": ep.meta.get("period_s", 1.0 / have),
    }
    return Episode(out, meta)


def _carry(a: np.ndarray, kind: str, i: np.ndarray, j: np.ndarray, s: np.ndarray) -> np.ndarray:
    held = a[i].copy()
    if kind == "held":
        return held
    lo, hi = a[i], a[j]
    flat = (len(i), -1)
    blend = (s > 0) & np.all(np.isfinite(lo.reshape(flat)), axis=1)
    blend &= np.all(np.isfinite(hi.reshape(flat)), axis=1)
    if not blend.any():
        return held
    b, sb = np.flatnonzero(blend), s[blend]
    out = held.astype(np.float64)
    if kind == "transform":
        out[b, :3, 3] = lo[b, :3, 3] + sb[:, None] * (hi[b, :3, 3] - lo[b, :3, 3])
        out[b, :3, :3] = slerp_matrices(lo[b, :3, :3], hi[b, :3, :3], sb)
    elif kind == "pose":
        out[b, :3] = lo[b, :3] + sb[:, None] * (hi[b, :3] - lo[b, :3])
        out[b, 3:] = slerp_quats(lo[b, 3:], hi[b, 3:], sb)
    else:
        w = sb.reshape((-1,) + (1,) * (a.ndim - 1))
        out[b] = lo[b] + w * (hi[b] - lo[b])
    return out
