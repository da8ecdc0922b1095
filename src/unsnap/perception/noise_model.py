"""Measured noise and latency of the hand tracker, as defaults for a simulated operator.

How they were measured (``python benchmarks/hand_tracking.py --frames 150 --noise``, on the
project's 2-core Xeon CI class of machine, CPU only, pinned to one core, MediaPipe 0.10.21,
model_complexity 1, 640x480):

- a still hand: Debian opencv-doc's handDst.jpg, each frame re-noised with Gaussian colour
  noise (sigma 6 grey levels; 2 levels gives about half the pixel jitter) and paired with a
  fresh synthetic aligned depth map (hand plane at 0.42-0.48 m, iid 2 mm depth noise per
  pixel, 1.5 % 3x3 holes, 2 % NaN pixels, flying pixels at the silhouette), intrinsics
  fx = fy = 1400 px; 140 tracked frames after 10 warm-up frames;
- the raw figures are of `HandPose.T_cam_hand_raw`, the filtered ones of `T_cam_hand` with
  the default `FilterConfig`; filter lag is the One Euro filter alone on ideal ramps at 30 Hz;
- processing latency is `HandTracker.process` wall time per frame (MediaPipe + the rest).

What these do not include, and what a simulated operator should add on top: motion blur
and lighting changes of real video (MediaPipe jitters more on real footage), spatially
correlated depth noise of real ToF/stereo sensors (which averages less than iid noise, so
the z jitter can approach the per-pixel noise, ~1-2 mm at 0.5 m), and the camera's own
exposure-to-host latency (not measurable without the device). Re-measure on a recording of
a real still hand with ``--recording DIR`` (from ``unsnap record-camera``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from unsnap.geometry.se3 import rotvec_to_matrix

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class HandTrackingNoise:
    """Tracking error statistics (standard deviations per frame, camera frame axes).

    landmark_pixel_std_px: MediaPipe's wrist landmark jitter (u, v) [px].
    position_std_m: raw wrist position jitter (x, y, z) [m] (before filtering).
    orientation_std_rad: raw hand orientation jitter, rms angle [rad].
    filtered_position_std_m, filtered_orientation_std_rad: the same after the default filter.
    processing_latency_s: median time from frame to pose on one core [s].
    processing_latency_p95_s: its 95th percentile [s].
    filter_lag_s: delay of the default position filter behind a ramp, at 0.1, 0.3, 1.0 m/s [s].
    orientation_filter_lag_s: the same for rotation ramps of 0.5 and 2.0 rad/s [s].
    frame_period_s: the camera period the figures assume [s] (30 fps).
    """

    landmark_pixel_std_px: tuple[float, float]
    position_std_m: tuple[float, float, float]
    orientation_std_rad: float
    filtered_position_std_m: tuple[float, float, float]
    filtered_orientation_std_rad: float
    processing_latency_s: float
    processing_latency_p95_s: float
    filter_lag_s: tuple[float, float, float]
    orientation_filter_lag_s: tuple[float, float]
    frame_period_s: float = 1.0 / 30.0

    def lateral_std_m(self, depth_m: float, focal_px: float) -> tuple[float, float]:
        """Raw wrist jitter across the image (x, y) [m] for another distance [m] or lens
        [px]: the landmark pixel jitter back-projected (it matches `position_std_m` at the
        measurement's 0.42 m and 1400 px)."""
        u, v = self.landmark_pixel_std_px
        return u * depth_m / focal_px, v * depth_m / focal_px

    def perturb(self, T_cam_hand: F64, rng: np.random.Generator) -> F64:
        """A raw measurement of the true pose `T_cam_hand` (4, 4): Gaussian position jitter
        and a random rotation of rms angle `orientation_std_rad`. Feed it through the same
        One Euro filter as the tracker for filtered-level noise and lag."""
        T = np.array(T_cam_hand, dtype=float)
        T[:3, 3] += rng.normal(0.0, self.position_std_m)
        # A rotation vector with iid components of std s has rms angle s * sqrt(3).
        rv = rng.normal(0.0, self.orientation_std_rad / np.sqrt(3.0), 3)
        T[:3, :3] = rotvec_to_matrix(rv) @ T[:3, :3]
        return T


MEASURED = HandTrackingNoise(
    landmark_pixel_std_px=(0.94, 1.89),
    position_std_m=(0.28e-3, 0.57e-3, 0.39e-3),
    orientation_std_rad=np.deg2rad(0.81),
    filtered_position_std_m=(0.13e-3, 0.16e-3, 0.13e-3),
    filtered_orientation_std_rad=np.deg2rad(0.14),
    processing_latency_s=8.6e-3,
    processing_latency_p95_s=9.7e-3,
    filter_lag_s=(60.6e-3, 38.8e-3, 20.1e-3),
    orientation_filter_lag_s=(84.5e-3, 46.8e-3),
)
"""Figures of the module docstring's measurement (sigma 6 colour noise case)."""
