"""A simulated Hand-E on a real Modbus RTU bus: a pymodbus server (its own thread and event
loop) holding the register map, with `HandESimModel` behind it. Reach it over loopback TCP
(RTU framing, as through a serial-to-Ethernet converter) or over a serial device such as
one end of a `PtyPair`. Frames, CRCs and exception responses are pymodbus's own.

    with SimulatedHandE() as sim:                      # TCP on 127.0.0.1, a free port
        cfg = HandEConfig(transport="tcp", host="127.0.0.1", port=sim.port)
"""

from __future__ import annotations

import asyncio
import logging
import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import Any

from unsnap.errors import HardwareError
from unsnap.robots.robotiq.link import TracePacket, import_pymodbus
from unsnap.robots.robotiq.registers import (
    DEFAULT_SLAVE_ID,
    INPUT_ADDRESS,
    N_REGISTERS,
    OUTPUT_ADDRESS,
)
from unsnap.robots.robotiq.sim_model import HandESimModel

log = logging.getLogger(__name__)


class SimulatedHandE:
    """transport "tcp" (RTU frames over TCP: host, port; port 0 picks a free one, see
    `.port`), "modbus_tcp" (Modbus TCP framing, like a gateway) or "serial" (serial_device,
    baudrate). Requests for another slave id go unanswered, as on RS-485.
    World-side methods (`place_object`, `inject_fault`, ...) are thread-safe."""

    def __init__(
        self,
        model: HandESimModel | None = None,
        *,
        transport: str = "tcp",
        host: str = "127.0.0.1",
        port: int = 0,
        serial_device: str | None = None,
        baudrate: int = 115200,
        slave_id: int = DEFAULT_SLAVE_ID,
        trace_packet: TracePacket | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        if transport not in ("tcp", "modbus_tcp", "serial"):
            raise ValueError(
                f"transport must be 'tcp', 'modbus_tcp' or 'serial', got {transport!r}"
            )
        if transport == "serial" and not serial_device:
            raise ValueError("transport 'serial' needs serial_device")
        self.model = model or HandESimModel(t0=clock())
        self.transport = transport
        self.host = host
        self.port = port
        self.serial_device = serial_device
        self.baudrate = baudrate
        self.slave_id = slave_id
        self._trace = trace_packet
        self._clock = clock
        self._lock = threading.Lock()
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: Any = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._error: BaseException | None = None
        self._requests = 0

    # ------------------------------------------------------------------ lifecycle

    def start(self, timeout: float = 5.0) -> SimulatedHandE:
        import_pymodbus()
        self._thread = threading.Thread(target=self._run, name="sim-hande", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout) or self._error is not None:
            self.stop()
            raise HardwareError(f"simulated Hand-E did not start: {self._error}")
        log.info("simulated Hand-E listening on %s", self.address)
        return self

    def stop(self) -> None:
        loop, server = self._loop, self._server
        if loop is not None and server is not None and loop.is_running():
            asyncio.run_coroutine_threadsafe(server.shutdown(), loop)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None

    def __enter__(self) -> SimulatedHandE:
        return self.start()

    def __exit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()

    @property
    def address(self) -> str:
        if self.transport != "serial":
            return f"{self.transport}://{self.host}:{self.port}"
        return f"{self.serial_device} @ {self.baudrate}"

    # ------------------------------------------------------------------ world side

    def place_object(self, width: float, *, inside: bool = False) -> None:
        """Put an object of `width` [m] between the fingers."""
        with self._lock:
            self.model.place_object(width, inside=inside)

    def remove_object(self) -> None:
        with self._lock:
            self.model.remove_object(self._clock())

    def inject_fault(self, code: int) -> None:
        with self._lock:
            self.model.inject_fault(code, self._clock())

    def clear_fault(self) -> None:
        with self._lock:
            self.model.clear_fault(self._clock())

    @property
    def width(self) -> float:
        """True opening between the pads now [m]."""
        with self._lock:
            self.model.update(self._clock())
            return self.model.width

    @property
    def requests(self) -> int:
        """Modbus transactions served so far (an FC23 write+read counts once)."""
        with self._lock:
            return self._requests

    # ------------------------------------------------------------------ server

    async def _action(
        self,
        function_code: int,
        start_address: int,
        address: int,
        count: int,
        registers: list[int],
        set_values: list[int] | list[bool] | None,
    ) -> None:
        # Called by pymodbus on every access, before a write lands: keep the model in step
        # and refresh the input registers in place so the reply carries the new state.
        with self._lock:
            now = self._clock()
            if not (function_code == 23 and set_values is None):
                self._requests += 1
            if set_values is not None and OUTPUT_ADDRESS <= address < OUTPUT_ADDRESS + N_REGISTERS:
                self.model.write_registers(
                    address - OUTPUT_ADDRESS, [int(v) for v in set_values], now
                )
            elif set_values is None and address + count > INPUT_ADDRESS:
                i0 = INPUT_ADDRESS - start_address
                registers[i0 : i0 + N_REGISTERS] = self.model.read_registers(now)
        return None

    def _device(self) -> Any:
        from pymodbus.simulator import DataType, SimData, SimDevice

        return SimDevice(
            self.slave_id,
            simdata=[
                SimData(OUTPUT_ADDRESS, count=N_REGISTERS, datatype=DataType.REGISTERS),
                SimData(
                    INPUT_ADDRESS, count=N_REGISTERS, datatype=DataType.REGISTERS, readonly=True
                ),
            ],
            action=self._action,
        )

    def _run(self) -> None:
        from pymodbus import FramerType
        from pymodbus.server import ModbusSerialServer, ModbusTcpServer

        loop = asyncio.new_event_loop()
        self._loop = loop
        asyncio.set_event_loop(loop)

        async def main() -> None:
            device = self._device()
            if self.transport != "serial":
                server: Any = ModbusTcpServer(
                    device,
                    framer=FramerType.RTU if self.transport == "tcp" else FramerType.SOCKET,
                    address=(self.host, self.port),
                    ignore_missing_devices=True,
                    trace_packet=self._trace,
                )
            else:
                server = ModbusSerialServer(
                    device,
                    framer=FramerType.RTU,
                    port=str(self.serial_device),
                    baudrate=self.baudrate,
                    bytesize=8,
                    parity="N",
                    stopbits=1,
                    ignore_missing_devices=True,
                    trace_packet=self._trace,
                )
            self._server = server
            await server.serve_forever(background=True)
            if self.transport != "serial" and server.transport is not None:
                self.port = int(server.transport.sockets[0].getsockname()[1])
            self._ready.set()
            await server.serving

        try:
            loop.run_until_complete(main())
        except BaseException as exc:  # reported to start()
            self._error = exc
            self._ready.set()
        finally:
            loop.close()
