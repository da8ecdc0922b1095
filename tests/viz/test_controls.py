"""Operator controls enqueue the right commands, from any thread, without blocking."""

from __future__ import annotations

import threading

import pytest

from unsnap.control.defaults import DEFAULT_DAMPING_RATIO
from unsnap.errors import ConfigError
from unsnap.viz import (
    EStop,
    ImpedanceParams,
    Pause,
    Reset,
    SetImpedance,
    Start,
    SwitchArm,
    Viewer,
)
from unsnap.viz.backend import SceneError
from unsnap.viz.memory import MemoryGui


def _gui(**kw: object) -> tuple[Viewer, MemoryGui]:
    v = Viewer(None, headless=True, arms=("left", "right"), **kw)  # type: ignore[arg-type]
    assert isinstance(v.gui, MemoryGui)
    return v, v.gui


def test_buttons_enqueue_commands_in_order() -> None:
    v, gui = _gui()
    for key in ("start", "pause", "start", "estop", "reset"):
        gui.click(f"controls/{key}")
    cmds = v.commands.drain()
    assert [type(c) for c in cmds] == [Start, Pause, Start, EStop, Reset]
    assert v.commands.drain() == []
    assert gui["controls/estop"].props["color"] == "red"


def test_estop_sets_the_event_until_reset() -> None:
    v, gui = _gui()
    assert not v.commands.estop.is_set()
    gui.click("controls/estop")
    assert v.commands.estop.is_set()
    gui.click("controls/start")  # start does not clear an e-stop
    assert v.commands.estop.is_set()
    gui.click("controls/reset")
    assert not v.commands.estop.is_set()


def test_switch_arm_command_names_the_arm() -> None:
    v, gui = _gui()
    assert gui["controls/arm"].props["options"] == ("left", "right")
    gui.change("controls/arm", "right")
    (cmd,) = v.commands.drain()
    assert isinstance(cmd, SwitchArm) and cmd.arm == "right"


def test_impedance_sliders_send_the_whole_parameter_set() -> None:
    v, gui = _gui(impedance=ImpedanceParams(mass=8.0))
    assert gui.value("impedance/mass") == 8.0
    gui.change("impedance/stiffness", 1500.0)
    gui.change("impedance/rot_damping_ratio", 0.7)
    a, b = v.commands.drain()
    assert isinstance(a, SetImpedance) and isinstance(b, SetImpedance)
    assert a.params == ImpedanceParams(mass=8.0, stiffness=1500.0)
    assert b.params == ImpedanceParams(mass=8.0, stiffness=1500.0, rot_damping_ratio=0.7)
    assert b.params.damping_ratio == DEFAULT_DAMPING_RATIO  # the controller's default
    assert b.params.damping == pytest.approx(2 * DEFAULT_DAMPING_RATIO * (1500.0 * 8.0) ** 0.5)


def test_impedance_is_validated() -> None:
    with pytest.raises(ConfigError, match="stiffness"):
        ImpedanceParams(stiffness=0.0)


def test_clicks_from_many_threads_all_arrive() -> None:
    v, gui = _gui()
    seen: list[object] = []
    v.commands.subscribe(seen.append)

    def press() -> None:
        for _ in range(200):
            gui.click("controls/pause")

    threads = [threading.Thread(target=press) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(v.commands.drain()) == 800 and len(seen) == 800


def test_get_waits_then_gives_up() -> None:
    v, gui = _gui()
    assert v.commands.get(timeout=0.01) is None
    threading.Timer(0.02, lambda: gui.click("controls/start")).start()
    assert isinstance(v.commands.get(timeout=2.0), Start)


def test_unknown_widgets_raise() -> None:
    _, gui = _gui()
    with pytest.raises(SceneError):
        gui.click("controls/launch")
    with pytest.raises(SceneError):
        gui.click("hud/phase")


def test_the_dropdown_follows_the_session_without_sending_commands() -> None:
    from unsnap.viz import ViewerFrame

    v, gui = _gui()
    v.update(ViewerFrame(active_arm="right"))
    assert gui.value("controls/arm") == "right"
    assert v.commands.drain() == []
    v.update(ViewerFrame(active_arm="nobody"))  # unknown arms are not shown
    assert gui.value("controls/arm") == "right"


def test_a_folder_with_nothing_shown_in_it_is_hidden() -> None:
    """The operator station shows E-STOP only: no empty Impedance folder; a view with no
    session shows neither folder."""
    from unsnap.viz.controls import CONTROLS_FOLDER, ESTOP, IMPEDANCE, IMPEDANCE_FOLDER

    v, gui = _gui()
    assert gui[CONTROLS_FOLDER].label == "Controls"
    assert gui["impedance/stiffness"].folder == "Impedance"
    v.controls.show((ESTOP,))
    assert gui[CONTROLS_FOLDER].props["visible"] and gui["controls/estop"].props["visible"]
    assert not gui[IMPEDANCE_FOLDER].props["visible"]
    v.controls.show(())
    assert not gui[CONTROLS_FOLDER].props["visible"]
    assert not gui[IMPEDANCE_FOLDER].props["visible"]
    v.controls.show((IMPEDANCE,))
    assert gui[IMPEDANCE_FOLDER].props["visible"] and not gui[CONTROLS_FOLDER].props["visible"]
