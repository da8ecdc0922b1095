"""Robotiq Hand-E over Modbus RTU (serial RS-485 or RTU-over-TCP), plus a simulated Hand-E
Modbus device for tests and demos. pymodbus/pyserial are imported only when a link opens
(extra `robotiq`)."""

from unsnap.robots.robotiq.calibration import HandECalibration
from unsnap.robots.robotiq.config import HandECalibrationConfig, HandEConfig
from unsnap.robots.robotiq.hande import HandE
from unsnap.robots.robotiq.registers import HandECommand, HandEStatus
from unsnap.robots.robotiq.sim_model import HandESimModel

__all__ = [
    "HandE",
    "HandECalibration",
    "HandECalibrationConfig",
    "HandECommand",
    "HandEConfig",
    "HandESimModel",
    "HandEStatus",
]
