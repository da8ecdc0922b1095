"""One captured RGB-D frame: timestamp, colour image, depth aligned to colour, intrinsics."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from unsnap.errors import UnsnapError
from unsnap.perception.intrinsics import CameraIntrinsics


class FrameError(UnsnapError, ValueError):
    """A frame's arrays do not match each other or its intrinsics."""


@dataclass(frozen=True)
class CameraFrame:
    """A colour image with an optional depth image aligned to it.

    Attributes:
        timestamp_s: capture time [s]. Live sources use the host's `time.monotonic()` clock at
            arrival, the simulated camera uses `MjData.time`, a recording keeps what it recorded;
            consumers compare timestamps of one source only.
        color: (h, w, 3) uint8, **RGB** channel order.
        depth_m: (h, w) float32 depth along the optical axis [m], aligned pixel for pixel to
            `color`; holes are 0 or NaN. None for a colour-only source.
        intrinsics: the colour stream's intrinsics (they also describe the aligned depth).
    """

    timestamp_s: float
    color: NDArray[np.uint8]
    depth_m: NDArray[np.float32] | None
    intrinsics: CameraIntrinsics

    def __post_init__(self) -> None:
        if not math.isfinite(float(self.timestamp_s)):
            raise FrameError(f"timestamp must be finite, got {self.timestamp_s!r}")
        c = self.color
        if not isinstance(c, np.ndarray) or c.dtype != np.uint8 or c.ndim != 3 or c.shape[2] != 3:
            desc = f"{c.dtype} {c.shape}" if isinstance(c, np.ndarray) else type(c).__name__
            raise FrameError(f"color must be an (h, w, 3) uint8 RGB array, got {desc}")
        h, w = c.shape[:2]
        if (w, h) != (self.intrinsics.width, self.intrinsics.height):
            raise FrameError(
                f"color is {w}x{h} px but the intrinsics are for "
                f"{self.intrinsics.width}x{self.intrinsics.height} px"
            )
        d = self.depth_m
        if d is not None:
            if not isinstance(d, np.ndarray) or d.shape != (h, w):
                shape = d.shape if isinstance(d, np.ndarray) else type(d).__name__
                raise FrameError(f"depth_m must be ({h}, {w}) aligned to color, got {shape}")
            if d.dtype != np.float32:
                object.__setattr__(self, "depth_m", d.astype(np.float32))

    @property
    def has_depth(self) -> bool:
        return self.depth_m is not None
