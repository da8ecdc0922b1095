"""Per-dimension statistics of exported arrays (over every sample of every exported demo) and
the min-max scaling to [-1, 1] they give: `scaled = (raw - offset) / scale`, undone by
`raw = scaled * scale + offset`, with offset the middle of [min, max] and scale half its
width. A dimension whose range is under `MIN_RANGE` (robomimic's own threshold) is only
centred (scale 1), so a constant dimension becomes 0 instead of a division by ~0."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

MIN_RANGE = 1e-4


@dataclass(frozen=True)
class Stats:
    """mean, std, min, max: (D,) over `count` samples."""

    mean: np.ndarray
    std: np.ndarray
    min: np.ndarray
    max: np.ndarray
    count: int

    @classmethod
    def of(cls, arrays: list[np.ndarray]) -> Stats:
        """Statistics of the rows of `arrays` (each (n_i, D)) together."""
        rows = np.concatenate([np.asarray(a, dtype=np.float64).reshape(len(a), -1) for a in arrays])
        if len(rows) == 0:
            z = np.zeros(rows.shape[1])
            return cls(z, z, z, z, 0)
        return cls(rows.mean(0), rows.std(0), rows.min(0), rows.max(0), len(rows))

    def scale_offset(self) -> tuple[np.ndarray, np.ndarray]:
        """(scale, offset), each (D,), of the min-max scaling to [-1, 1]."""
        half = (self.max - self.min) / 2
        scale = np.where(self.max - self.min >= MIN_RANGE, half, 1.0)
        return scale, (self.max + self.min) / 2

    def normalize(self, a: np.ndarray) -> np.ndarray:
        """`a` scaled to [-1, 1], clipped there: a dimension with a narrow range far from 0
        (a rotation entry near 1) can otherwise round to 1 + 1e-13."""
        scale, offset = self.scale_offset()
        return np.clip((np.asarray(a, dtype=np.float64) - offset) / scale, -1.0, 1.0)

    def as_dict(self) -> dict[str, Any]:
        return {
            "count": self.count,
            "mean": self.mean.tolist(),
            "std": self.std.tolist(),
            "min": self.min.tolist(),
            "max": self.max.tolist(),
        }
