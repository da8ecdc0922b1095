"""The cell contract: where each arm stands (`ArmMount`) and what a session runs on
(`CellBackend`): the cell's arms and grippers behind the Robot/Gripper contract, its clock,
and whatever it can know about the parts.

`Session` talks only to a `CellBackend`:

- `arms`, `grippers`: name -> `Robot` / `Gripper` (robots/base.py), connected;
- `mounts`: where each arm's base stands (name, position, yaw), for the kinematics;
- `control_period` [s] and `t` [s]: one session tick, and the backend's clock;
- `advance()`: let one control period pass (the simulation steps its physics; hardware
  waits for the next period of the wall clock);
- `part_pose(body)`: (4, 4) the part's pose in the world: measured where something
  tracks it (`tracks_parts`), else its nominal pose (where the cell file and the assembly
  say it stands);
- `grasp_pose(arm, body)`: (4, 4) the TCP in the part's frame where that is measured
  (slip), else None;
- `mount_load(arm)`: the exact wrench at the gripper mount where the backend has one (the
  simulator's constraint force): ((6,) [N, N m] in the F/T sensor frame, untared, like
  `ArmState.wrench_mount`; (3, 3) R_world_sensor), else None: the monitors then use the
  wrist sensor's own reading, which is what hardware measures.

The session's backends (`SimBackend`, `HardwareBackend`) are in teleop/backend.py.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

from unsnap.geometry.se3 import F64
from unsnap.models.iiwa import home_configuration
from unsnap.robots.base import Gripper, Robot


@dataclass(frozen=True)
class ArmMount:
    """Where an arm stands: base position on the table [m], yaw about z [rad], home pose."""

    name: str
    base_pos: tuple[float, float, float]
    base_yaw: float = math.pi / 2
    q_home: tuple[float, ...] = tuple(home_configuration())

    @property
    def prefix(self) -> str:
        return f"{self.name}/"


class CellBackend(Protocol):
    @property
    def arms(self) -> Mapping[str, Robot]: ...

    @property
    def grippers(self) -> Mapping[str, Gripper]: ...

    @property
    def mounts(self) -> Sequence[ArmMount]: ...

    @property
    def control_period(self) -> float: ...

    @property
    def t(self) -> float: ...

    @property
    def tracks_parts(self) -> bool: ...

    def advance(self) -> None: ...

    def part_pose(self, body: str) -> F64: ...

    def grasp_pose(self, arm: str, body: str) -> F64 | None: ...

    def mount_load(self, arm: str) -> tuple[F64, F64] | None: ...
