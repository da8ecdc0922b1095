"""Fixtures of the viewer tests."""

from __future__ import annotations

import socket

import pytest

from unsnap.robots.sim.sim import SimCell


@pytest.fixture(scope="module")
def cell() -> SimCell:
    return SimCell()


@pytest.fixture()
def free_port() -> int:
    """A free loopback TCP port."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])
