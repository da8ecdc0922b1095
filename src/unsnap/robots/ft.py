"""Wrist force/torque processing that is the same on the simulator and on hardware:
subtract the tool's own weight (static load compensation) and a tare bias, so what remains
is the wrench the environment applies to the gripper, re-expressed in the world frame."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from unsnap.geometry.se3 import F64

GRAVITY = np.array([0.0, 0.0, -9.81])  # [m/s^2] world frame
_G = tuple(GRAVITY.tolist())


@dataclass
class ToolLoadCompensation:
    """Static compensation of a tool of `mass` [kg] with centre of mass `com` (3,) [m] in the
    sensor frame. Readings are "wrench the tool side applies to the flange" in the sensor
    frame (the `ArmState.wrench_mount` convention).

    `compensate(w, R_world_sensor)` returns the external wrench on the tool, in the sensor
    frame, about the sensor origin: the raw reading minus the tool's weight minus the bias.
    `tare(w, R_world_sensor)` stores the current residual as the bias (call it when nothing
    but the tool touches the gripper, after motion has settled).
    """

    mass: float
    com: F64
    bias: F64 = field(default_factory=lambda: np.zeros(6))

    def weight_wrench(self, R_world_sensor: ArrayLike) -> F64:
        """(6,) the tool's weight as a wrench on the flange, in the sensor frame."""
        # R^T (m g) and com x f on python floats (numpy's small-array calls cost more than
        # the arithmetic here, which runs every control tick)
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = (
            np.asarray(R_world_sensor, dtype=float).ravel().tolist()
        )
        m = float(self.mass)
        gx, gy, gz = m * _G[0], m * _G[1], m * _G[2]
        fx = r00 * gx + r10 * gy + r20 * gz
        fy = r01 * gx + r11 * gy + r21 * gz
        fz = r02 * gx + r12 * gy + r22 * gz
        cx, cy, cz = np.asarray(self.com, dtype=float).tolist()
        return np.array([fx, fy, fz, cy * fz - cz * fy, cz * fx - cx * fz, cx * fy - cy * fx])

    def compensate(self, wrench_mount: ArrayLike, R_world_sensor: ArrayLike) -> F64:
        return (
            np.asarray(wrench_mount, dtype=float) - self.weight_wrench(R_world_sensor) - self.bias
        )

    def tare(self, wrench_mount: ArrayLike, R_world_sensor: ArrayLike) -> None:
        w = np.asarray(wrench_mount, dtype=float) - self.weight_wrench(R_world_sensor)
        self.bias = w

    def external_wrench_world(self, wrench_mount: ArrayLike, R_world_sensor: ArrayLike) -> F64:
        """(6,) compensated wrench rotated into the world frame (about the sensor origin)."""
        R = np.asarray(R_world_sensor, dtype=float)
        fx, fy, fz, tx, ty, tz = self.compensate(wrench_mount, R).tolist()
        r00, r01, r02, r10, r11, r12, r20, r21, r22 = R.ravel().tolist()
        return np.array(
            [
                r00 * fx + r01 * fy + r02 * fz,
                r10 * fx + r11 * fy + r12 * fz,
                r20 * fx + r21 * fy + r22 * fz,
                r00 * tx + r01 * ty + r02 * tz,
                r10 * tx + r11 * ty + r12 * tz,
                r20 * tx + r21 * ty + r22 * tz,
            ]
        )
