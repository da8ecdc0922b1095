"""The Robotiq Hand-E Modbus register map: bit packing of the robot-output (command) and
robot-input (status) registers, and the fault table.

Byte layout from the Hand-E manual (§4.2-4.4). Three 16-bit registers each way, big-endian
bytes: register 1000 = (ACTION REQUEST << 8) | reserved, 1001 = (reserved << 8) | rPR,
1002 = (rSP << 8) | rFR; register 2000 = (GRIPPER STATUS << 8) | reserved,
2001 = (FAULT STATUS << 8) | gPR, 2002 = (gPO << 8) | gCU. Pure data, no I/O.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

OUTPUT_ADDRESS = 1000  # robot-output registers (commands), 0x03E8
INPUT_ADDRESS = 2000  # robot-input registers (status), 0x07D0
N_REGISTERS = 3
DEFAULT_SLAVE_ID = 9
DEFAULT_BAUDRATE = 115200
MAX_RATE_HZ = 200.0  # the manual's ceiling on request rate

# ACTION REQUEST (byte 0 of the output) and GRIPPER STATUS (byte 0 of the input) bits
_ACT_BIT = 0
_GTO_BIT = 3
_ATR_BIT = 4
_ARD_BIT = 5


class GripperStatus(enum.IntEnum):
    """gSTA: activation state."""

    RESET = 0  # in reset (or automatic release); see the fault if activated
    ACTIVATING = 1
    UNUSED = 2
    ACTIVE = 3  # activation complete


class ObjectStatus(enum.IntEnum):
    """gOBJ: object detection (meaningful only while gGTO == 1)."""

    MOVING = 0  # fingers travelling toward the requested position
    CONTACT_OPENING = 1  # stopped on something while opening
    CONTACT_CLOSING = 2  # stopped on something while closing
    AT_REQUEST = 3  # at the requested position (no object, or object lost)


class FaultSeverity(enum.Enum):
    NONE = "none"
    PRIORITY = "priority"  # a command was refused or delayed; clears by itself
    MINOR = "minor"  # clears when its cause goes away
    MAJOR = "major"  # needs a reset: rACT cleared, then set (rising edge)


# gFLT codes of the Hand-E manual, with their severity.
FAULTS: dict[int, tuple[FaultSeverity, str]] = {
    0x00: (FaultSeverity.NONE, "no fault"),
    0x05: (FaultSeverity.PRIORITY, "action delayed: activation must complete first"),
    0x07: (FaultSeverity.PRIORITY, "the activation bit must be set before an action"),
    0x08: (FaultSeverity.MINOR, "maximum operating temperature exceeded; let it cool down"),
    0x09: (FaultSeverity.MINOR, "no communication for at least 1 s"),
    0x0A: (FaultSeverity.MAJOR, "under minimum operating voltage"),
    0x0B: (FaultSeverity.MAJOR, "automatic release in progress"),
    0x0C: (FaultSeverity.MAJOR, "internal fault"),
    0x0D: (FaultSeverity.MAJOR, "activation fault: check for interference"),
    0x0E: (FaultSeverity.MAJOR, "overcurrent triggered"),
    0x0F: (FaultSeverity.MAJOR, "automatic release completed"),
}

FAULT_OVERTEMPERATURE = 0x08
FAULT_OVERCURRENT = 0x0E
FAULT_NOT_ACTIVATED = 0x07
FAULT_ACTION_DELAYED = 0x05


def fault_severity(code: int) -> FaultSeverity:
    """Severity of a gFLT code; unknown non-zero codes count as major."""
    if code == 0:
        return FaultSeverity.NONE
    return FAULTS.get(code, (FaultSeverity.MAJOR, ""))[0]


def describe_fault(code: int) -> str:
    """'' for no fault, else e.g. '0x0E overcurrent triggered (major: reset required)'."""
    if code == 0:
        return ""
    sev, text = FAULTS.get(code, (FaultSeverity.MAJOR, "unknown fault"))
    suffix = " (major: reset required)" if sev is FaultSeverity.MAJOR else f" ({sev.value})"
    return f"0x{code:02X} {text}{suffix}"


def _byte(name: str, value: int) -> int:
    v = int(value)
    if not 0 <= v <= 255:
        raise ValueError(f"{name} must be a byte in [0, 255], got {value!r}")
    return v


def _bit(name: str, value: int | bool) -> int:
    v = int(value)
    if v not in (0, 1):
        raise ValueError(f"{name} must be 0 or 1, got {value!r}")
    return v


@dataclass(frozen=True)
class HandECommand:
    """The robot-output registers: what we ask of the gripper.

    rACT: 1 activates (0 resets). rGTO: 1 moves to rPR (0 stops). rATR/rARD: automatic
    release and its direction (0 closing, 1 opening). rPR: position request, 0 = open,
    255 = closed [count]. rSP: speed [0-255]. rFR: force [0-255].
    """

    rACT: int = 0
    rGTO: int = 0
    rATR: int = 0
    rARD: int = 0
    rPR: int = 0
    rSP: int = 0
    rFR: int = 0

    def __post_init__(self) -> None:
        for n in ("rACT", "rGTO", "rATR", "rARD"):
            _bit(n, getattr(self, n))
        for n in ("rPR", "rSP", "rFR"):
            _byte(n, getattr(self, n))

    @property
    def action_byte(self) -> int:
        return (
            self.rACT << _ACT_BIT
            | self.rGTO << _GTO_BIT
            | self.rATR << _ATR_BIT
            | self.rARD << _ARD_BIT
        )

    def to_registers(self) -> list[int]:
        """(3,) register values for addresses 1000-1002."""
        return [self.action_byte << 8, self.rPR, (self.rSP << 8) | self.rFR]

    @classmethod
    def from_registers(cls, regs: list[int]) -> HandECommand:
        if len(regs) != N_REGISTERS:
            raise ValueError(f"expected {N_REGISTERS} registers, got {len(regs)}")
        a = (regs[0] >> 8) & 0xFF
        return cls(
            rACT=(a >> _ACT_BIT) & 1,
            rGTO=(a >> _GTO_BIT) & 1,
            rATR=(a >> _ATR_BIT) & 1,
            rARD=(a >> _ARD_BIT) & 1,
            rPR=regs[1] & 0xFF,
            rSP=(regs[2] >> 8) & 0xFF,
            rFR=regs[2] & 0xFF,
        )


RESET = HandECommand()
ACTIVATE = HandECommand(rACT=1)


@dataclass(frozen=True)
class HandEStatus:
    """The robot-input registers: what the gripper reports.

    gACT/gGTO: echoes of rACT/rGTO. gSTA: `GripperStatus`. gOBJ: `ObjectStatus`.
    gFLT: fault code (low nibble of the fault byte), kFLT: controller fault (high nibble).
    gPR: echo of the position request [count]. gPO: finger position [count].
    gCU: motor current [10 mA].
    """

    gACT: int = 0
    gGTO: int = 0
    gSTA: int = 0
    gOBJ: int = 0
    gFLT: int = 0
    kFLT: int = 0
    gPR: int = 0
    gPO: int = 0
    gCU: int = 0

    def __post_init__(self) -> None:
        _bit("gACT", self.gACT)
        _bit("gGTO", self.gGTO)
        for n, hi in (("gSTA", 3), ("gOBJ", 3), ("gFLT", 15), ("kFLT", 15)):
            v = getattr(self, n)
            if not 0 <= v <= hi:
                raise ValueError(f"{n} must be in [0, {hi}], got {v!r}")
        for n in ("gPR", "gPO", "gCU"):
            _byte(n, getattr(self, n))

    @property
    def status_byte(self) -> int:
        return self.gACT | self.gGTO << 3 | self.gSTA << 4 | self.gOBJ << 6

    def to_registers(self) -> list[int]:
        """(3,) register values for addresses 2000-2002."""
        return [
            self.status_byte << 8,
            ((self.kFLT << 4 | self.gFLT) << 8) | self.gPR,
            (self.gPO << 8) | self.gCU,
        ]

    @classmethod
    def from_registers(cls, regs: list[int]) -> HandEStatus:
        if len(regs) != N_REGISTERS:
            raise ValueError(f"expected {N_REGISTERS} registers, got {len(regs)}")
        s = (regs[0] >> 8) & 0xFF
        f = (regs[1] >> 8) & 0xFF
        return cls(
            gACT=s & 1,
            gGTO=(s >> 3) & 1,
            gSTA=(s >> 4) & 3,
            gOBJ=(s >> 6) & 3,
            gFLT=f & 0x0F,
            kFLT=(f >> 4) & 0x0F,
            gPR=regs[1] & 0xFF,
            gPO=(regs[2] >> 8) & 0xFF,
            gCU=regs[2] & 0xFF,
        )

    @property
    def activated(self) -> bool:
        return self.gACT == 1 and self.gSTA == GripperStatus.ACTIVE

    @property
    def object_detected(self) -> bool:
        return self.gGTO == 1 and self.gOBJ in (
            ObjectStatus.CONTACT_OPENING,
            ObjectStatus.CONTACT_CLOSING,
        )

    @property
    def moving(self) -> bool:
        return self.activated and self.gGTO == 1 and self.gOBJ == ObjectStatus.MOVING

    @property
    def current(self) -> float:
        """Motor current [A]."""
        return self.gCU * 0.010

    @property
    def fault_severity(self) -> FaultSeverity:
        return fault_severity(self.gFLT)

    @property
    def fault(self) -> str:
        """'' when healthy, else a description of gFLT (and kFLT when set)."""
        text = describe_fault(self.gFLT)
        if self.kFLT:
            text = (text + "; " if text else "") + f"controller fault kFLT=0x{self.kFLT:X}"
        return text
