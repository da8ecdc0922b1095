"""Teleoperation mapping: a clutch that turns hand motion into gripper motion.

When the clutch engages, the current hand pose and the current gripper pose are paired;
afterwards the gripper target moves by the hand's displacement (world frame) and turns by
the hand's rotation, so re-engaging never makes the robot jump.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from unsnap.geometry.se3 import F64


class Clutch:
    def __init__(self, scale: float = 1.0):
        if not np.isfinite(scale) or scale <= 0:
            raise ValueError(f"scale must be > 0, got {scale}")
        self.scale = scale
        self._T_hand0: F64 | None = None
        self._T_robot0: F64 | None = None

    @property
    def engaged(self) -> bool:
        return self._T_hand0 is not None

    def engage(self, T_world_hand: ArrayLike, T_world_robot: ArrayLike) -> None:
        self._T_hand0 = np.asarray(T_world_hand, dtype=float).copy()
        self._T_robot0 = np.asarray(T_world_robot, dtype=float).copy()

    def release(self) -> None:
        self._T_hand0 = self._T_robot0 = None

    def map(self, T_world_hand: ArrayLike) -> F64:
        """(4, 4) gripper target for the hand pose; identity mapping when not engaged."""
        T = np.asarray(T_world_hand, dtype=float)
        if self._T_hand0 is None or self._T_robot0 is None:
            return T.copy()
        out = np.eye(4)
        out[:3, 3] = self._T_robot0[:3, 3] + self.scale * (T[:3, 3] - self._T_hand0[:3, 3])
        out[:3, :3] = T[:3, :3] @ self._T_hand0[:3, :3].T @ self._T_robot0[:3, :3]
        return out
