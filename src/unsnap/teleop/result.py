"""The outcome of a session and its numbers, as the experiments and the CLI read them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from unsnap.geometry.se3 import F64
from unsnap.teleop.phases import Failure, PhaseLog


@dataclass
class SessionResult:
    """The outcome and the numbers of one session."""

    method: str
    seed: int | None
    success: bool
    failure: Failure | None
    phase_log: PhaseLog
    duration: float  # [s] session time at the end
    disassembly_time: float  # [s] from start to part released (nan if never)
    peak_mount_force: dict[str, float]  # [N] per arm, physical load on the mount
    peak_mount_torque: dict[str, float]  # [N m]
    peak_hook_force: float  # [N] largest single snap-fit force (nan without hook truth)
    deviation_t: F64  # (k,) [s]
    deviation: F64  # (k,) ||p - p0|| + 2 acos|q.q0| of the fixation part [m + rad]
    wall_time: float  # [s]
    peak_force_by_phase: dict[str, float] = field(default_factory=dict)  # "arm/phase" -> [N]
    # [N] largest total snap-fit force on the part taken off (nan without hook truth)
    peak_release_force: float = float("nan")
    episode: Path | None = None
    notes: list[str] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        return {
            "method": self.method,
            "seed": self.seed,
            "success": self.success,
            "failure": None if self.failure is None else self.failure.name.lower(),
            "failure_reason": None if self.failure is None else self.failure.value,
            "duration_s": self.duration,
            "disassembly_time_s": self.disassembly_time,
            "peak_mount_force_N": self.peak_mount_force,
            "peak_mount_torque_Nm": self.peak_mount_torque,
            "peak_hook_force_N": self.peak_hook_force,
            "peak_release_force_N": self.peak_release_force,
            "peak_force_by_phase_N": self.peak_force_by_phase,
            "max_deviation": float(self.deviation.max()) if self.deviation.size else 0.0,
            "final_deviation": float(self.deviation[-1]) if self.deviation.size else 0.0,
            "transitions": [
                {"t": tr.t, "from": tr.src.value, "to": tr.dst.value, "note": tr.note}
                for tr in self.phase_log.transitions
            ],
        }
