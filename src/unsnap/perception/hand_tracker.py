"""The hand-tracking pipeline: camera frame -> landmarks -> 3D keypoints -> hand frame ->
outlier gate -> One Euro filter -> `HandPose`, per hand, with "no pose" whenever the hand
is missing, its depth is unusable, its frame is degenerate or it is stale.

A consumer holds still while it gets no pose, and re-anchors when `HandPose.track_id`
changes: the tracker never bridges a loss by sliding or jumping to the new position.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from unsnap.geometry.se3 import matrix_to_quat, quat_to_matrix
from unsnap.perception.closing import ClosesOnExit
from unsnap.perception.config import HandTrackerConfig
from unsnap.perception.depth_sampling import lift_keypoints
from unsnap.perception.frame import CameraFrame
from unsnap.perception.grip import GripEstimator
from unsnap.perception.hand_frame import DegenerateHandFrameError, hand_frame
from unsnap.perception.hand_landmarks import (
    INDEX_MCP,
    INDEX_TIP,
    MIDDLE_MCP,
    NUM_LANDMARKS,
    PINKY_MCP,
    THUMB_TIP,
    WRIST,
    Handedness,
    HandLandmarks,
)
from unsnap.perception.hand_pose import HandPose, PoseSource
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.one_euro import OneEuroFilter, OneEuroQuaternionFilter
from unsnap.perception.pnp import pnp_keypoints

F64 = NDArray[np.float64]

Status = Literal[
    "ok",
    "no_hand",
    "wrong_hand",
    "no_depth",
    "too_few_keypoints",
    "frame_keypoints_missing",
    "implausible_scale",
    "degenerate",
    "outlier",
    "pnp_failed",
]

STATUS_TEXT: dict[Status, str] = {
    "ok": "hand pose",
    "no_hand": "no hand in view",
    "wrong_hand": "only the other hand in view",
    "no_depth": "no depth at the hand (zero, NaN or out of the sensor's range)",
    "too_few_keypoints": "too few keypoints with depth",
    "frame_keypoints_missing": "no depth at the wrist, index or thumb base",
    "implausible_scale": "implausible hand size (the depth is not the hand's)",
    "degenerate": "degenerate hand frame (keypoints in a line)",
    "outlier": "moved implausibly fast (outlier)",
    "pnp_failed": "no pose from the colour image (PnP failed)",
}
"""What each status means, in words, for reports."""

PALM_BONES = ((WRIST, INDEX_MCP), (WRIST, MIDDLE_MCP), (WRIST, PINKY_MCP), (INDEX_MCP, PINKY_MCP))
"""Nearly rigid palm distances used to check the hand's measured size."""

AVERAGE_PALM_BONES_M = np.array([0.087, 0.088, 0.075, 0.045])
"""MediaPipe's average-hand lengths of `PALM_BONES` [m] (from its world landmarks on the
opencv-doc hand photos), used when a detection carries no world landmarks."""


