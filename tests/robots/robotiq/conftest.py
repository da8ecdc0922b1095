"""A simulated Hand-E reached over loopback TCP or a pseudo-terminal serial pair."""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest

from unsnap.robots.robotiq.config import HandEConfig
from unsnap.robots.robotiq.pty_pair import PtyPair
from unsnap.robots.robotiq.sim_device import SimulatedHandE
from unsnap.robots.robotiq.sim_model import HandESimModel


@dataclass
class Bench:
    sim: SimulatedHandE
    config: HandEConfig
    frames: list[tuple[bool, bytes]] = field(default_factory=list)

    def trace(self, sending: bool, data: bytes) -> bytes:
        self.frames.append((sending, bytes(data)))
        return data

    def sent(self) -> list[bytes]:
        return [b for s, b in self.frames if s]


def _model() -> HandESimModel:
    import time

    return HandESimModel(activation_time=0.03, t0=time.monotonic())


@pytest.fixture(params=["tcp", "modbus_tcp", "serial"])
def bench(request) -> Iterator[Bench]:
    if request.param != "serial":
        with SimulatedHandE(_model(), transport=request.param) as sim:
            cfg = HandEConfig(transport=request.param, host="127.0.0.1", port=sim.port)
            yield Bench(sim, cfg)
    else:
        with (
            PtyPair() as pair,
            SimulatedHandE(_model(), transport="serial", serial_device=pair.device_a) as sim,
        ):
            yield Bench(sim, HandEConfig(transport="serial", serial_device=pair.device_b))


@pytest.fixture
def tcp_sim() -> Iterator[SimulatedHandE]:
    with SimulatedHandE(_model()) as sim:
        yield sim
