"""Plausible dynamics of a Hand-E behind its register map, with no I/O: the brain of the
simulated Modbus device (`sim_device.py`), testable alone with explicit time.

What it models: activation (gSTA 1 for `activation_time`, then 3); motion toward rPR at the
speed rSP asks for, clamped to the software limits (`count_open`..`count_closed`); stopping
on an object between the fingers (gOBJ 2 closing, gOBJ 1 opening on an inside object) and
resuming when it is taken away; refusals (0x07 before activation, 0x05 during it);
injected faults: a major fault stops the fingers until a reset (rACT 0 then 1), a minor one
until it is cleared; optionally the 1 s communication watchdog (0x09).
"""

from __future__ import annotations

from dataclasses import dataclass

from unsnap.robots.robotiq.calibration import HandECalibration
from unsnap.robots.robotiq.registers import (
    FAULT_ACTION_DELAYED,
    FAULT_NOT_ACTIVATED,
    N_REGISTERS,
    FaultSeverity,
    GripperStatus,
    HandECommand,
    HandEStatus,
    ObjectStatus,
    fault_severity,
)

COMM_WATCHDOG_FAULT = 0x09


@dataclass(frozen=True)
class SimObject:
    """Something between the fingers: its width [m]; `inside` for an internal grip (the
    fingers meet it while opening)."""

    width: float
    inside: bool = False


