"""Dimensions of the Robotiq Hand-E parallel gripper as unsnap models it.

One source of truth for the simulated gripper, the grasp planner's collision shapes and the
viewer's ghosts. Frame: the gripper frame G has its origin at the flange (the gripper mount,
where the wrist F/T sensor sits), z along the approach direction (out of the flange), x
along the finger travel. The fingers close symmetrically toward the z axis. The TCP (grasp
centre) lies on z at `tcp_offset`. Outer sizes follow the public Hand-E drawings to a few
millimetres; masses are the datasheet's 1 kg plus coupling and sensor.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unsnap.geometry.se3 import F64, make_transform


@dataclass(frozen=True)
class HandEGeometry:
    stroke: float = 0.050  # [m] full opening between pads (25 mm per finger)
    mount_radius: float = 0.0375  # [m] coupling + F/T sensor cylinder
    mount_length: float = 0.030  # [m]
    body_half: tuple[float, float, float] = (0.045, 0.0325, 0.046)  # [m] half sizes of the housing
    finger_half: tuple[float, float, float] = (0.006, 0.011, 0.024)  # [m] x (thickness), y, z
    pad_depth: float = 0.030  # [m] length of the finger pad region, measured from the fingertip
    mount_mass: float = 0.30  # [kg]
    body_mass: float = 0.86  # [kg]
    finger_mass: float = 0.07  # [kg] each
    grip_force_range: tuple[float, float] = (20.0, 130.0)  # [N]
    max_speed: float = 0.150  # [m/s] opening speed (jaw width rate)

    @property
    def body_center_z(self) -> float:
        return self.mount_length + self.body_half[2]

    @property
    def finger_center_z(self) -> float:
        # fingers stick out of the housing by most of their length
        return self.mount_length + 2 * self.body_half[2] + self.finger_half[2] - 0.008

    @property
    def fingertip_z(self) -> float:
        return self.finger_center_z + self.finger_half[2]

    @property
    def tcp_offset(self) -> float:
        """[m] flange -> grasp centre along z: the middle of the pad region."""
        return self.fingertip_z - 0.5 * self.pad_depth

    @property
    def total_mass(self) -> float:
        return self.mount_mass + self.body_mass + 2 * self.finger_mass

    @property
    def center_of_mass(self) -> F64:
        """(3,) [m] centre of mass in the gripper frame (fingers at any opening: symmetric)."""
        z = (
            self.mount_mass * self.mount_length / 2
            + self.body_mass * self.body_center_z
            + 2 * self.finger_mass * self.finger_center_z
        ) / self.total_mass
        return np.array([0.0, 0.0, z])

    def T_flange_tcp(self) -> F64:
        return make_transform(p=(0.0, 0.0, self.tcp_offset))

    def collision_boxes(self, width: float) -> list[tuple[F64, F64]]:
        """Boxes (T_gripper_box, half sizes) of the housing, mount and both fingers at jaw
        opening `width` [m], in the gripper (flange) frame; the mount cylinder is boxed."""
        if not 0.0 <= width <= self.stroke + 1e-9:
            raise ValueError(f"width {width} m outside [0, {self.stroke}] m")
        r = self.mount_radius
        boxes = [
            (
                make_transform(p=(0, 0, self.mount_length / 2)),
                np.array([r, r, self.mount_length / 2]),
            ),
            (make_transform(p=(0, 0, self.body_center_z)), np.array(self.body_half)),
        ]
        fx = width / 2 + self.finger_half[0]
        for s in (-1.0, 1.0):
            boxes.append(
                (make_transform(p=(s * fx, 0, self.finger_center_z)), np.array(self.finger_half))
            )
        return boxes


HANDE = HandEGeometry()
