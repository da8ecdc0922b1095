"""The hand tracker's output for one hand in one frame."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.geometry.se3 import matrix_to_quat
from unsnap.perception.hand_landmarks import Handedness

F64 = NDArray[np.float64]

PoseSource = Literal["rgbd", "rgb_pnp"]


@dataclass(frozen=True)
class HandPose:
    """A tracked hand.

    Attributes:
        timestamp_s: the camera frame's timestamp [s].
        T_cam_hand: (4, 4) filtered hand frame in the camera frame (see `hand_frame`).
        T_cam_hand_raw: (4, 4) the same before temporal filtering.
        keypoints_cam: (21, 3) 3D keypoints in the camera frame [m], NaN rows where dropped.
        valid: (21,) True where `keypoints_cam` is measured.
        handedness: the operator's hand.
        grip: closure in [0, 1] (0 open, 1 closed); grip_closed: with hysteresis.
        confidence: in [0, 1]: MediaPipe's handedness score times the fraction of
            keypoints with valid 3D.
        track_id: increases whenever the hand is re-acquired after a loss or an outlier run;
            a consumer must re-anchor (never jump) when it changes.
        source: ``rgbd`` (depth image) or ``rgb_pnp`` (RGB only, less accurate).
    """

    timestamp_s: float
    T_cam_hand: F64
    T_cam_hand_raw: F64
    keypoints_cam: F64
    valid: NDArray[np.bool_]
    handedness: Handedness
    grip: float
    grip_closed: bool
    confidence: float
    track_id: int
    source: PoseSource

    @property
    def position_cam(self) -> F64:
        """(3,) wrist position in the camera frame [m]."""
        return self.T_cam_hand[:3, 3].copy()

    @property
    def quat_cam(self) -> F64:
        """(4,) hand orientation in the camera frame, (w, x, y, z)."""
        return matrix_to_quat(self.T_cam_hand[:3, :3])

    def T_world_hand(self, T_world_cam: ArrayLike) -> F64:
        """(4, 4) hand pose in the world frame given the camera calibration."""
        return np.asarray(T_world_cam, dtype=float) @ self.T_cam_hand

    def age_s(self, now_s: float) -> float:
        """Seconds since the frame, on the camera source's clock."""
        return now_s - self.timestamp_s
