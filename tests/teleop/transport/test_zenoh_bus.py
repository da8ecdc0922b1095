"""The zenoh bus on loopback in one process: messages flow both ways; an unreachable peer, a
taken port and a missing zenoh install each give a clear error quickly."""

import importlib.util
import sys
import threading
import time

import pytest

from unsnap.errors import MissingDependencyError
from unsnap.teleop.operator import SimulatedOperator
from unsnap.teleop.phases import Phase
from unsnap.teleop.transport.bus import ZenohBus
from unsnap.teleop.transport.config import LinkConfig
from unsnap.teleop.transport.errors import LinkError, PeerUnreachableError
from unsnap.teleop.transport.remote_operator import RemoteOperator
from unsnap.teleop.transport.station import OperatorStation

from .helpers import view
from .ports import free_port

needs_zenoh = pytest.mark.skipif(
    importlib.util.find_spec("zenoh") is None,
    reason="eclipse-zenoh (extra `zenoh`) not installed",
)


def _pair():
    ep = f"tcp/127.0.0.1:{free_port()}"
    ctrl = ZenohBus(LinkConfig(listen=(ep,), namespace="unsnap/zt"))
    op = ZenohBus(LinkConfig(connect=(ep,), namespace="unsnap/zt", connect_timeout=3.0))
    return ctrl, op


@needs_zenoh
def test_views_and_commands_cross_a_loopback_link():
    ctrl, op = _pair()
    try:
        remote = RemoteOperator(ctrl, namespace="unsnap/zt", realtime=True)
        station = OperatorStation(op, SimulatedOperator(seed=2), namespace="unsnap/zt")
        stop = threading.Event()
        th = threading.Thread(target=lambda: station.run(stop=stop, first_view_timeout=5.0))
        th.start()
        assert remote.wait_for_operator(view(0.0, phase=Phase.DISASSEMBLY_APPROACH), 5.0)
        fresh = 0
        for k in range(100):  # 1 s at 100 Hz, paced to the wall clock
            cmd = remote.act(view(0.01 * k, phase=Phase.DISASSEMBLY_APPROACH))
            fresh += not remote.holding
        stop.set()
        th.join(2.0)
        assert fresh >= 95, remote.report()
        assert remote.report()["round_trip"]["n"] >= 40
        assert remote.report()["round_trip"]["median_ms"] < 20.0
        assert cmd.arm == "right"
        assert ctrl.peers() == 1
    finally:
        op.close()
        ctrl.close()


@needs_zenoh
def test_unreachable_peer_fails_within_the_timeout():
    t0 = time.monotonic()
    with pytest.raises(
        PeerUnreachableError, match=r"no zenoh peer answered at tcp/127\.0\.0\.1:\d+ within 0\.5 s"
    ):
        ZenohBus(LinkConfig(connect=(f"tcp/127.0.0.1:{free_port()}",), connect_timeout=0.5))
    assert time.monotonic() - t0 < 3.0


@needs_zenoh
def test_a_taken_listen_port_is_a_link_error():
    ep = f"tcp/127.0.0.1:{free_port()}"
    with (
        ZenohBus(LinkConfig(listen=(ep,))),
        pytest.raises(LinkError, match="Address already in use"),
    ):
        ZenohBus(LinkConfig(listen=(ep,)))


def test_missing_zenoh_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "zenoh", None)
    with pytest.raises(MissingDependencyError, match=r"unsnap\[zenoh\]"):
        ZenohBus(LinkConfig(listen=("tcp/127.0.0.1:7447",)))
