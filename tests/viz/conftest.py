"""Fixtures of the viewer tests."""

from __future__ import annotations

import socket

import pytest

from unsnap.robots.sim.cell import CellConfig, condenser_boxes
from unsnap.robots.sim.sim import SimCell


def box_cell() -> SimCell:
    """The cell with the appliance as two boxes, "housing" and "cover" (simple geoms)."""
    bodies, welds = condenser_boxes()
    return SimCell(CellConfig(bodies=bodies, welds=welds))


@pytest.fixture(scope="module")
def cell() -> SimCell:
    return box_cell()


@pytest.fixture()
def free_port() -> int:
    """A free loopback TCP port."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
