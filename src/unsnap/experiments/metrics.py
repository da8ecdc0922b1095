"""Per-trial metrics: the paper's pose deviation ||p_t - p_0|| + 2 acos|q_t . q_0| on
time scaled to 16 s, and the summary statistics of a method's trials."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.errors import ConfigError

F64 = NDArray[np.float64]

SCALED_DURATION = 16.0
"""[s] The paper plots each trial's deviation on its time scaled to this length."""

SCALED_SAMPLES = 161
"""Samples of the scaled time axis (0.1 s apart on 0..16 s)."""


def deviation_series(p0: ArrayLike, q0: ArrayLike, P: ArrayLike, Q: ArrayLike) -> F64:
    """(k,) deviations ||p_i - p0|| + 2 acos|q_i . q0| [m + rad] of poses P (k, 3) [m],
    Q (k, 4) wxyz from the reference (p0, q0). Quaternions need not be normalised; q and -q
    are the same rotation."""
    Pa = np.atleast_2d(np.asarray(P, dtype=float))
    Qa = np.atleast_2d(np.asarray(Q, dtype=float))
    p0a = np.asarray(p0, dtype=float).reshape(3)
    q0a = np.asarray(q0, dtype=float).reshape(4)
    if Pa.shape[1:] != (3,) or Qa.shape[1:] != (4,) or len(Pa) != len(Qa):
        raise ConfigError(
            f"expected P (k, 3) and Q (k, 4) of the same length, got {Pa.shape} and {Qa.shape}",
            field="poses",
        )
    qn = Qa / np.linalg.norm(Qa, axis=1, keepdims=True)
    d = np.abs(qn @ (q0a / np.linalg.norm(q0a)))
    theta = 2.0 * np.arccos(np.clip(d, 0.0, 1.0))
    return np.asarray(np.linalg.norm(Pa - p0a, axis=1) + theta, dtype=float)


def scaled_time_axis(scaled_duration: float = SCALED_DURATION, n: int = SCALED_SAMPLES) -> F64:
    """(n,) the common normalised time axis 0..scaled_duration [s]."""
    return np.linspace(0.0, scaled_duration, n)


def scale_to_duration(
    t: ArrayLike,
    y: ArrayLike,
    *,
    duration: float,
    scaled_duration: float = SCALED_DURATION,
    n: int = SCALED_SAMPLES,
) -> tuple[F64, F64]:
    """Resample a trial's series y(t), t in [0, duration] [s], onto the normalised axis:
    sample i of the result is y at t = duration * tau_i / scaled_duration (linear
    interpolation; held constant before the first and after the last finite sample).
    NaN samples (e.g. frames where a marker was not seen) are skipped. All NaN if no sample
    is finite.

    Returns:
        tau (n,) [s] and the resampled y (n,).
    """
    ta = np.asarray(t, dtype=float).reshape(-1)
    ya = np.asarray(y, dtype=float).reshape(-1)
    if ta.shape != ya.shape:
        raise ConfigError(f"t {ta.shape} and y {ya.shape} differ in length", field="series")
    if not (math.isfinite(duration) and duration > 0.0):
        raise ConfigError(
            f"duration must be a positive time [s], got {duration!r}", field="duration"
        )
    if n < 2:
        raise ConfigError(f"need at least 2 samples, got {n}", field="n")
    tau = scaled_time_axis(scaled_duration, n)
    ok = np.isfinite(ta) & np.isfinite(ya)
    if not ok.any():
        return tau, np.full(n, np.nan)
    ts, ys = ta[ok], ya[ok]
    order = np.argsort(ts, kind="stable")
    return tau, np.interp(tau * (duration / scaled_duration), ts[order], ys[order])


def mean_sd(values: Sequence[float] | F64) -> tuple[float, float, int]:
    """Mean, sample standard deviation (0 for one value) and count of the finite values;
    (nan, nan, 0) if there are none."""
    v = np.asarray(values, dtype=float).reshape(-1)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return math.nan, math.nan, 0
    sd = float(v.std(ddof=1)) if v.size > 1 else 0.0
    return float(v.mean()), sd, int(v.size)


def band(curves: Sequence[Sequence[float]] | F64) -> tuple[F64, F64]:
    """Mean and standard deviation across curves (m, n) at each of the n samples, over
    the curves finite there (nan where none is)."""
    C = np.asarray(curves, dtype=float)
    if C.ndim != 2 or C.shape[0] == 0:
        return np.array([]), np.array([])
    ok = np.isfinite(C)
    cnt = ok.sum(axis=0)
    Z = np.where(ok, C, 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = np.where(cnt > 0, Z.sum(axis=0) / np.maximum(cnt, 1), np.nan)
        var = np.where(
            cnt > 1,
            (np.where(ok, (C - mean) ** 2, 0.0)).sum(axis=0) / np.maximum(cnt - 1, 1),
            0.0,
        )
    sd = np.where(cnt > 0, np.sqrt(var), np.nan)
    return mean, sd


OSCILLATION_THRESHOLD = 5.0
"""[N] A swing of the mount force counts as an oscillation when it rises and then falls by
more than this (issue 21: post-release oscillations above 5 N)."""

OSCILLATION_SMOOTHING = 0.02
"""[s] Moving-mean window the force is smoothed with before swings are counted: the
closed loop rings at a few hertz; the contacts' tick-to-tick chatter (hundreds of hertz
in the exact mount load) is not ringing."""


def count_oscillations(
    values: Sequence[float] | F64, threshold: float = OSCILLATION_THRESHOLD, *, smooth: int = 1
) -> int:
    """Oscillations in a series (e.g. the mount force [N] after the release), after a
    moving mean over `smooth` samples (1: none): each rise of more than `threshold` above
    the lowest value since the last counted swing, followed by a fall of more than
    `threshold` below the highest value of that rise, counts once. Non-finite samples are
    skipped; a monotone or flat series has none."""
    if not (math.isfinite(threshold) and threshold > 0.0):
        raise ConfigError(
            f"threshold must be a positive force [N], got {threshold!r}", field="threshold"
        )
    if smooth < 1:
        raise ConfigError(f"smooth must be 1 or more samples, got {smooth!r}", field="smooth")
    v = np.asarray(values, dtype=float).reshape(-1)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0
    if smooth > 1 and v.size >= smooth:
        v = np.convolve(v, np.full(smooth, 1.0 / smooth), mode="valid")
    count = 0
    lo = hi = float(v[0])
    rising = False  # a rise of more than threshold is under way
    for f in v.tolist():
        if not rising:
            lo = min(lo, f)
            if f - lo > threshold:
                rising, hi = True, f
        else:
            hi = max(hi, f)
            if hi - f > threshold:
                count += 1
                rising, lo = False, f
    return count