def palm_scale(points: F64, valid: NDArray[np.bool_], reference: F64 | None) -> float:
    """Median ratio of measured palm-bone lengths to the reference hand's (NaN if none)."""
    # Plain floats: four distances cost less than numpy's call overhead here.
    P = points.tolist()
    Q = reference.tolist() if reference is not None else None
    ok = valid.tolist()
    ratios = []
    for k, (i, j) in enumerate(PALM_BONES):
        if ok[i] and ok[j]:
            ref = math.dist(Q[i], Q[j]) if Q is not None else float(AVERAGE_PALM_BONES_M[k])
            if ref > 1e-4:
                ratios.append(math.dist(P[i], P[j]) / ref)
    if not ratios:
        return float("nan")
    ratios.sort()
    m = len(ratios)
    return 0.5 * (ratios[(m - 1) // 2] + ratios[m // 2])


class LandmarkDetector(Protocol):
    """What the tracker needs from a landmark model (MediaPipe, or a fake in tests)."""

    def detect(self, rgb: NDArray[np.uint8]) -> list[HandLandmarks]: ...

    def close(self) -> None: ...


@dataclass(frozen=True)
class HandObservation:
    """One detected hand this frame: its landmarks, and its pose or why there is none."""

    landmarks: HandLandmarks
    pose: HandPose | None
    status: Status


@dataclass(frozen=True)
class TrackResult:
    """Output of `HandTracker.process` for one frame.

    pose: the selected hand's pose (config.hand), or None ("no pose": hold still).
    status: why `pose` is None, or ``ok``.
    hands: every detected hand with its own pose/status (for display).
    timings_s: seconds spent in ``landmarks`` (the model) and ``pose`` (everything else).
    """

    timestamp_s: float
    pose: HandPose | None
    status: Status
    hands: tuple[HandObservation, ...] = ()
    timings_s: dict[str, float] = field(default_factory=dict)


class _Track:
    """Per-hand state: filters, grip hysteresis, outlier gate."""

    def __init__(self, config: HandTrackerConfig) -> None:
        self.pos_filter = OneEuroFilter(config.filter.position)
        self.rot_filter = OneEuroQuaternionFilter(config.filter.orientation)
        self.grip = GripEstimator(config.grip)
        self.track_id = 0
        self.last_raw_p: F64 | None = None
        self.last_uv: F64 | None = None
        self.last_t = -math.inf
        self.rejected = 0

    def restart(self, track_id: int) -> None:
        self.pos_filter.reset()
        self.rot_filter.reset()
        self.grip.reset()
        self.track_id = track_id
        self.rejected = 0
        self.last_raw_p = None


class HandTracker(ClosesOnExit):
    """Track the operator's hand(s) in successive frames of one camera.

    Args:
        config: all settings (defaults are the tuned values).
        detector: landmark model; by default MediaPipe Hands built from `config`.
    """

    def __init__(
        self, config: HandTrackerConfig | None = None, *, detector: LandmarkDetector | None = None
    ) -> None:
        self.config = config or HandTrackerConfig()
        if detector is None:
            from unsnap.perception.mediapipe_hands import MediaPipeHandDetector

            detector = MediaPipeHandDetector(self.config.landmarks, mirrored=self.config.mirrored)
        self.detector = detector
        self._tracks: dict[Handedness, _Track] = {}
        self._selected: Handedness | None = None
        self._track_ids = 0
        self._current: HandPose | None = None
        self._thumb_base = int(self.config.thumb_base)

    # ------------------------------------------------------------------ public

    def process(
        self, frame: CameraFrame, landmarks: list[HandLandmarks] | None = None
    ) -> TrackResult:
        """Track one frame. `landmarks` skips the model (replays, tests)."""
        t0 = time.perf_counter()
        hands = self.detector.detect(frame.color) if landmarks is None else landmarks
        t1 = time.perf_counter()
        hands = self._fix_label_flip(hands, frame.timestamp_s, frame.intrinsics.width)
        observations: list[HandObservation] = []
        seen: set[Handedness] = set()
        for hl in hands:
            if hl.handedness in seen:
                continue  # two hands with one label: keep the better-scored (listed first)
            seen.add(hl.handedness)
            pose, status = self._track_hand(frame, hl)
            observations.append(HandObservation(hl, pose, status))
        pose, status = self._select(observations)
        self._current = pose
        t2 = time.perf_counter()
        return TrackResult(
            timestamp_s=frame.timestamp_s,
            pose=pose,
            status=status,
            hands=tuple(observations),
            timings_s={"landmarks": t1 - t0, "pose": t2 - t1},
        )

    def latest(self, now_s: float) -> HandPose | None:
        """The pose of the last processed frame if it had one and it is not older than
        `stale_after_s` at `now_s`, else None (hold still). For a control loop faster than
        the camera; `now_s` is on the camera source's clock (see `CameraFrame.timestamp_s`)."""
        pose = self._current
        if pose is None or pose.age_s(now_s) > self.config.stale_after_s:
            return None
        return pose

    def reset(self) -> None:
        """Forget all tracks (filters restart; track ids keep increasing)."""
        for tr in self._tracks.values():
            tr.restart(self._new_track_id())
            tr.last_t = -math.inf
        self._selected = None
        self._current = None

    def close(self) -> None:
        self.detector.close()

    def _new_track_id(self) -> int:
        # Unique across both hands, so switching hands also reads as a new track.
        self._track_ids += 1
        return self._track_ids

    # ------------------------------------------------------------------ steps

    def _fix_label_flip(
        self, hands: list[HandLandmarks], t: float, width: int
    ) -> list[HandLandmarks]:
        """MediaPipe's handedness flips for single frames, mostly near the image edges. A lone
        hand whose label has no recent track, found where the other label's recent track
        was, keeps that track's label."""
        if len(hands) != 1:
            return hands
        hl = hands[0]
        other_label: Handedness = "left" if hl.handedness == "right" else "right"
        other = self._tracks.get(other_label)
        own = self._tracks.get(hl.handedness)
        stale = self.config.stale_after_s
        if other is None or other.last_uv is None or t - other.last_t > stale:
            return hands
        if own is not None and t - own.last_t <= stale:
            return hands
        if (
            float(np.linalg.norm(hl.wrist_uv - other.last_uv))
            <= self.config.label_flip_gate * width
        ):
            return [replace(hl, handedness=other_label)]
        return hands

    def _keypoints(
        self, frame: CameraFrame, hl: HandLandmarks
    ) -> tuple[F64, NDArray[np.bool_], PoseSource] | None:
        mode = self.config.mode
        depth, intrinsics = self._unmirrored(frame)
        if mode == "rgbd" or (mode == "auto" and depth is not None):
            if depth is None:
                return np.full((NUM_LANDMARKS, 3), np.nan), np.zeros(NUM_LANDMARKS, bool), "rgbd"
            pts, valid = lift_keypoints(hl.uv, depth, intrinsics, self.config.depth)
            return pts, valid, "rgbd"
        res = pnp_keypoints(hl, intrinsics)
        if res is None:
            return None
        return res.keypoints_cam, res.valid, "rgb_pnp"

    def _unmirrored(
        self, frame: CameraFrame
    ) -> tuple[NDArray[np.float32] | None, CameraIntrinsics]:
        """Depth image and intrinsics of the physical (un-mirrored) camera. For a mirrored
        camera, `frame.intrinsics` describe the mirrored images as delivered; landmarks
        arrive already un-mirrored from the detector."""
        if not self.config.mirrored:
            return frame.depth_m, frame.intrinsics
        K = frame.intrinsics
        coeffs = list(K.coeffs)
        if len(coeffs) >= 4:
            coeffs[3] = -coeffs[3]  # x -> -x flips the sign of the tangential p2 term
        intr = replace(K, cx=(K.width - 1) - K.cx, coeffs=tuple(coeffs))
        depth = None if frame.depth_m is None else frame.depth_m[:, ::-1]
        return depth, intr

    def _track_hand(self, frame: CameraFrame, hl: HandLandmarks) -> tuple[HandPose | None, Status]:
        cfg = self.config
        track = self._tracks.get(hl.handedness)
        if track is None:
            track = self._tracks[hl.handedness] = _Track(cfg)
        t = frame.timestamp_s
        lifted = self._keypoints(frame, hl)
        if lifted is None:
            return self._no_pose(track, "pnp_failed")
        pts, valid, source = lifted
        n_valid = int(valid.sum())
        if source == "rgbd" and n_valid == 0:
            return self._no_pose(track, "no_depth")
        if n_valid < cfg.min_keypoints:
            return self._no_pose(track, "too_few_keypoints")
        if not (valid[WRIST] and valid[INDEX_MCP] and valid[self._thumb_base]):
            return self._no_pose(track, "frame_keypoints_missing")
        if source == "rgbd":
            scale = palm_scale(pts, valid, hl.world_m)
            lo, hi = cfg.hand_scale_range
            if not lo <= scale <= hi:
                return self._no_pose(track, "implausible_scale")
        try:
            T_raw = hand_frame(pts[WRIST], pts[INDEX_MCP], pts[self._thumb_base])
        except DegenerateHandFrameError:
            return self._no_pose(track, "degenerate")

        # A gap longer than the staleness limit is a new track: the consumer re-anchors.
        if t - track.last_t > cfg.stale_after_s:
            track.restart(self._new_track_id())
        p_raw = T_raw[:3, 3]
        dt = t - track.last_t
        if track.last_raw_p is not None and dt > 0:
            speed = float(np.linalg.norm(p_raw - track.last_raw_p)) / dt
            if speed > cfg.max_speed_m_s:
                track.rejected += 1
                if track.rejected < cfg.reacquire_after_frames:
                    return self._no_pose(track, "outlier")
                track.restart(self._new_track_id())
        track.rejected = 0
        track.last_raw_p = p_raw.copy()
        track.last_uv = hl.wrist_uv.copy()
        track.last_t = t

        if cfg.filter.enabled:
            p = track.pos_filter(t, p_raw)
            q = track.rot_filter(t, matrix_to_quat(T_raw[:3, :3]))
            T = np.eye(4)
            T[:3, :3] = quat_to_matrix(q)
            T[:3, 3] = p
        else:
            T = T_raw

        dist = None
        if valid[THUMB_TIP] and valid[INDEX_TIP]:
            dist = float(np.linalg.norm(pts[THUMB_TIP] - pts[INDEX_TIP]))
        grip = track.grip.update(dist)
        pose = HandPose(
            timestamp_s=t,
            T_cam_hand=T,
            T_cam_hand_raw=T_raw,
            keypoints_cam=pts,
            valid=valid,
            handedness=hl.handedness,
            grip=grip.value,
            grip_closed=grip.closed,
            confidence=float(np.clip(hl.score, 0.0, 1.0)) * n_valid / NUM_LANDMARKS,
            track_id=track.track_id,
            source=source,
        )
        return pose, "ok"

    @staticmethod
    def _no_pose(track: _Track, status: Status) -> tuple[HandPose | None, Status]:
        return None, status

    def _select(self, observations: list[HandObservation]) -> tuple[HandPose | None, Status]:
        want = self.config.hand
        if not observations:
            return None, "no_hand"
        if want != "any":
            for ob in observations:
                if ob.landmarks.handedness == want:
                    self._selected = want
                    return ob.pose, ob.status
            return None, "wrong_hand"
        # "any": stay with the hand already followed while it is seen, so two hands never
        # make the pose jump from one to the other.
        if self._selected is not None:
            for ob in observations:
                if ob.landmarks.handedness == self._selected:
                    return ob.pose, ob.status
        best = observations[0]
        self._selected = best.landmarks.handedness
        return best.pose, best.status
