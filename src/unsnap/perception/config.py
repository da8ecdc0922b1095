"""Typed configuration of the hand tracker, validated at the edge (YAML -> pydantic ->
`ConfigError` naming file, field and allowed range). Defaults are the tuned values; the
measurements behind the filter and noise defaults are in `noise_model`."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from unsnap.perception.validation import load_model


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class LandmarkConfig(_Strict):
    """MediaPipe Hands settings (always video mode: landmarks are tracked between frames)."""

    max_num_hands: int = Field(default=1, ge=1, le=2, description="hands to detect")
    model_complexity: Literal[0, 1] = Field(
        default=1, description="0 = lite model (faster), 1 = full model"
    )
    min_detection_confidence: float = Field(default=0.5, ge=0.0, le=1.0)
    min_tracking_confidence: float = Field(default=0.5, ge=0.0, le=1.0)


class DepthConfig(_Strict):
    """Robust depth at a keypoint from the aligned depth image (see `depth_sampling`)."""

    window_px: int = Field(default=7, ge=1, le=31, description="odd side of the square window [px]")
    min_depth_m: float = Field(default=0.15, gt=0.0, description="nearer depths are invalid [m]")
    max_depth_m: float = Field(default=3.0, gt=0.0, description="farther depths are invalid [m]")
    min_valid_fraction: float = Field(
        default=0.2, gt=0.0, le=1.0, description="of the window, after rejection"
    )
    hand_band_m: float = Field(
        default=0.12,
        gt=0.0,
        le=1.0,
        description="pixels farther than this from the hand's depth are background [m]",
    )
    inlier_tol_m: float = Field(
        default=0.015, gt=0.0, le=0.5, description="window pixels kept around the median [m]"
    )
    max_keypoint_deviation_m: float = Field(
        default=0.15,
        gt=0.0,
        le=1.0,
        description="keypoints this far from the hand's median depth are dropped [m]",
    )

    @model_validator(mode="after")
    def _check(self) -> DepthConfig:
        if self.window_px % 2 == 0:
            raise ValueError(f"window_px must be odd, got {self.window_px}")
        if self.max_depth_m <= self.min_depth_m:
            raise ValueError(
                f"max_depth_m ({self.max_depth_m}) must exceed min_depth_m ({self.min_depth_m})"
            )
        return self


class GripConfig(_Strict):
    """Grip from the thumb-tip to index-tip distance [m], with hysteresis.

    The continuous value is 0 at `open_distance_m` or wider and 1 at `closed_distance_m` or
    narrower; the boolean closes below `close_below_m` and reopens above `open_above_m`.
    """

    closed_distance_m: float = Field(default=0.02, gt=0.0, le=0.3)
    open_distance_m: float = Field(default=0.09, gt=0.0, le=0.3)
    close_below_m: float = Field(default=0.035, gt=0.0, le=0.3)
    open_above_m: float = Field(default=0.055, gt=0.0, le=0.3)

    @model_validator(mode="after")
    def _check(self) -> GripConfig:
        if not self.closed_distance_m < self.open_distance_m:
            raise ValueError("closed_distance_m must be smaller than open_distance_m")
        if not self.close_below_m < self.open_above_m:
            raise ValueError(
                "close_below_m must be smaller than open_above_m (the hysteresis band)"
            )
        return self


class OneEuroConfig(_Strict):
    """One Euro filter (Casiez et al. 2012): cutoff = min_cutoff + beta * |speed|.

    Lower `min_cutoff_hz` for less jitter at rest; raise `beta` for less lag in fast motion.
    """

    min_cutoff_hz: float = Field(default=1.0, gt=0.0, le=100.0)
    beta: float = Field(
        default=0.0, ge=0.0, le=1000.0, description="[s/m] for position, [s/rad] for rotation"
    )
    d_cutoff_hz: float = Field(
        default=1.0, gt=0.0, le=100.0, description="cutoff of the speed estimate"
    )


class FilterConfig(_Strict):
    """Temporal filtering of the hand pose (defaults measured in `noise_model`)."""

    enabled: bool = True
    position: OneEuroConfig = OneEuroConfig(min_cutoff_hz=1.5, beta=4.0)
    orientation: OneEuroConfig = OneEuroConfig(min_cutoff_hz=1.0, beta=0.5)


class HandTrackerConfig(_Strict):
    """Everything `HandTracker` needs, loadable from YAML (`load_tracker_config`).

    mode: ``rgbd`` needs depth, ``rgb_pnp`` uses MediaPipe's metric landmarks and solvePnP
        (less accurate, see `pnp`), ``auto`` picks ``rgbd`` when a frame has depth.
    mirrored: True if the camera delivers a mirror (selfie) view: colour and depth are both
        mirrored and the frame's intrinsics describe the mirrored images; poses are then
        reported in the physical (un-mirrored, right-handed) camera frame.
    hand: which hand drives the pose (``any`` = the best-scored one).
    thumb_base: landmark used as the paper's "thumb base" (1 = CMC, 2 = MCP).
    min_keypoints: fewer keypoints with valid 3D -> no pose this frame.
    stale_after_s: a pose older than this is no pose [s].
    max_speed_m_s: a wrist displacement faster than this between frames is an outlier, the
        frame gives no pose [m/s]; `reacquire_after_frames` such frames in a row start a new
        track (the consumer re-anchors).
    hand_scale_range: the palm's measured 3D size relative to MediaPipe's average hand must
        lie in this range; outside it the depth belongs to something else (e.g. the hand is
        a hole and the window saw the background behind it), so no pose.
    label_flip_gate: a lone hand whose label just flipped but whose wrist is within this
        fraction of the image width of the other label's recent track keeps that label.
    """

    mode: Literal["rgbd", "rgb_pnp", "auto"] = "auto"
    mirrored: bool = False
    hand: Literal["left", "right", "any"] = "any"
    thumb_base: Literal[1, 2] = 2
    min_keypoints: int = Field(default=8, ge=3, le=21)
    stale_after_s: float = Field(default=0.25, gt=0.0, le=10.0)
    max_speed_m_s: float = Field(default=4.0, gt=0.0, le=50.0)
    reacquire_after_frames: int = Field(default=3, ge=1, le=100)
    hand_scale_range: tuple[float, float] = Field(
        default=(0.6, 1.6), description="measured palm size / MediaPipe's average-hand palm size"
    )
    label_flip_gate: float = Field(
        default=0.1,
        ge=0.0,
        le=1.0,
        description="a lone hand this near the other label's track keeps its label [image widths]",
    )
    landmarks: LandmarkConfig = LandmarkConfig()
    depth: DepthConfig = DepthConfig()
    grip: GripConfig = GripConfig()
    filter: FilterConfig = FilterConfig()

    @model_validator(mode="after")
    def _check(self) -> HandTrackerConfig:
        lo, hi = self.hand_scale_range
        if not 0.0 < lo < 1.0 < hi:
            raise ValueError(f"hand_scale_range must satisfy 0 < low < 1 < high, got ({lo}, {hi})")
        return self


def load_tracker_config(
    path: str | Path, *, key: str | None = "hand_tracking"
) -> HandTrackerConfig:
    """Read a `HandTrackerConfig` from the `key` section of a YAML file (whole file if None)."""
    return load_model(HandTrackerConfig, path, key=key)
