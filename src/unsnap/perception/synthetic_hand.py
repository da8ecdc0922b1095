"""A synthetic hand for tests, benchmarks and the simulated operator: 21 keypoints of a
plausible open hand at a chosen pose, and an RGB-D depth image of it with the defects real
sensors have (holes, NaN, flying pixels at silhouette edges, noise).

The model hand lies in its own frame with the wrist at the origin, the fingers along +x,
the palm facing -y (so seen by a camera looking along +y it shows its palm), and the thumb
toward -z for a right hand (thumb = fingers x palm normal), +z for a left one. It is
geometry only, not a rendering of skin.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.perception.hand_landmarks import HAND_CONNECTIONS, Handedness, HandLandmarks
from unsnap.perception.intrinsics import CameraIntrinsics

F64 = NDArray[np.float64]

# Keypoints of a left hand in the model frame [m] (adult, ~19 cm wrist to middle tip).
_LEFT_HAND_M = np.array(
    [
        [0.000, 0.0, 0.000],  # wrist
        [0.025, 0.0, 0.030],  # thumb cmc
        [0.050, 0.0, 0.050],  # thumb mcp
        [0.075, 0.0, 0.065],  # thumb ip
        [0.098, 0.0, 0.075],  # thumb tip
        [0.090, 0.0, 0.030],  # index mcp
        [0.130, 0.0, 0.035],
        [0.155, 0.0, 0.037],
        [0.177, 0.0, 0.039],  # index tip
        [0.095, 0.0, 0.008],  # middle mcp
        [0.140, 0.0, 0.008],
        [0.168, 0.0, 0.008],
        [0.192, 0.0, 0.008],
        [0.090, 0.0, -0.013],  # ring mcp
        [0.132, 0.0, -0.016],
        [0.158, 0.0, -0.018],
        [0.180, 0.0, -0.020],
        [0.080, 0.0, -0.032],  # pinky mcp
        [0.112, 0.0, -0.038],
        [0.132, 0.0, -0.041],
        [0.150, 0.0, -0.044],
    ]
)
_BONE_RADIUS_M = 0.009
_PALM = (0, 1, 2, 5, 9, 13, 17)


def palm_facing_pose(position: ArrayLike, *, yaw_rad: float = 0.0) -> F64:
    """T_cam_model (4, 4) putting the model hand at `position` [m] in the camera frame, palm
    towards the camera, fingers to the image's right, turned by `yaw_rad` about the optical
    axis."""
    c, s = np.cos(yaw_rad), np.sin(yaw_rad)
    Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = Rz @ np.column_stack([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
    T[:3, 3] = np.asarray(position, dtype=float)
    return T


def model_keypoints(handedness: Handedness = "right") -> F64:
    """(21, 3) keypoints of the model hand in its own frame [m]."""
    pts = _LEFT_HAND_M.copy()
    if handedness == "right":
        pts[:, 2] = -pts[:, 2]
    return pts


@dataclass(frozen=True)
class SyntheticHandView:
    """keypoints_cam: (21, 3) true keypoints in the camera frame [m]; uv: (21, 2) their
    pixels; depth_m: (h, w) float32 depth image; hand_mask: (h, w) bool, True on the hand."""

    keypoints_cam: F64
    uv: F64
    depth_m: NDArray[np.float32]
    hand_mask: NDArray[np.bool_]


def render_hand_depth(
    T_cam_model: ArrayLike,
    intrinsics: CameraIntrinsics,
    *,
    handedness: Handedness = "right",
    background_m: float = 1.2,
    noise_std_m: float = 0.0,
    hole_fraction: float = 0.0,
    nan_fraction: float = 0.0,
    flying_pixels: bool = False,
    rng: np.random.Generator | None = None,
) -> SyntheticHandView:
    """Depth image of the model hand posed at `T_cam_model` (4, 4) in front of a flat
    background `background_m` away.

    The hand's surface depth at each keypoint's pixel equals the keypoint's depth (bones are
    drawn as capsules and the palm as a polygon, with perspective-correct depth between
    joints).
    Defects: Gaussian noise (std [m]), random holes read as 0 and as NaN (fractions of all
    pixels, in small blobs), and flying pixels: a 2 px band outside the silhouette with depths
    spread between the hand's and the background's.
    """
    rng = rng or np.random.default_rng(0)
    T = np.asarray(T_cam_model, dtype=float)
    kp = model_keypoints(handedness) @ T[:3, :3].T + T[:3, 3]
    uv = intrinsics.project(kp)
    h, w = intrinsics.height, intrinsics.width
    depth = np.full((h, w), background_m, dtype=np.float32)
    mask = np.zeros((h, w), dtype=np.uint8)
    f = 0.5 * (intrinsics.fx + intrinsics.fy)
    hand_z = np.full((h, w), np.inf, dtype=np.float32)

    # Bones: capsules in the image whose depth varies along the bone (1/z is linear in the
    # image for a straight 3D segment), so the surface at each keypoint's pixel has exactly
    # the keypoint's depth.
    for i, j in HAND_CONNECTIONS:
        radius = max(1.5, _BONE_RADIUS_M * f / float(max(kp[i, 2], kp[j, 2])))
        lo = np.floor(np.minimum(uv[i], uv[j]) - radius).astype(int)
        hi = np.ceil(np.maximum(uv[i], uv[j]) + radius).astype(int)
        u0, v0 = max(lo[0], 0), max(lo[1], 0)
        u1, v1 = min(hi[0], w - 1), min(hi[1], h - 1)
        if u1 < u0 or v1 < v0:
            continue
        uu, vv = np.meshgrid(np.arange(u0, u1 + 1), np.arange(v0, v1 + 1))
        d = uv[j] - uv[i]
        t = ((uu - uv[i][0]) * d[0] + (vv - uv[i][1]) * d[1]) / max(float(d @ d), 1e-9)
        t = np.clip(t, 0.0, 1.0)
        dist2 = (uu - uv[i][0] - t * d[0]) ** 2 + (vv - uv[i][1] - t * d[1]) ** 2
        inv_z = (1.0 - t) / kp[i, 2] + t / kp[j, 2]
        z = (1.0 / inv_z).astype(np.float32)
        sel = dist2 <= radius * radius
        region = hand_z[v0 : v1 + 1, u0 : u1 + 1]
        region[sel] = np.minimum(region[sel], z[sel])

    # Palm: the polygon of the palm keypoints, on their plane (1/z is affine in the image).
    palm = kp[list(_PALM)]
    A = np.c_[uv[list(_PALM)], np.ones(len(_PALM))]
    coef, *_ = np.linalg.lstsq(A, 1.0 / palm[:, 2], rcond=None)
    layer = np.zeros((h, w), dtype=np.uint8)
    hull = cv2.convexHull(np.round(uv[list(_PALM)]).astype(np.int32))
    cv2.fillConvexPoly(layer, hull, (1,))
    vv, uu = np.nonzero(layer)
    zpalm = (1.0 / (coef[0] * uu + coef[1] * vv + coef[2])).astype(np.float32)
    hand_z[vv, uu] = np.minimum(hand_z[vv, uu], zpalm)
    on_hand = np.isfinite(hand_z)
    depth[on_hand] = hand_z[on_hand]
    mask[on_hand] = 1

    if flying_pixels:
        ring = cv2.dilate(mask, np.ones((5, 5), np.uint8)) > 0
        ring &= ~on_hand
        near = cv2.dilate(
            np.where(on_hand, hand_z, 0).astype(np.float32), np.ones((5, 5), np.uint8)
        )
        t = rng.uniform(0.0, 1.0, size=int(ring.sum())).astype(np.float32)
        depth[ring] = near[ring] + t * (background_m - near[ring])
    if noise_std_m > 0:
        depth += rng.normal(0.0, noise_std_m, depth.shape).astype(np.float32)
    for frac, value in ((hole_fraction, 0.0), (nan_fraction, np.nan)):
        if frac > 0:
            seeds = (rng.uniform(size=(h, w)) < frac / 9.0).astype(np.uint8)
            blobs = cv2.dilate(seeds, np.ones((3, 3), np.uint8)) > 0
            depth[blobs] = value
    return SyntheticHandView(keypoints_cam=kp, uv=uv, depth_m=depth, hand_mask=on_hand)


def synthetic_landmarks(
    view: SyntheticHandView,
    *,
    handedness: Handedness = "right",
    pixel_noise_px: float = 0.0,
    score: float = 0.95,
    T_cam_model: ArrayLike | None = None,
    rng: np.random.Generator | None = None,
) -> HandLandmarks:
    """Landmarks as MediaPipe would report them for `view` (pixels with optional noise; world
    landmarks = the model keypoints rotated into camera axes, centred on the palm)."""
    rng = rng or np.random.default_rng(0)
    uv = view.uv + (rng.normal(0.0, pixel_noise_px, view.uv.shape) if pixel_noise_px > 0 else 0.0)
    world = None
    if T_cam_model is not None:
        R = np.asarray(T_cam_model, dtype=float)[:3, :3]
        pts = model_keypoints(handedness) @ R.T
        world = pts - pts[9]  # MediaPipe centres its world landmarks near the middle-finger base
    z = view.keypoints_cam[:, 2]
    return HandLandmarks(
        uv=uv,
        rel_depth=(z - z[0]) / max(view.depth_m.shape[1], 1),
        world_m=world,
        handedness=handedness,
        score=score,
    )


def skin_mask(rgb: NDArray[np.uint8], *, min_saturation: int = 35) -> NDArray[np.bool_]:
    """(h, w) True on a hand photographed against a plain grey/white background: saturated
    pixels, closed, opened and hole-filled. Independent of any hand model."""
    s = cv2.cvtColor(rgb, cv2.COLOR_RGB2HSV)[..., 1]
    m0 = (s > min_saturation).astype(np.uint8)
    m1 = cv2.morphologyEx(
        m0, cv2.MORPH_CLOSE, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (21, 21))
    )
    m = cv2.morphologyEx(m1, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5)))
    pad = np.pad(1 - m, 1, constant_values=1).astype(np.uint8)
    flood = np.zeros((pad.shape[0] + 2, pad.shape[1] + 2), np.uint8)
    cv2.floodFill(pad, flood, (pad.shape[1] - 1, 0), (2,))
    return np.asarray((pad != 2)[1:-1, 1:-1])


def photo_depth(
    rgb: NDArray[np.uint8],
    *,
    hand_depth_m: float = 0.45,
    tilt_m_per_px: float = 1e-4,
    background_m: float = 1.0,
    noise_std_m: float = 0.002,
    hole_fraction: float = 0.015,
    nan_fraction: float = 0.02,
    rng: np.random.Generator | None = None,
) -> NDArray[np.float32]:
    """A synthetic depth map aligned to a photo of a hand (see `skin_mask`): the hand on a
    plane at `hand_depth_m` + `tilt_m_per_px` * (u - w/2), the background behind, flying
    pixels in a 2 px band around the hand, Gaussian noise, 3x3 holes (0) and NaN pixels."""
    rng = rng or np.random.default_rng(0)
    hand = skin_mask(rgb)
    h, w = hand.shape
    uu = np.arange(w)[None, :].repeat(h, axis=0)
    depth = np.where(hand, hand_depth_m + tilt_m_per_px * (uu - w / 2), background_m).astype(
        np.float32
    )
    edge = (cv2.dilate(hand.astype(np.uint8), np.ones((5, 5), np.uint8)) > 0) & ~hand
    depth[edge] = rng.uniform(hand_depth_m, background_m, size=int(edge.sum()))
    if noise_std_m > 0:
        depth += rng.normal(0, noise_std_m, depth.shape).astype(np.float32)
    if hole_fraction > 0:
        seeds = (rng.uniform(size=(h, w)) < hole_fraction).astype(np.uint8)
        depth[cv2.dilate(seeds, np.ones((3, 3), np.uint8)) > 0] = 0.0
    if nan_fraction > 0:
        depth[rng.uniform(size=(h, w)) < nan_fraction] = np.nan
    return depth


def zoom_out(rgb: NDArray[np.uint8], scale: float) -> NDArray[np.uint8]:
    """A photo as a camera 1/`scale` times farther away would see it: shrunk to the right
    edge, the rest filled by replicating the borders (the forearm continues to the left)."""
    h, w = rgb.shape[:2]
    small = cv2.resize(rgb, (int(w * scale), int(h * scale)), interpolation=cv2.INTER_AREA)
    top = (h - small.shape[0]) // 2
    out = cv2.copyMakeBorder(
        small, top, h - small.shape[0] - top, w - small.shape[1], 0, cv2.BORDER_REPLICATE
    )
    return np.asarray(out, dtype=np.uint8)
