"""Phases of a fix-and-disassemble session, failure reasons, and the transition log."""

from __future__ import annotations

import enum
from dataclasses import dataclass, field


class Phase(enum.Enum):
    FIXATION_APPROACH = "fixation approach"
    FIXATION_GRASP = "fixation grasp"
    FIXATION_LOCKED = "fixation locked"
    DISASSEMBLY_APPROACH = "disassembly approach"
    DISASSEMBLY_GRASP = "disassembly grasp"
    PULL = "pull"
    RELEASED = "part released"
    DONE = "done"
    FAILED = "failed"

    @property
    def terminal(self) -> bool:
        return self in (Phase.DONE, Phase.FAILED)


class Failure(enum.Enum):
    """Why a session failed; the first three are the paper's failure modes."""

    SLIPPED = "object slipped from a gripper"
    MOUNT_OVERLOAD = "gripper mount overloaded (broken)"
    RANGE_OF_MOTION = "arm range of motion exceeded"
    SNAPFIT_DAMAGED = "snap-fit damaged"
    TIMEOUT = "timeout"
    ESTOP = "operator e-stop"
    OPERATOR_LOST = "operator stream lost"
    HARDWARE_FAULT = "hardware fault"  # a device stale, disconnected or reporting a fault


@dataclass(frozen=True)
class Transition:
    t: float  # [s] session time
    src: Phase
    dst: Phase
    note: str = ""


@dataclass
class PhaseLog:
    """The current phase and every transition with its time."""

    phase: Phase = Phase.FIXATION_APPROACH
    failure: Failure | None = None
    transitions: list[Transition] = field(default_factory=list)

    def go(self, t: float, dst: Phase, note: str = "") -> None:
        if dst is self.phase or self.phase.terminal:
            return
        self.transitions.append(Transition(t, self.phase, dst, note))
        self.phase = dst

    def fail(self, t: float, reason: Failure, note: str = "") -> None:
        if self.phase.terminal:
            return
        self.failure = reason
        self.go(t, Phase.FAILED, note or reason.value)

    def time_of(self, phase: Phase) -> float | None:
        for tr in self.transitions:
            if tr.dst is phase:
                return tr.t
        return None
