"""The session's two `CellBackend`s (robots/cell.py): `SimBackend` wraps a `SimCell` (with
or without its ground truth); `HardwareBackend` wraps real (or fake) arms and grippers with a
wall-clock pacer.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import F64
from unsnap.robots.base import Gripper, Robot
from unsnap.robots.cell import ArmMount
from unsnap.robots.sim.sim import SimCell


class SimBackend:
    """A `SimCell` as the session's backend. With `ground_truth` (the default) the session
    sees the parts' true poses and the exact mount load; without it, only what the arms'
    and grippers' own sensors give, as on hardware (the parts stay at their start poses as
    far as the session knows)."""

    def __init__(self, cell: SimCell, control_period: float, *, ground_truth: bool = True):
        self.cell = cell
        self.steps_per_tick = max(1, round(control_period / cell.timestep))
        self.ground_truth = ground_truth
        self._nominal: dict[str, F64] = {}

    @property
    def arms(self) -> Mapping[str, Robot]:
        return self.cell.arms

    @property
    def grippers(self) -> Mapping[str, Gripper]:
        return self.cell.grippers

    @property
    def mounts(self) -> Sequence[ArmMount]:
        return self.cell.config.arms

    @property
    def control_period(self) -> float:
        return self.steps_per_tick * self.cell.timestep

    @property
    def t(self) -> float:
        return self.cell.t

    @property
    def tracks_parts(self) -> bool:
        return self.ground_truth

    def advance(self) -> None:
        self.cell.step(self.steps_per_tick)

    def part_pose(self, body: str) -> F64:
        if self.ground_truth:
            return self.cell.T_world_body(body)
        if body not in self._nominal:
            self._nominal[body] = self.cell.T_world_body(body)  # where it stood at the start
        return self._nominal[body].copy()

    def grasp_pose(self, arm: str, body: str) -> F64 | None:
        if not self.ground_truth:
            return None
        Tb, Ts = self.cell.T_world_body(body), self.cell.T_world_site(f"{arm}/tcp")
        Rb_t = Tb[:3, :3].T
        Ts[:3, :3] = Rb_t @ Ts[:3, :3]
        Ts[:3, 3] = Rb_t @ (Ts[:3, 3] - Tb[:3, 3])
        return Ts  # T_body_tcp

    def mount_load(self, arm: str) -> tuple[F64, F64] | None:
        if not self.ground_truth:
            return None
        a = self.cell.arms[arm]
        return a.exact_mount_wrench(), self.cell.R_world_site(a.ft_site)


@dataclass
class PacerStats:
    """How the wall clock kept up: ticks, ticks that started late by more than a period,
    and the largest lateness [s]."""

    ticks: int = 0
    overruns: int = 0
    worst_lateness: float = 0.0


class HardwareBackend:
    """Real (or fake) arms and grippers, paced by the wall clock.

    arms, grippers: name -> connected `Robot` / `Gripper`; mounts: their base poses;
    part_poses: body -> (4, 4) nominal pose of each part in the world (nothing tracks the
    parts); control_period [s]; clock/sleep: injectable for tests.
    `advance()` sleeps until the next period boundary; the first call starts the schedule
    (whatever ran before it, such as the session's set-up, is not a late tick). A tick that
    ends more than one period late restarts the schedule from now (no burst of catch-up
    ticks) and counts as an overrun.
    """

    def __init__(
        self,
        arms: Mapping[str, Robot],
        grippers: Mapping[str, Gripper],
        mounts: Sequence[ArmMount],
        part_poses: Mapping[str, F64],
        *,
        control_period: float = 0.002,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ):
        names = [m.name for m in mounts]
        for what, d in (("arms", arms), ("grippers", grippers)):
            if set(d) != set(names):
                raise ConfigError(
                    f"{what} {sorted(d)} do not match the mounts {sorted(names)}", field=what
                )
        if not (math.isfinite(control_period) and 0.0005 <= control_period <= 0.1):
            raise ConfigError(
                f"{control_period!r} s is outside [0.0005, 0.1] s", field="control_period"
            )
        self._arms = dict(arms)
        self._grippers = dict(grippers)
        self._mounts = tuple(mounts)
        self._poses = {k: np.array(v, dtype=float) for k, v in part_poses.items()}
        self._period = float(control_period)
        self._clock = clock
        self._sleep = sleep
        self._t0 = clock()
        self._next: float | None = None
        self.stats = PacerStats()

    @property
    def arms(self) -> Mapping[str, Robot]:
        return self._arms

    @property
    def grippers(self) -> Mapping[str, Gripper]:
        return self._grippers

    @property
    def mounts(self) -> Sequence[ArmMount]:
        return self._mounts

    @property
    def control_period(self) -> float:
        return self._period

    @property
    def t(self) -> float:
        return self._clock() - self._t0

    @property
    def tracks_parts(self) -> bool:
        return False

    def advance(self) -> None:
        now = self._clock()
        self.stats.ticks += 1
        if self._next is None:
            self._next = now + self._period
            return
        late = now - self._next
        if late > self._period:
            self.stats.overruns += 1
            self.stats.worst_lateness = max(self.stats.worst_lateness, late)
            self._next = now + self._period
            return
        if late < 0.0:
            self._sleep(-late)
        self._next += self._period

    def part_pose(self, body: str) -> F64:
        if body not in self._poses:
            raise ConfigError(
                f"no pose for part {body!r}; have {sorted(self._poses)}", field="part_poses"
            )
        return self._poses[body].copy()

    def grasp_pose(self, arm: str, body: str) -> F64 | None:
        return None

    def mount_load(self, arm: str) -> tuple[F64, F64] | None:
        return None
