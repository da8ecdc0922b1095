"""`HandE`: the Robotiq Hand-E behind the `Gripper` contract, over Modbus RTU.

A bus worker thread owns the link: it polls the status at `poll_rate_hz` (<= 200 Hz) and
sends the latest pending command (one FC23 write+read, or FC16 then FC04), so `move()` and
`read_state()` never block a control loop on the bus. Commands are "latest wins": a loop
that calls `move()` every tick puts at most one write per poll period on the wire, and an
unchanged command none. Widths [m], speeds [m/s] (jaw opening rate), forces [N].

    with HandE(HandEConfig(serial_device="/dev/ttyUSB0")) as g:   # connects and activates
        g.close(force=60.0)
        state = g.wait_until_stopped()
        state.object_detected
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

from unsnap.errors import HardwareError, NotConnectedError
from unsnap.robots.base import Gripper, GripperCommandResult, GripperState, clip_gripper_command
from unsnap.robots.robotiq.calibration import HandECalibration
from unsnap.robots.robotiq.config import HandEConfig
from unsnap.robots.robotiq.link import ModbusLink, TracePacket
from unsnap.robots.robotiq.registers import (
    ACTIVATE,
    RESET,
    FaultSeverity,
    HandECommand,
    HandEStatus,
    describe_fault,
)

log = logging.getLogger(__name__)

_MAX_CONSECUTIVE_ERRORS = 5


@dataclass(frozen=True)
class _Reading:
    status: HandEStatus
    t: float  # clock time when it arrived [s]
    t_request: float  # clock time when its transaction began [s]
    seq_before: int  # last command sequence number written before this transaction began


class HandE(Gripper):
    """One Hand-E. `connect()` opens the link, checks the gripper answers, starts the bus
    worker and (with `auto_activate`) activates it if it is not already active."""

    def __init__(
        self,
        config: HandEConfig | None = None,
        *,
        name: str = "hande",
        trace_packet: TracePacket | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.config = config or HandEConfig()
        self.name = name
        self.calibration: HandECalibration = self.config.calibration.to_calibration()
        self.max_width = self.calibration.stroke
        self.min_force, self.max_force = self.calibration.force_range
        self.min_speed, self.max_speed = self.calibration.speed_range
        self._link = ModbusLink(self.config, trace_packet=trace_packet)
        self._clock = clock
        self._cond = threading.Condition()
        self._pending: tuple[int, list[int]] | None = None
        self._posted: list[int] | None = None  # last command handed to the worker
        self._seq = 0
        self._written_seq = 0
        self._reading: _Reading | None = None
        self._errors = 0
        self._last_error = ""
        self._failed = ""
        self._last_fault = 0
        self._stop = threading.Event()
        self._worker: threading.Thread | None = None

    # ------------------------------------------------------------------ lifecycle

    @property
    def is_connected(self) -> bool:
        return self._worker is not None and self._worker.is_alive() and not self._failed

    def connect(self) -> None:
        if self._worker is not None:
            return
        self._link.open()
        try:
            first = HandEStatus.from_registers(self._link.read_status())
        except HardwareError as exc:
            self._link.close()
            raise HardwareError(
                f"no answer from a Hand-E at {self.config.endpoint}: {exc}"
            ) from exc
        now = self._clock()
        self._reading = _Reading(first, now, now, 0)
        self._stop.clear()
        self._failed = ""
        self._worker = threading.Thread(target=self._run, name=f"{self.name}-bus", daemon=True)
        self._worker.start()
        log.info("%s connected at %s: %s", self.name, self.config.endpoint, first)
        if self.config.auto_activate and not first.activated:
            try:
                self.activate()
            except BaseException:
                self.disconnect()
                raise

    def disconnect(self) -> None:
        """Stop talking to the gripper. The gripper keeps its last command (it does not let
        go of a held part)."""
        self._stop.set()
        if self._worker is not None:
            self._worker.join(timeout=2.0)
            self._worker = None
        self._link.close()
        with self._cond:
            self._pending = None
            self._posted = None

    # ------------------------------------------------------------------ commands

    def activate(self, timeout: float | None = None) -> HandEStatus:
        """Reset (rACT = 0), then activate (rACT = 1) and wait for gSTA = 3. Also clears a
        major fault. Raises HardwareError if activation does not complete in `timeout` [s]."""
        timeout = self.config.activation_timeout if timeout is None else timeout
        seq = self._post(RESET.to_registers(), force=True)
        self._wait(lambda r: r.seq_before >= seq and r.status.gACT == 0, 1.0, "reset")
        seq = self._post(ACTIVATE.to_registers(), force=True)
        st = self._wait(
            lambda r: r.seq_before >= seq and r.status.activated, timeout, "activation"
        ).status
        log.info("%s activated", self.name)
        return st

    def move(self, width: float, speed: float, force: float) -> GripperCommandResult:
        """Move toward `width` [m] at `speed` [m/s] with at most `force` [N]; returns at once.
        Values are clipped to the datasheet ranges (speed >= 20 mm/s, force >= 20 N); a
        non-finite value is refused and the fingers hold. Raises HardwareError when the
        gripper is not activated or reports a major fault (`activate()` resets it)."""
        res = clip_gripper_command(self, width, speed, force)
        if not math.isfinite(res.width):
            return res
        r = self._fresh_reading()
        st = r.status
        if st.fault_severity is FaultSeverity.MAJOR:
            raise HardwareError(f"{self.name}: {st.fault}; call activate() to reset it")
        if not st.activated:
            raise HardwareError(f"{self.name} is not activated (gSTA={st.gSTA}); call activate()")
        s = max(res.speed, self.min_speed)
        cmd = HandECommand(
            rACT=1,
            rGTO=1,
            rPR=self.calibration.width_to_count(res.width),
            rSP=self.calibration.speed_to_byte(s),
            rFR=self.calibration.force_to_byte(res.force),
        )
        self._post(cmd.to_registers())
        clipped = res.clipped or s != res.speed
        return GripperCommandResult(
            res.width, s, res.force, clipped, "clipped to the gripper's range" if clipped else ""
        )

    def stop(self) -> None:
        """Stop the fingers where they are (rGTO = 0)."""
        self._fresh_reading()
        self._post(HandECommand(rACT=1, rGTO=0).to_registers())

    # ------------------------------------------------------------------ state

    def read_status(self) -> HandEStatus:
        """The latest raw status registers (at most one poll period old)."""
        return self._fresh_reading().status

    def read_state(self) -> GripperState:
        r = self._fresh_reading()
        st = r.status
        cal = self.calibration
        force = self._posted_force()
        return GripperState(
            t=r.t,
            width=cal.count_to_width(st.gPO),
            target_width=cal.count_to_width(st.gPR) if st.gGTO else cal.count_to_width(st.gPO),
            force_limit=force,
            object_detected=st.object_detected,
            moving=st.moving,
            fault=st.fault,
        )

    def wait_until_stopped(
        self, timeout: float = 5.0, *, newer_than: float | None = None
    ) -> GripperState:
        """Block until the last command has reached the gripper and the fingers stopped
        (at the request or on an object), or raise HardwareError after `timeout` [s].
        newer_than: also require a status read after this time (the driver's clock, [s]),
        e.g. to see the effect of something that happened to the gripper meanwhile."""
        seq = self._seq

        def done(r: _Reading) -> bool:
            st = r.status
            if newer_than is not None and r.t_request <= newer_than:
                return False
            return r.seq_before >= seq and (
                not st.moving or st.fault_severity is FaultSeverity.MAJOR
            )

        self._wait(done, timeout, "motion")
        return self.read_state()

    def calibrate(self, timeout: float = 10.0) -> HandECalibration:
        """Measure `count_open`/`count_closed` by opening and closing fully with nothing
        between the fingers, and use them from now on. Returns the new calibration."""
        counts = []
        for rpr in (0, 255):
            cmd = HandECommand(rACT=1, rGTO=1, rPR=rpr, rSP=255, rFR=0)
            self._post(cmd.to_registers(), force=True)
            state = self.wait_until_stopped(timeout)
            st = self.read_status()
            if state.object_detected:
                raise HardwareError(f"{self.name}: calibration hit an object; clear the fingers")
            counts.append(st.gPO)
        self.calibration = HandECalibration(
            count_open=counts[0],
            count_closed=counts[1],
            stroke=self.calibration.stroke,
            speed_range=self.calibration.speed_range,
            force_range=self.calibration.force_range,
        )
        log.info("%s calibrated: open %d, closed %d counts", self.name, *counts)
        return self.calibration

    # ------------------------------------------------------------------ internals

    def _posted_force(self) -> float:
        with self._cond:
            regs = self._posted
        if regs is None:
            return self.min_force
        return self.calibration.byte_to_force(HandECommand.from_registers(regs).rFR)

    def _post(self, regs: list[int], *, force: bool = False) -> int:
        """Hand a command to the worker (latest wins); returns its sequence number."""
        with self._cond:
            if self._worker is None:
                raise NotConnectedError(f"{self.name} is not connected; call connect() first")
            if not force and regs == self._posted:
                return self._seq
            self._seq += 1
            self._pending = (self._seq, list(regs))
            self._posted = list(regs)
            return self._seq

    def _fresh_reading(self) -> _Reading:
        with self._cond:
            if self._worker is None:
                raise NotConnectedError(f"{self.name} is not connected; call connect() first")
            if self._failed:
                raise HardwareError(f"{self.name}: {self._failed}")
            r = self._reading
        if r is None:
            raise HardwareError(f"{self.name}: no status yet")
        age = self._clock() - r.t
        if age > self.config.stale_timeout:
            raise HardwareError(
                f"{self.name}: status is {age:.3f} s old (limit {self.config.stale_timeout} s); "
                f"last error: {self._last_error or 'none'}"
            )
        return r

    def _wait(self, pred: Callable[[_Reading], bool], timeout: float, what: str) -> _Reading:
        deadline = self._clock() + timeout
        with self._cond:
            while True:
                if self._failed:
                    raise HardwareError(f"{self.name}: {self._failed}")
                r = self._reading
                if r is not None and pred(r):
                    return r
                left = deadline - self._clock()
                if left <= 0:
                    st = r.status if r is not None else None
                    raise HardwareError(
                        f"{self.name}: {what} did not complete in {timeout:g} s (status {st}; "
                        f"{describe_fault(st.gFLT) if st else self._last_error})"
                    )
                self._cond.wait(min(left, 0.05))

    def _run(self) -> None:
        period = 1.0 / self.config.poll_rate_hz
        next_t = time.monotonic()
        while not self._stop.is_set():
            with self._cond:
                job, self._pending = self._pending, None
                seq_before = self._written_seq
            t_request = self._clock()
            try:
                if job is None:
                    regs = self._link.read_status()
                elif self.config.combined_read_write:
                    regs = self._link.write_read(job[1])
                else:
                    self._link.write_command(job[1])
                    regs = self._link.read_status()
                status = HandEStatus.from_registers(regs)
            except HardwareError as exc:
                self._on_error(exc, job)
            else:
                with self._cond:
                    if job is not None:
                        self._written_seq = job[0]
                    self._reading = _Reading(status, self._clock(), t_request, seq_before)
                    self._errors = 0
                    self._cond.notify_all()
                self._log_fault(status)
            next_t += period
            delay = next_t - time.monotonic()
            if delay > 0:
                self._stop.wait(delay)
            else:
                next_t = time.monotonic()

    def _on_error(self, exc: HardwareError, job: tuple[int, list[int]] | None) -> None:
        with self._cond:
            if job is not None and self._pending is None:
                self._pending = job  # not written: try again next period
            self._errors += 1
            self._last_error = str(exc)
            if self._errors >= _MAX_CONSECUTIVE_ERRORS:
                self._failed = f"{self._errors} bus errors in a row, last: {exc}"
                self._stop.set()
            self._cond.notify_all()
        if self._errors == 1 or self._failed:
            log.warning("%s bus error: %s", self.name, exc)

    def _log_fault(self, st: HandEStatus) -> None:
        if st.gFLT != self._last_fault:
            if st.gFLT:
                log.warning("%s fault %s", self.name, describe_fault(st.gFLT))
            else:
                log.info("%s fault cleared", self.name)
            self._last_fault = st.gFLT
