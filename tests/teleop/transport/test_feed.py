"""Robot state for viewers: read from the simulated cell at its own rate, round-tripped."""

import numpy as np
import pytest

from unsnap.robots.sim.cell import CellConfig
from unsnap.robots.sim.sim import SimCell
from unsnap.teleop.transport.bus import MemoryBus
from unsnap.teleop.transport.channels import Inbox
from unsnap.teleop.transport.feed import ControllerFeed, robot_state
from unsnap.teleop.transport.messages import ROBOT_STATE


def test_robot_state_is_published_at_the_state_rate_from_the_cell():
    cell = SimCell(CellConfig(seed=0))
    bus = MemoryBus()
    feed = ControllerFeed(bus, "unsnap/t", state_rate=20.0)
    states = Inbox(bus, "unsnap/t/state", ROBOT_STATE)
    feed.attach(cell)
    cell.run_for(0.5)
    assert bus.sent["unsnap/t/state"] == 10  # at 0, 50, ..., 450 ms
    got = states.latest().value
    want = robot_state(cell)
    assert set(got.arms) == set(cell.arms) == set(got.grippers)
    for name in cell.arms:
        assert got.arms[name].q.shape == (7,)
        np.testing.assert_allclose(got.T_world_tcp[name], want.T_world_tcp[name], atol=0.01)
        assert 0.0 <= got.grippers[name].width <= 0.051
    assert got.t == pytest.approx(0.45)
