"""The Modbus link to one Hand-E (pymodbus, imported lazily): RTU on a serial RS-485 line,
RTU frames over TCP, or Modbus TCP to a gateway; one request at a time, at most 200 requests per second. Not thread-safe: one
owner (the `HandE` bus worker) talks through it."""

from __future__ import annotations

import inspect
import logging
import time
from collections.abc import Callable, Sequence
from typing import Any

from unsnap.errors import HardwareError, MissingDependencyError, NotConnectedError
from unsnap.robots.robotiq.config import HandEConfig
from unsnap.robots.robotiq.registers import INPUT_ADDRESS, MAX_RATE_HZ, N_REGISTERS, OUTPUT_ADDRESS

log = logging.getLogger(__name__)

TracePacket = Callable[[bool, bytes], bytes]


def import_pymodbus() -> Any:
    """The pymodbus package, or a MissingDependencyError naming the `robotiq` extra."""
    try:
        import pymodbus
        import pymodbus.client
    except ImportError as exc:
        raise MissingDependencyError("pymodbus", "robotiq", "The Robotiq Hand-E driver") from exc
    return pymodbus


class ModbusLink:
    """Register-level access to the gripper.

    trace_packet: optional pymodbus hook called with (sending, raw frame bytes) for every
    frame, so tests can check the bytes on the wire, CRCs included.
    """

    def __init__(self, config: HandEConfig, *, trace_packet: TracePacket | None = None):
        self.config = config
        self._trace = trace_packet
        self._client: Any = None
        self._unit_kw = "device_id"
        self._min_interval = 1.0 / MAX_RATE_HZ
        self._last_request = -float("inf")

    @property
    def is_open(self) -> bool:
        return self._client is not None

    def open(self) -> None:
        pm = import_pymodbus()
        from pymodbus import FramerType
        from pymodbus.client import ModbusSerialClient, ModbusTcpClient

        c = self.config
        if c.transport in ("tcp", "modbus_tcp"):
            client: Any = ModbusTcpClient(
                str(c.host),
                port=c.port,
                framer=FramerType.RTU if c.transport == "tcp" else FramerType.SOCKET,
                timeout=c.timeout,
                retries=c.retries,
                trace_packet=self._trace,
            )
        else:
            try:
                import serial  # noqa: F401  (pyserial, needed by the serial client)
            except ImportError as exc:
                raise MissingDependencyError(
                    "pyserial", "robotiq", "The Hand-E serial link"
                ) from exc
            client = ModbusSerialClient(
                str(c.serial_device),
                framer=FramerType.RTU,
                baudrate=c.baudrate,
                bytesize=8,
                parity="N",
                stopbits=1,
                timeout=c.timeout,
                retries=c.retries,
                trace_packet=self._trace,
            )
        if not client.connect():
            client.close()
            raise HardwareError(f"cannot open the Hand-E link {c.endpoint}")
        params = inspect.signature(client.read_input_registers).parameters
        self._unit_kw = "device_id" if "device_id" in params else "slave"
        self._client = client
        log.info("Hand-E link open: %s (pymodbus %s)", c.endpoint, pm.__version__)

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    # ------------------------------------------------------------------ transactions

    def read_status(self) -> list[int]:
        """(3,) robot-input registers 2000-2002 (FC04, or FC03 if configured)."""
        client = self._require()
        fn = (
            client.read_input_registers
            if self.config.read_function == 4
            else client.read_holding_registers
        )
        return self._registers(self._call(fn, INPUT_ADDRESS, count=N_REGISTERS), "read status")

    def write_command(self, registers: Sequence[int]) -> None:
        """Write the robot-output registers 1000-1002 (FC16)."""
        client = self._require()
        self._check(
            self._call(client.write_registers, OUTPUT_ADDRESS, list(registers)), "write command"
        )

    def write_read(self, registers: Sequence[int]) -> list[int]:
        """Write 1000-1002 and read 2000-2002 in one FC23 transaction."""
        client = self._require()
        rr = self._call(
            client.readwrite_registers,
            read_address=INPUT_ADDRESS,
            read_count=N_REGISTERS,
            write_address=OUTPUT_ADDRESS,
            values=list(registers),
        )
        return self._registers(rr, "write+read")

    # ------------------------------------------------------------------ helpers

    def _require(self) -> Any:
        if self._client is None:
            raise NotConnectedError("the Hand-E link is not open; call connect() first")
        return self._client

    def _call(self, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        # the manual's 200 Hz ceiling, whatever the caller does
        wait = self._last_request + self._min_interval - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        self._last_request = time.monotonic()
        kwargs[self._unit_kw] = self.config.slave_id
        try:
            return fn(*args, **kwargs)
        except Exception as exc:  # pymodbus raises ModbusException subclasses and OSErrors
            raise HardwareError(f"Hand-E {self.config.endpoint}: {exc}") from exc

    def _check(self, rr: Any, what: str) -> Any:
        if rr is None or rr.isError():
            raise HardwareError(f"Hand-E {self.config.endpoint}: {what} failed: {rr}")
        return rr

    def _registers(self, rr: Any, what: str) -> list[int]:
        regs = list(self._check(rr, what).registers)
        if len(regs) != N_REGISTERS:
            raise HardwareError(f"Hand-E {what}: expected {N_REGISTERS} registers, got {len(regs)}")
        return regs
