"""The 21 hand landmarks (MediaPipe's topology) of one detected hand, as plain arrays, and
the handedness rule for mirrored and non-mirrored images."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

Handedness = Literal["left", "right"]

NUM_LANDMARKS = 21
WRIST = 0
THUMB_CMC, THUMB_MCP, THUMB_IP, THUMB_TIP = 1, 2, 3, 4
INDEX_MCP, INDEX_PIP, INDEX_DIP, INDEX_TIP = 5, 6, 7, 8
MIDDLE_MCP, MIDDLE_PIP, MIDDLE_DIP, MIDDLE_TIP = 9, 10, 11, 12
RING_MCP, RING_PIP, RING_DIP, RING_TIP = 13, 14, 15, 16
PINKY_MCP, PINKY_PIP, PINKY_DIP, PINKY_TIP = 17, 18, 19, 20

PALM = (WRIST, THUMB_CMC, INDEX_MCP, MIDDLE_MCP, RING_MCP, PINKY_MCP)
"""Landmarks of the (nearly rigid) palm."""

HAND_CONNECTIONS: tuple[tuple[int, int], ...] = (
    (0, 1),
    (1, 2),
    (2, 3),
    (3, 4),
    (0, 5),
    (5, 6),
    (6, 7),
    (7, 8),
    (5, 9),
    (9, 10),
    (10, 11),
    (11, 12),
    (9, 13),
    (13, 14),
    (14, 15),
    (15, 16),
    (13, 17),
    (0, 17),
    (17, 18),
    (18, 19),
    (19, 20),
)
"""Bones between landmarks, for drawing."""


def true_handedness(model_label: str, *, mirrored: bool) -> Handedness:
    """The operator's actual hand from MediaPipe's label.

    MediaPipe labels hands as if the image were mirrored (a selfie view). A robot-cell RGB-D
    camera delivers non-mirrored images, where the label must be swapped.

    Args:
        model_label: MediaPipe's "Left" or "Right" (any case).
        mirrored: True if the image is a mirror view of the scene.
    """
    label = model_label.strip().lower()
    if label not in ("left", "right"):
        raise ValueError(f"handedness label must be Left or Right, got {model_label!r}")
    if mirrored:
        return "left" if label == "left" else "right"
    return "right" if label == "left" else "left"


@dataclass(frozen=True)
class HandLandmarks:
    """One hand in one image, in the *un-mirrored* image's pixel coordinates.

    Attributes:
        uv: (21, 2) pixel coordinates [px] (may lie outside the image).
        rel_depth: (21,) MediaPipe's relative depth (wrist = 0, smaller = nearer), in units
            of roughly the image width; only ordinal, not metric.
        world_m: (21, 3) MediaPipe's metric 3D landmarks [m], origin near the hand's centre,
            in camera-aligned axes (x right, y down, z away); the scale assumes an average
            hand. None when unavailable.
        handedness: the operator's hand, corrected for mirroring.
        score: MediaPipe's handedness confidence in [0, 1].
    """

    uv: NDArray[np.float64]
    rel_depth: NDArray[np.float64]
    world_m: NDArray[np.float64] | None
    handedness: Handedness
    score: float

    @property
    def wrist_uv(self) -> NDArray[np.float64]:
        return self.uv[WRIST]
