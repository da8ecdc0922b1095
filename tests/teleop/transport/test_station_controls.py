"""The operator station's page controls the controller's session over zenoh on loopback
(two buses, as two processes link): the page shows the controls the controller's TICKs
offer (Pause / Resume, the impedance sliders, E-STOP; never Reset or Active arm), Pause
holds the controller's session (session time stops, the Ticks say paused, the page shows
Resume), the stiffness slider sets the pulling arm's K (the next Ticks report it, the
controller keeps the change, the page's sliders follow), Resume lets it go on.

The test waits on what each side shows (polled with generous limits that only stop a hung
run), never on wall-clock bounds."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from unsnap.assembly.builtin import load_builtin
from unsnap.teleop.build import build_session
from unsnap.teleop.session_config import SessionConfig
from unsnap.teleop.transport.control import CONTROL, ControlListener, ControlRequest
from unsnap.teleop.transport.errors import MessageError
from unsnap.teleop.transport.tick_feed import TickFeed

from .ports import free_port

NS = "unsnap/ctl"
LIMIT_S = 300.0  # only stops a hung run


def _until(cond: Callable[[], Any], what: str, step: Callable[[], Any]) -> Any:
    end = time.monotonic() + LIMIT_S
    while not (got := cond()):
        if time.monotonic() > end:
            raise AssertionError(f"never saw {what}")
        step()
    return got


def _visible(gui: Any, key: str) -> bool:
    return bool(gui[key].props.get("visible", True))


def test_a_control_request_round_trips_and_a_bad_one_names_its_field() -> None:
    from unsnap.teleop.impedance import ImpedanceParams

    want = ControlRequest(1.5, True, ImpedanceParams(stiffness=3000.0))
    assert CONTROL.decode(CONTROL.encode(want))[0] == want
    body = json.loads(CONTROL.encode(ControlRequest(1.5)))
    for impedance, why in ((3, "expected an object"), ({"mass": 1.0}, "stiffness")):
        body["body"]["impedance"] = impedance
        with pytest.raises(MessageError, match=why):
            CONTROL.decode(json.dumps(body).encode())


@pytest.mark.slow  # the session's affordances, the viewer's model, a zenoh link
def test_the_station_page_pauses_and_tunes_the_controllers_session_over_zenoh() -> None:
    pytest.importorskip("zenoh", reason="eclipse-zenoh (extra `zenoh`) not installed")
    from unsnap.robots.sim.cell import CellConfig
    from unsnap.teleop.transport.bus import ZenohBus
    from unsnap.teleop.transport.config import LinkConfig
    from unsnap.viz.memory import MemoryGui
    from unsnap.viz.remote_viewer import RemoteViewer

    ep = f"tcp/127.0.0.1:{free_port()}"
    ctrl = ZenohBus(LinkConfig(listen=(ep,), namespace=NS))
    op = ZenohBus(LinkConfig(connect=(ep,), namespace=NS, connect_timeout=5.0))
    session = build_session(SessionConfig(timeout=60.0), seed=1)
    c = session.config
    arm = c.disassembly_arm
    listener = ControlListener(ctrl, NS, session, tunable=True)
    session.subscribe(
        TickFeed(
            ctrl,
            NS,
            mounts=session.backend.mounts,
            force_limit=c.monitors.mount_force_limit,
            torque_limit=c.monitors.mount_torque_limit,
            controls=listener.controls,
            tuned_arm=arm,
        )
    )
    session.subscribe(listener)
    ticks: list[Any] = []
    session.subscribe(ticks.append)
    remote = RemoteViewer(
        op,
        NS,
        assembly=load_builtin(),
        headless=True,
        mounts=CellConfig().arms,
        estop=True,
        controls=True,
    ).start()
    gui = remote.viewer.gui
    assert isinstance(gui, MemoryGui)
    try:
        # Before a TICK says what the controller handles: E-STOP only.
        assert _visible(gui, "controls/estop") and not _visible(gui, "controls/pause")
        _until(lambda: _visible(gui, "controls/pause"), "Pause on the page", session.tick)
        assert _visible(gui, "impedance/stiffness")
        for key in ("controls/reset", "controls/arm", "controls/start"):
            assert not _visible(gui, key), key
        assert gui.value("impedance/stiffness") == ticks[-1].arms[arm].gains[2][0]

        gui.click("controls/pause")
        assert remote.controls_sent == 1 and remote.asked.paused
        _until(lambda: session.paused, "the controller's session paused", session.tick)
        t_paused = session.t
        for _ in range(20):
            tick = session.tick()
            assert tick is not None and tick.paused and tick.t == t_paused
        viewer = remote.viewer
        _until(lambda: viewer.latest and viewer.latest.paused, "a paused frame", session.tick)
        viewer.update(viewer.latest)  # draw it here (headless: no drawing thread)
        assert _visible(gui, "controls/start") and not _visible(gui, "controls/pause")

        gui.change("impedance/stiffness", 3000.0)  # while paused
        _until(lambda: listener.changes, "the impedance change applied", session.tick)
        tick = session.tick()
        assert tick is not None
        np.testing.assert_array_equal(tick.arms[arm].gains[2][:3], 3000.0)
        change = listener.changes[-1]
        assert change.arm == arm and change.stiffness[:3] == (3000.0,) * 3
        assert change.t == t_paused and any("3000 N/m" in n for n in session.notes)
        shown = remote.frames.frame(session.tick())  # the station's notes: information
        assert any("paused from the operator station" in n for n in shown.notes)
        assert not any("operator station" in w for w in shown.warnings)
        _until(
            lambda: "3000 N/m" in gui["impedance/note"].props["content"], "the note", session.tick
        )

        gui.click("controls/start")
        _until(lambda: not session.paused, "the session resumed", session.tick)
        for _ in range(20):
            tick = session.tick()
        assert tick is not None and not tick.paused and tick.t > t_paused
        np.testing.assert_array_equal(tick.arms[arm].gains[2][:3], 3000.0)
        assert listener.requests >= 3
    finally:
        remote.close()
        op.close()
        ctrl.close()