class HandESimModel:
    """State machine + first-order finger kinematics in position counts.

    calibration: the *true* count <-> width map of this simulated gripper.
    activation_time [s]; comm_timeout [s] or None (no watchdog).
    """

    def __init__(
        self,
        *,
        calibration: HandECalibration | None = None,
        activation_time: float = 0.05,
        comm_timeout: float | None = None,
        initial_width: float | None = None,
        t0: float = 0.0,
    ):
        self.cal = calibration or HandECalibration()
        self.activation_time = float(activation_time)
        self.comm_timeout = comm_timeout
        w0 = self.cal.stroke if initial_width is None else initial_width
        self.pos = float(self.cal.count_closed - w0 / self.cal.metres_per_count)
        self.out = [0] * N_REGISTERS  # robot-output registers as last written
        self.cmd = HandECommand()
        self.act = 0
        self.sta = GripperStatus.RESET
        self.gto = 0
        self.obj = ObjectStatus.MOVING
        self.flt = 0
        self.pr_echo = 0
        self.target = self.pos
        self.moving = False
        self.holding = False
        self.object: SimObject | None = None
        self._activation_end: float | None = None
        self._injected = 0  # an injected fault, latched until reset (major) / clear (minor)
        self._t = t0
        self._last_request = t0

    # ------------------------------------------------------------------ bus side

    def write_registers(self, offset: int, values: list[int], now: float) -> None:
        """A write to robot-output registers 1000 + offset ... (FC06/FC16/FC23)."""
        self._request(now)
        for i, v in enumerate(values):
            if 0 <= offset + i < N_REGISTERS:
                self.out[offset + i] = int(v) & 0xFFFF
        self._apply(HandECommand.from_registers(self.out), now)

    def read_registers(self, now: float) -> list[int]:
        """(3,) robot-input registers 2000-2002 at time `now` [s]."""
        self._request(now)
        self.update(now)
        regs = self.status().to_registers()
        if self.flt == COMM_WATCHDOG_FAULT:  # reported once, then cleared
            self.flt = 0
        return regs

    def status(self) -> HandEStatus:
        pos = min(max(round(self.pos), 0), 255)
        return HandEStatus(
            gACT=self.act,
            gGTO=self.gto,
            gSTA=int(self.sta),
            gOBJ=int(self.obj) if self.gto else 0,
            gFLT=self.flt,
            gPR=self.pr_echo,
            gPO=pos,
            gCU=self._current(),
        )

    # ------------------------------------------------------------------ world side

    @property
    def width(self) -> float:
        """Current opening between the pads [m]."""
        return self.cal.count_to_width(self.pos)

    def place_object(self, width: float, *, inside: bool = False) -> None:
        self.object = SimObject(float(width), inside)

    def remove_object(self, now: float) -> None:
        """Take the object away: fingers holding it resume toward the request (gOBJ -> 0,
        then 3 on arrival), as a dropped part does on the real gripper."""
        self.update(now)
        self.object = None
        if self.holding:
            self.holding = False
            self.moving = True
            self.obj = ObjectStatus.MOVING

    def inject_fault(self, code: int, now: float) -> None:
        """Raise gFLT = code. Major faults stop the fingers until a reset; minor ones until
        `clear_fault`."""
        self.update(now)
        sev = fault_severity(code)
        if sev in (FaultSeverity.NONE, FaultSeverity.PRIORITY):
            raise ValueError(f"inject a minor or major fault code, not 0x{code:02X}")
        self._injected = code
        self.flt = code
        self.moving = False
        if sev is FaultSeverity.MAJOR:
            self.sta = GripperStatus.RESET

    def clear_fault(self, now: float) -> None:
        """The cause of a minor fault went away (e.g. the motor cooled down)."""
        self.update(now)
        if fault_severity(self._injected) is FaultSeverity.MINOR:
            self._injected = 0
            self.flt = 0

    # ------------------------------------------------------------------ dynamics

    def update(self, now: float) -> None:
        dt = max(0.0, now - self._t)
        self._t = max(self._t, now)
        if self._activation_end is not None and now >= self._activation_end:
            self._activation_end = None
            self.sta = GripperStatus.ACTIVE
            if self.flt == FAULT_ACTION_DELAYED:
                self.flt = 0
            if self.cmd.rGTO:
                self._start_motion(self.cmd)
        if self.moving:
            self._advance(dt)

    def _request(self, now: float) -> None:
        if (
            self.comm_timeout is not None
            and now - self._last_request > self.comm_timeout
            and self.flt == 0
        ):
            self.flt = COMM_WATCHDOG_FAULT
        self._last_request = now

    def _apply(self, cmd: HandECommand, now: float) -> None:
        self.update(now)
        prev = self.cmd
        self.cmd = cmd
        if not cmd.rACT:
            self._reset()
            if cmd.rGTO:
                self.flt = FAULT_NOT_ACTIVATED
            return
        if not prev.rACT or self.act == 0:  # rising edge: (re)activate
            self._reset()
            self.act = 1
            self.sta = GripperStatus.ACTIVATING
            self._activation_end = now + self.activation_time
        self.gto = cmd.rGTO
        if self.sta == GripperStatus.ACTIVATING:
            if cmd.rGTO:
                self.flt = FAULT_ACTION_DELAYED
            return
        if self._injected:  # faulted: echo the bits, move nothing
            return
        if self.flt in (FAULT_ACTION_DELAYED, FAULT_NOT_ACTIVATED):
            self.flt = 0
        if cmd.rGTO:
            self._start_motion(cmd)
        else:
            self.moving = False
            self.holding = False

    def _reset(self) -> None:
        self.act = 0
        self.sta = GripperStatus.RESET
        self.gto = 0
        self.obj = ObjectStatus.MOVING
        self.moving = False
        self.holding = False
        self._activation_end = None
        if fault_severity(self._injected) is not FaultSeverity.MINOR:
            self._injected = 0
            self.flt = 0

    def _start_motion(self, cmd: HandECommand) -> None:
        self.pr_echo = cmd.rPR
        self.target = float(min(max(cmd.rPR, self.cal.count_open), self.cal.count_closed))
        self.moving = True
        self.holding = False
        self.obj = ObjectStatus.MOVING
        self._advance(0.0)

    def _contact(self) -> tuple[float, ObjectStatus] | None:
        """Where the fingers would meet the object on the way to the target, if at all."""
        o = self.object
        if o is None:
            return None
        c = self.cal.count_closed - o.width / self.cal.metres_per_count
        if self.target > self.pos - 1e-9 and not o.inside and self.pos - 1e-9 <= c < self.target:
            return c, ObjectStatus.CONTACT_CLOSING
        if self.target < self.pos + 1e-9 and o.inside and self.target < c <= self.pos + 1e-9:
            return c, ObjectStatus.CONTACT_OPENING
        return None

    def _advance(self, dt: float) -> None:
        speed = self.cal.byte_to_speed(self.cmd.rSP) / self.cal.metres_per_count  # [count/s]
        stop_at, reason = self.target, ObjectStatus.AT_REQUEST
        contact = self._contact()
        if contact is not None:
            stop_at, reason = contact
        gap = stop_at - self.pos
        if abs(gap) <= speed * dt + 1e-9:
            self.pos = stop_at
            self.moving = False
            self.obj = reason
            self.holding = reason != ObjectStatus.AT_REQUEST
        else:
            self.pos += speed * dt * (1.0 if gap > 0 else -1.0)

    def _current(self) -> int:
        """gCU [10 mA]: small while moving, rising with the force setting while squeezing."""
        if self.moving:
            return 10
        if self.holding:
            return 10 + round(40 * self.cmd.rFR / 255)
        return 0
