"""Robust depth at hand keypoints from an aligned depth image, and their 3D positions.

Per keypoint, a small window around its pixel; pixels that are holes (0, NaN), outside the
sensor's range or far from the hand's depth (background behind the fingers, flying pixels
between hand and background) are discarded, then the median of what stays near the
window's median. Keypoints without enough valid pixels, or far from the hand's depth, are
dropped (NaN), never guessed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from unsnap.perception.config import DepthConfig
from unsnap.perception.intrinsics import CameraIntrinsics

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class KeypointDepths:
    """Result of `sample_keypoint_depths`.

    depth_m: (n,) robust depth per keypoint [m], NaN where dropped.
    valid: (n,) True where `depth_m` is usable.
    hand_depth_m: median depth of the valid keypoints [m] (NaN if none).
    """

    depth_m: F64
    valid: NDArray[np.bool_]
    hand_depth_m: float


_DEFAULT = DepthConfig()


def _pick_median(v: NDArray[np.floating], start: NDArray[np.intp], count: NDArray[np.intp]) -> F64:
    """Median of v[i, start_i : start_i + count_i] of the row-sorted `v`; NaN where count 0."""
    last = v.shape[1] - 1
    rows = np.arange(v.shape[0])
    i1 = np.minimum(np.maximum(start + (count - 1) // 2, 0), last)
    i2 = np.minimum(start + count // 2, last)
    med = 0.5 * (v[rows, i1].astype(np.float64) + v[rows, i2])
    med[count <= 0] = np.nan
    return med


def _range_median(
    v: NDArray[np.floating], lo: F64 | float, hi: F64 | float
) -> tuple[F64, NDArray[np.intp]]:
    """Row-wise median of the entries of the row-sorted `v` (n, k) within [lo, hi].

    On a sorted row the entries inside a value range are contiguous, so one sort serves
    every rejection pass. NaN where a row has none; also the counts.
    """
    lo_a = np.reshape(lo, (-1, 1))
    hi_a = np.reshape(hi, (-1, 1))
    start = (v < lo_a).sum(axis=1)
    count = (v <= hi_a).sum(axis=1) - start
    return _pick_median(v, start, count), count


def _median(x: F64) -> float:
    """Median of a short 1D array (faster than np.median at this size)."""
    s = np.sort(x)
    m = s.shape[0]
    return float(0.5 * (s[(m - 1) // 2] + s[m // 2]))


def sample_keypoint_depths(
    depth_m: NDArray[np.floating],
    uv: F64,
    config: DepthConfig | None = None,
    *,
    use: NDArray[np.bool_] | None = None,
) -> KeypointDepths:
    """Robust depths at pixels `uv` (n, 2) [px] in the (h, w) depth image [m].

    Args:
        depth_m: aligned depth image; 0, NaN and out-of-range values are holes.
        uv: keypoint pixels (pixel-centre convention); those outside the image are dropped.
        config: window and rejection thresholds.
        use: (n,) keypoints to consider (default all).
    """
    c = config or _DEFAULT
    h, w = depth_m.shape
    n = uv.shape[0]
    r = c.window_px // 2
    ui = np.rint(uv[:, 0])
    vi = np.rint(uv[:, 1])
    inside = (ui >= 0) & (ui < w) & (vi >= 0) & (vi < h)  # NaN compares False (no warning)
    if use is not None:
        inside &= use
    offs = np.arange(-r, r + 1)
    cols = np.where(inside, ui, 0).astype(np.intp)[:, None] + offs  # (n, k)
    rows = np.where(inside, vi, 0).astype(np.intp)[:, None] + offs
    patch = depth_m[
        np.minimum(np.maximum(rows, 0), h - 1)[:, :, None],
        np.minimum(np.maximum(cols, 0), w - 1)[:, None, :],
    ]
    patch = patch.reshape(n, -1)
    ok = (patch >= c.min_depth_m) & (patch <= c.max_depth_m)  # NaN compares False
    if r > 0:
        in_img = ((rows >= 0) & (rows < h))[:, :, None] & ((cols >= 0) & (cols < w))[:, None, :]
        ok &= in_img.reshape(n, -1)
    ok &= inside[:, None]
    v = np.where(ok, patch, np.inf)
    v.sort(axis=1)

    count1 = ok.sum(axis=1)
    seen = count1 > 0
    if not seen.any():
        return KeypointDepths(np.full(n, np.nan), np.zeros(n, dtype=bool), float("nan"))
    med1 = _pick_median(v, np.zeros(n, dtype=np.intp), count1)
    # The hand's depth: median over keypoints; most keypoint windows lie on the hand.
    hand_ref = _median(med1[seen])
    lo = hand_ref - c.hand_band_m
    hi = hand_ref + c.hand_band_m
    med2, count2 = _range_median(v, lo, hi)
    has = count2 > 0
    med2_ = np.where(has, med2, hand_ref)
    med3, count3 = _range_median(
        v, np.maximum(lo, med2_ - c.inlier_tol_m), np.minimum(hi, med2_ + c.inlier_tol_m)
    )
    valid = has & (count3 >= max(1, int(np.ceil(c.min_valid_fraction * v.shape[1]))))
    if valid.any():
        hand_ref = _median(med3[valid])
        valid &= np.abs(med3 - hand_ref) <= c.max_keypoint_deviation_m
    depth = np.where(valid, med3, np.nan)
    hand_depth = _median(depth[valid]) if valid.any() else float("nan")
    return KeypointDepths(depth, valid, hand_depth)


def lift_keypoints(
    uv: F64,
    depth_m: NDArray[np.floating],
    intrinsics: CameraIntrinsics,
    config: DepthConfig | None = None,
) -> tuple[F64, NDArray[np.bool_]]:
    """Keypoint pixels (n, 2) -> (n, 3) camera-frame points [m] (NaN rows where dropped) and
    the (n,) validity mask."""
    kd = sample_keypoint_depths(depth_m, uv, config)
    points = np.full((uv.shape[0], 3), np.nan)
    if kd.valid.any():
        points[kd.valid] = intrinsics.deproject(uv[kd.valid], kd.depth_m[kd.valid])
    return points, kd.valid
