"""RGB-only 3D hand keypoints, for a webcam without depth: the rigid transform that best
maps MediaPipe's metric world landmarks onto the image landmarks (OpenCV solvePnP with the
camera intrinsics), applied to the world landmarks.

Less accurate than RGB-D, and say so to users: MediaPipe's world landmarks assume an
average hand, so the distance to the camera scales with the operator's true hand size
(roughly +-15 % for adults: +-7 cm at 0.5 m), depth jitters several times more than
lateral position, and finger articulation errors in the model enter the pose. Orientation
and lateral motion are usable for teleoperation; absolute depth is not metric.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from unsnap.perception.hand_landmarks import HandLandmarks
from unsnap.perception.intrinsics import CameraIntrinsics

F64 = NDArray[np.float64]

MAX_REPROJECTION_FRACTION = 0.06
"""A PnP fit whose reprojection rms exceeds this fraction of the hand's image size (the
diagonal of its landmarks' bounding box) is rejected: the landmarks are inconsistent.
MediaPipe's world and image landmarks of a real photo disagree by about 2 % of it."""


@dataclass(frozen=True)
class PnPResult:
    """keypoints_cam: (21, 3) [m]; valid: (21,); T_cam_model: (4, 4) pose of MediaPipe's world
    landmark frame in the camera; rms_px: reprojection error of the fit [px]."""

    keypoints_cam: F64
    valid: NDArray[np.bool_]
    T_cam_model: F64
    rms_px: float


def pnp_keypoints(
    landmarks: HandLandmarks,
    intrinsics: CameraIntrinsics,
    *,
    max_rms_fraction: float = MAX_REPROJECTION_FRACTION,
) -> PnPResult | None:
    """3D keypoints in the camera frame from one hand's landmarks, or None if the fit fails,
    lands behind the camera or reprojects worse than `max_rms_fraction` of the hand's size."""
    if landmarks.world_m is None:
        return None
    inside = intrinsics.contains(landmarks.uv)
    if int(inside.sum()) < 6:
        return None
    obj = np.ascontiguousarray(landmarks.world_m[inside], dtype=np.float64)
    img = np.ascontiguousarray(landmarks.uv[inside], dtype=np.float64)
    K = intrinsics.K
    dist = intrinsics.opencv_distortion
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    t = tvec.reshape(3)
    pts = landmarks.world_m @ R.T + t
    if not np.all(pts[:, 2] > 0):
        return None
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - img) ** 2, axis=1))))
    size_px = float(np.linalg.norm(img.max(axis=0) - img.min(axis=0)))
    if not np.isfinite(rms) or rms > max_rms_fraction * size_px:
        return None
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    return PnPResult(
        keypoints_cam=pts, valid=np.ones(len(pts), dtype=bool), T_cam_model=T, rms_px=rms
    )
