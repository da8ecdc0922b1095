"""The Tick feed to a viewer on the operator station, in one process over a `MemoryBus`: the
controller's session publishes its Ticks decimated to <= 30 Hz of session time, the TICK
message carries the joints exactly, and the station's `RemoteViewer` draws the arms at them
and the candidates of the AFFORDANCES message."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.assembly.builtin import load_builtin
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.teleop.build import build_session
from unsnap.teleop.session_config import SessionConfig
from unsnap.teleop.transport.bus import MemoryBus
from unsnap.teleop.transport.channels import Outbox
from unsnap.teleop.transport.config import TOPIC_AFFORDANCES, topic_key
from unsnap.teleop.transport.errors import MessageError
from unsnap.teleop.transport.messages import AFFORDANCES, affordances
from unsnap.teleop.transport.tick_feed import TICK, RemoteTick, TickFeed

NS = "unsnap/test"


@pytest.mark.slow  # the session's affordances, one second of it, the viewer's model
def test_ticks_reach_the_station_viewer_decimated_and_exact() -> None:
    from unsnap.viz.memory import MemoryScene
    from unsnap.viz.remote_viewer import RemoteViewer

    session = build_session(SessionConfig(timeout=30.0), seed=1)
    cfg = session.config
    bus = MemoryBus()
    feed = session.subscribe(
        TickFeed(
            bus,
            NS,
            mounts=session.backend.mounts,
            force_limit=cfg.monitors.mount_force_limit,
            torque_limit=cfg.monitors.mount_torque_limit,
        )
    )
    remote = RemoteViewer(bus, NS, assembly=load_builtin(), headless=True)
    aff = Outbox(bus, topic_key(NS, TOPIC_AFFORDANCES), AFFORDANCES)
    sent = []
    for _ in range(500):  # 1 s of session time
        tick = session.tick()
        assert tick is not None
        if feed.last_t == tick.t:
            sent.append(tick)
    aff.send(affordances(session.view()))
    # one message per 1/30 s of session time, plus the first
    assert len(sent) == feed.messages and 30 <= feed.messages <= 31
    assert np.all(np.diff([t.t for t in sent]) >= 1 / 30 - 1e-9)
    rep = feed.report()
    print(
        f"tick feed: {rep['messages']} messages, {rep['bytes_per_message']:.0f} B each, "
        f"{rep['bytes_per_s'] / 1000:.1f} kB per s of session time"
    )
    assert rep["bytes_per_message"] < 5000  # no candidates in it: those go apart

    assert remote.step(timeout=0.0)  # the newest TICK: the last one sent
    got = remote.last
    assert isinstance(got, RemoteTick)
    last = sent[-1]
    assert got.tick.t == last.t and got.tick.phase is last.phase
    for name, a in last.arms.items():
        np.testing.assert_array_equal(got.tick.arms[name].q, a.q)  # JSON floats round-trip
        np.testing.assert_array_equal(got.tick.arms[name].T_world_tcp, a.T_world_tcp)
    assert [m.name for m in got.mounts] == session.arm_names
    assert got.tick.truth is None  # the ground truth stays with the controller

    viewer = remote.viewer
    assert viewer is not None and isinstance(viewer.scene, MemoryScene)
    frame = viewer.latest  # the frame handed over; draw it here (headless: no thread)
    assert frame is not None
    viewer.update(frame)
    for m in got.mounts:
        kin = ArmKinematics(T_world_base_from_mount(m.base_pos, m.base_yaw))
        kin.update(last.arms[m.name].q)
        T, _ = viewer.scene.world_pose(f"/robots/{m.name}/gripper")
        np.testing.assert_allclose(T, kin.T_world_ft(), atol=1e-9)
    n = len(session.view().candidates)
    assert n > 0 and len(frame.grasps) == 1 and len(frame.grasps[0]) == n
    assert f"/affordances/grasps/world_{cfg.fixation_arm}/ghosts" in viewer.scene
    remote.close()


def test_a_malformed_tick_is_refused_with_its_field() -> None:
    import json

    good = {
        "schema": TICK.name,
        "version": 1,
        "seq": 0,
        "stamp": 0.0,
        "sender": "x",
        "reply_to": -1,
        "body": {"t": 0.0, "phase": "no such phase"},
    }
    with pytest.raises(MessageError, match="phase"):
        TICK.decode(json.dumps(good).encode())


@pytest.mark.slow  # the session's affordances, the viewer's model
def test_the_station_pages_estop_stops_the_controllers_session() -> None:
    from unsnap.robots.sim.cell import CellConfig
    from unsnap.teleop.phases import Failure, Phase
    from unsnap.teleop.transport.estop import EStopListener
    from unsnap.viz.memory import MemoryGui
    from unsnap.viz.remote_viewer import RemoteViewer

    session = build_session(SessionConfig(timeout=30.0), seed=1)
    bus = MemoryBus()
    listener = session.subscribe(EStopListener(bus, NS, session))
    remote = RemoteViewer(
        bus, NS, assembly=load_builtin(), headless=True, mounts=CellConfig().arms, estop=True
    )
    gui = remote.viewer.gui
    assert isinstance(gui, MemoryGui)
    assert gui["controls/estop"].props.get("visible", True)  # the only control shown
    assert not gui["controls/pause"].props.get("visible", True)
    for _ in range(20):
        session.tick()
    gui.click("controls/estop")  # what the page's button does
    assert remote.estops_sent == 3 and listener.requests == 3
    session.tick()  # the listener sees it at the end of this tick: e-stop
    tick = session.tick()  # and the next one ends the session, every arm holding
    assert tick is not None and tick.phase is Phase.FAILED
    assert session.log.failure is Failure.ESTOP
    assert any("operator station E-STOP" in n for n in session.notes)
    remote.close()
