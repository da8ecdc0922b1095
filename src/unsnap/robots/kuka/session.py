"""FRI session states and client command modes as our own enums (same values as KUKA's
`ESessionState` / `EClientCommandMode`), so nothing outside the binding glue needs pyFRI."""

from __future__ import annotations

import enum
from typing import Any


class SessionState(enum.IntEnum):
    IDLE = 0
    MONITORING_WAIT = 1
    MONITORING_READY = 2
    COMMANDING_WAIT = 3
    COMMANDING_ACTIVE = 4

    @classmethod
    def of(cls, value: Any) -> SessionState:
        """From an FRI binding's enum value (pybind11 enums convert with int())."""
        return cls(int(value))

    @property
    def commanding(self) -> bool:
        return self in (SessionState.COMMANDING_WAIT, SessionState.COMMANDING_ACTIVE)


class ConnectionQuality(enum.IntEnum):
    POOR = 0
    FAIR = 1
    GOOD = 2
    EXCELLENT = 3


# EClientCommandMode: NO_COMMAND_MODE 0, POSITION (FRI 1.x) / JOINT_POSITION (2.x) 1,
# WRENCH 2, TORQUE 3; we only ever command joint positions.
JOINT_POSITION_MODE = 1
# EOverlayType: NO_OVERLAY 0, JOINT 1, CARTESIAN 2 (FRI 2.x); only a joint overlay has
# interpolator joint positions.
JOINT_OVERLAY = 1
