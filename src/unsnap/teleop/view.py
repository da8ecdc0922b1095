"""What the operator sees and what the operator sends: the only interface between a
(simulated or human) operator and the session."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from unsnap.geometry.se3 import F64
from unsnap.teleop.phases import Phase


@dataclass(frozen=True)
class Arrow:
    """A disassembly arrow as the session shows and follows it: from `start` (3,) [m] along
    unit `direction` (3,) for `length` [m]; a diagonal release is two arrows, the second
    starting at the first's tip. `vector` gives it the shape of the affordance's own arrow
    (`affordance.directions.Arrow`: start, vector), so every view draws both through one
    builder and one length rule (`viz.sources.direction_view`)."""

    start: F64
    direction: F64
    length: float

    @property
    def tip(self) -> F64:
        return self.start + self.length * self.direction

    @property
    def vector(self) -> F64:
        """(3,) direction times length [m]."""
        return self.direction * self.length


@dataclass(frozen=True)
class Candidate:
    """A grasp candidate as shown: the TCP pose T_world_tcp (4, 4) and its quality in [0, 1]."""

    T_world_tcp: F64
    quality: float
    width: float = 0.0  # [m] jaw opening at the contacts


@dataclass(frozen=True)
class OperatorView:
    """The screen: phase, the active arm, the grippers' poses, and (when the affordance is
    shown) the grasp candidates of the active arm's target part and the disassembly arrows."""

    t: float
    phase: Phase
    active_arm: str
    T_world_tcp: dict[str, F64]
    candidates: tuple[Candidate, ...] = ()
    arrows: tuple[Arrow, ...] = ()
    affordance_shown: bool = True
    part_released: bool = False
    # Without the affordance the operator sees only the parts: their poses and sizes.
    part_poses: dict[str, F64] = field(default_factory=dict)


@dataclass(frozen=True)
class HandCommand:
    """What the operator's hand says at time `t` [s]: the target pose of the active gripper's
    TCP (world frame), or None when the hand is lost/stale; and the grip (closed or not)."""

    t: float
    T_world_target: F64 | None
    grip_closed: bool = False
    arm: str = ""

    @property
    def valid(self) -> bool:
        return self.T_world_target is not None and bool(np.all(np.isfinite(self.T_world_target)))
