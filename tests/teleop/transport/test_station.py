"""The operator station answers each view with its local operator source's command; through
the link the controller gets exactly what a local operator would have said."""

import threading

import numpy as np
import pytest

from unsnap.teleop.operator import SimulatedOperator
from unsnap.teleop.phases import Phase
from unsnap.teleop.transport.bus import MemoryBus
from unsnap.teleop.transport.errors import PeerUnreachableError
from unsnap.teleop.transport.remote_operator import RemoteOperator
from unsnap.teleop.transport.station import OperatorStation

from .helpers import view

NS = "unsnap/test"


def test_remote_commands_equal_a_local_operators_on_the_same_views():
    bus = MemoryBus()
    remote = RemoteOperator(bus, namespace=NS, realtime=False)
    station = OperatorStation(bus, SimulatedOperator(seed=5), namespace=NS)
    local = SimulatedOperator(seed=5)
    got, want = [], []
    for k in range(200):  # 2 s of 10 ms ticks; views at 50 Hz
        t = 0.01 * k
        v = view(t, phase=Phase.DISASSEMBLY_APPROACH)
        remote.act(v)
        answered = station.step(0.0)
        if answered is not None:
            want.append(local.act(answered.value))
            got.append(remote.commands.latest().value)
    assert len(got) == 100
    for g, w in zip(got, want, strict=True):
        assert g.t == w.t and g.grip_closed == w.grip_closed and g.arm == w.arm
        if w.T_world_target is None:
            assert g.T_world_target is None
        else:
            np.testing.assert_array_equal(g.T_world_target, w.T_world_target)
    assert sum(c.T_world_target is not None for c in got) > 90


def test_station_stops_when_the_session_ends():
    bus = MemoryBus()
    remote = RemoteOperator(bus, namespace=NS, realtime=False)
    station = OperatorStation(bus, SimulatedOperator(seed=1), namespace=NS)
    result = {}
    th = threading.Thread(target=lambda: result.update(r=station.run(first_view_timeout=2.0)))
    th.start()
    remote.act(view(0.0, phase=Phase.PULL))
    assert remote.commands.wait_newer(None, 2.0) is not None  # answered before the next view
    remote.act(view(0.1, phase=Phase.DONE))
    th.join(2.0)
    assert not th.is_alive()
    assert result["r"].ended == "done" and result["r"].commands == 2


def test_station_reports_a_lost_controller_and_a_missing_one():
    bus = MemoryBus()
    remote = RemoteOperator(bus, namespace=NS, realtime=False)
    station = OperatorStation(bus, SimulatedOperator(seed=1), namespace=NS)
    remote.act(view(0.0))
    rep = station.run(first_view_timeout=1.0, lost_timeout=0.2)
    assert rep.ended == "controller lost" and rep.views == 1
    lonely = OperatorStation(MemoryBus(), SimulatedOperator(), namespace=NS)
    with pytest.raises(
        PeerUnreachableError, match=r"no view from the controller on unsnap/test/view within 0.2 s"
    ):
        lonely.run(first_view_timeout=0.2)
