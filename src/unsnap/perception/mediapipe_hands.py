"""MediaPipe Hands 0.10.21 (`mediapipe.solutions.hands`, models bundled in the wheel, no
downloads) in video mode, returning `HandLandmarks` with corrected handedness.

`mediapipe` is imported when a detector is created (it takes about a second), not when this
module is imported. MediaPipe Hands leaves each landmark's visibility and presence at 0, so
"visible" downstream means inside the image with valid depth.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from unsnap.perception.closing import ClosesOnExit
from unsnap.perception.config import LandmarkConfig
from unsnap.perception.hand_landmarks import NUM_LANDMARKS, HandLandmarks, true_handedness


class MediaPipeHandDetector(ClosesOnExit):
    """Hand landmarks of successive video frames.

    Args:
        config: model and confidence settings.
        mirrored: True if images are mirror views; landmarks are returned in the un-mirrored
            image's coordinates and handedness is the operator's real hand either way.
    """

    def __init__(self, config: LandmarkConfig | None = None, *, mirrored: bool = False) -> None:
        self.config = config or LandmarkConfig()
        self.mirrored = mirrored
        from mediapipe.python.solutions import hands as mp_hands

        c = self.config
        self._hands: Any = mp_hands.Hands(
            static_image_mode=False,
            max_num_hands=c.max_num_hands,
            model_complexity=c.model_complexity,
            min_detection_confidence=c.min_detection_confidence,
            min_tracking_confidence=c.min_tracking_confidence,
        )

    def detect(self, rgb: NDArray[np.uint8]) -> list[HandLandmarks]:
        """(h, w, 3) uint8 RGB image -> the hands found (possibly none), best score first."""
        if self._hands is None:
            raise RuntimeError("detector is closed")
        img = rgb if rgb.flags.c_contiguous else np.ascontiguousarray(rgb)
        result = self._hands.process(img)
        if not result.multi_hand_landmarks:
            return []
        h, w = img.shape[:2]
        worlds = result.multi_hand_world_landmarks or [None] * len(result.multi_hand_landmarks)
        hands = []
        for lms, world, cls in zip(
            result.multi_hand_landmarks, worlds, result.multi_handedness, strict=False
        ):
            raw = np.array([(p.x, p.y, p.z) for p in lms.landmark], dtype=float)
            if raw.shape != (NUM_LANDMARKS, 3):
                continue
            # Normalised coordinates have 0 at the image's left/top edge; pixel centres are at +0.5.
            uv = np.empty((NUM_LANDMARKS, 2))
            uv[:, 0] = raw[:, 0] * w - 0.5
            uv[:, 1] = raw[:, 1] * h - 0.5
            world_m = None
            if world is not None:
                world_m = np.array([(p.x, p.y, p.z) for p in world.landmark], dtype=float)
            if self.mirrored:
                uv[:, 0] = (w - 1) - uv[:, 0]
                if world_m is not None:
                    world_m[:, 0] = -world_m[:, 0]
            top = cls.classification[0]
            hands.append(
                HandLandmarks(
                    uv=uv,
                    rel_depth=raw[:, 2],
                    world_m=world_m,
                    handedness=true_handedness(top.label, mirrored=self.mirrored),
                    score=float(top.score),
                )
            )
        hands.sort(key=lambda hl: -hl.score)
        return hands

    def close(self) -> None:
        """Release MediaPipe's graph. Safe to call twice."""
        if self._hands is not None:
            self._hands.close()
            self._hands = None
