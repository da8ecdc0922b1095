"""Connection and behaviour settings of one Hand-E, validated (the `hande:` block of a cell
file). No hardware library is imported here."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from unsnap.robots.robotiq.calibration import (
    DEFAULT_COUNT_CLOSED,
    DEFAULT_COUNT_OPEN,
    HandECalibration,
)
from unsnap.robots.robotiq.registers import DEFAULT_BAUDRATE, DEFAULT_SLAVE_ID, MAX_RATE_HZ

BAUDRATES = (9600, 19200, 38400, 57600, 115200)


class HandECalibrationConfig(BaseModel):
    """gPO readings at the fully open and fully closed positions [count]."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    count_open: int = Field(default=DEFAULT_COUNT_OPEN, ge=0, le=254)
    count_closed: int = Field(default=DEFAULT_COUNT_CLOSED, ge=1, le=255)

    @model_validator(mode="after")
    def _ordered(self) -> HandECalibrationConfig:
        if self.count_open >= self.count_closed:
            raise ValueError(
                f"count_open ({self.count_open}) must be below count_closed ({self.count_closed})"
            )
        return self

    def to_calibration(self) -> HandECalibration:
        return HandECalibration(count_open=self.count_open, count_closed=self.count_closed)


class HandEConfig(BaseModel):
    """How to reach one Hand-E and how to drive it.

    transport: "serial" (RS-485 adapter, Modbus RTU), "tcp" (Modbus RTU frames over a TCP
    socket, for transparent serial-to-Ethernet converters) or "modbus_tcp" (Modbus TCP, for
    gateways that translate to RTU; `slave_id` is the unit id they forward to). timeout [s] per transaction; poll_rate_hz:
    bus transactions per second (the manual allows at most 200). read_function 4 (input
    registers, the manual's FC04) or 3 (holding registers, newer manuals' FC03).
    combined_read_write: send a command and read the status in one FC23 transaction.
    activation_timeout [s]: how long activation may take (the real gripper sweeps its
    stroke, a few seconds). stale_timeout [s]: a status older than this is an error.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    transport: Literal["serial", "tcp", "modbus_tcp"] = "serial"
    serial_device: str | None = "/dev/ttyUSB0"
    baudrate: int = DEFAULT_BAUDRATE
    host: str | None = None
    port: int = Field(default=502, ge=1, le=65535)
    slave_id: int = Field(default=DEFAULT_SLAVE_ID, ge=1, le=247)
    timeout: float = Field(default=0.2, gt=0.0, le=5.0)
    retries: int = Field(default=1, ge=0, le=5)
    poll_rate_hz: float = Field(default=100.0, gt=0.0, le=MAX_RATE_HZ)
    read_function: Literal[3, 4] = 4
    combined_read_write: bool = True
    auto_activate: bool = True
    activation_timeout: float = Field(default=10.0, gt=0.0, le=60.0)
    stale_timeout: float = Field(default=0.5, gt=0.0, le=10.0)
    calibration: HandECalibrationConfig = HandECalibrationConfig()

    @model_validator(mode="after")
    def _endpoint(self) -> HandEConfig:
        if self.baudrate not in BAUDRATES:
            raise ValueError(f"baudrate {self.baudrate} is not one of {BAUDRATES}")
        if self.transport == "serial" and not self.serial_device:
            raise ValueError("transport 'serial' needs serial_device (e.g. /dev/ttyUSB0)")
        if self.transport != "serial" and not self.host:
            raise ValueError(f"transport {self.transport!r} needs host (the converter's address)")
        if self.stale_timeout <= 1.0 / self.poll_rate_hz:
            raise ValueError(
                f"stale_timeout {self.stale_timeout} s must exceed one poll period "
                f"{1.0 / self.poll_rate_hz:g} s"
            )
        return self

    @property
    def endpoint(self) -> str:
        """Human-readable address, for logs and error messages."""
        if self.transport == "tcp":
            return f"tcp://{self.host}:{self.port} (RTU framing) slave {self.slave_id}"
        if self.transport == "modbus_tcp":
            return f"modbus-tcp://{self.host}:{self.port} unit {self.slave_id}"
        return f"{self.serial_device} @ {self.baudrate} 8N1 slave {self.slave_id}"
