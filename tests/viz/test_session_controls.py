"""The session viewer's controls without a browser: a real session (`build_session`) and a
headless `Viewer`; the operator plays through `MemoryGui.click` / `change`, which call the
same callbacks the page's widgets do, and the session's own ticks handle the commands.

No test waits for wall-clock time to order anything: a paused session is waited for by
polling what it shows, with generous timeouts."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.session import Session
from unsnap.teleop.session_config import SessionConfig
from unsnap.viz import ImpedanceParams, SetImpedance, Viewer
from unsnap.viz.controls import ENDED, ENDED_TITLE, IMPEDANCE_RANGE
from unsnap.viz.hud import RESULT
from unsnap.viz.memory import MemoryGui
from unsnap.viz.session_viewer import RESET_NOTE, SessionViewer

pytestmark = pytest.mark.slow

TIMEOUT = 120.0  # [s] generous: the test machine is small and busy


def _session(timeout: float = 30.0, **cfg: Any) -> Session:
    return build_session(SessionConfig(timeout=timeout, **cfg), seed=1)


def _bridge(session: Session, **kw: Any) -> tuple[SessionViewer, MemoryGui]:
    viewer = Viewer(session.cell.model, headless=True)
    assert isinstance(viewer.gui, MemoryGui)
    bridge = SessionViewer(session, viewer, **kw)
    bridge.attach()
    return bridge, viewer.gui


def _visible(gui: MemoryGui, key: str) -> bool:
    return bool(gui[key].props.get("visible", True))


def _wait(cond: Callable[[], bool], what: str, timeout: float = TIMEOUT) -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.01)


class _Ticker:
    """Ticks a session `n` times in a thread (the session thread of a driver)."""

    def __init__(self, session: Session, n: int) -> None:
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._run, args=(session, n), daemon=True)
        self.thread.start()

    def _run(self, session: Session, n: int) -> None:
        try:
            for _ in range(n):
                session.tick()
        except BaseException as e:
            self.error = e

    def join(self) -> None:
        self.thread.join(TIMEOUT)
        assert not self.thread.is_alive(), "the session thread never finished"
        assert self.error is None, self.error


@pytest.fixture(scope="module")
def running() -> tuple[SessionViewer, MemoryGui]:
    """One demo-like bridge (pause, reset, sliders), its session ticked a little."""
    session = _session()
    bridge, gui = _bridge(session, pausable=True, rebuild=lambda: _session(timeout=0.1))
    for _ in range(20):
        session.tick()
    return bridge, gui


def test_the_demo_shows_the_controls_it_handles_and_not_the_active_arm(running) -> None:
    _, gui = running
    for key in (
        "controls/estop",
        "controls/pause",
        "controls/reset",
        "impedance/stiffness",
        "impedance/mass",
        "impedance/damping_ratio",
    ):
        assert _visible(gui, key), key
    assert not _visible(gui, "controls/arm")  # the phase decides the arm
    assert not _visible(gui, "controls/start")  # Resume shows only while paused


class _NoCamera:
    snapshot = None  # no camera image yet


def _teleop_bridge(session: Session) -> tuple[SessionViewer, MemoryGui]:
    """The bridge `unsnap teleop` makes (teleop_cli.camera_session_viewer)."""
    from unsnap.teleop.teleop_cli import camera_session_viewer

    viewer = Viewer(session.cell.model, headless=True)
    assert isinstance(viewer.gui, MemoryGui)
    bridge = camera_session_viewer(
        session, viewer, _NoCamera(), rebuild=lambda: _session(timeout=0.1)
    )
    bridge.attach()
    return bridge, viewer.gui


def test_teleop_and_view_show_only_what_works_there() -> None:
    session = _session()
    _, gui = _teleop_bridge(session)  # paced by the wall clock: Pause holds the arms
    for key in ("controls/estop", "controls/pause", "controls/reset", "impedance/stiffness"):
        assert _visible(gui, key), key
    for key in ("controls/start", "controls/arm"):
        assert not _visible(gui, key), key
    baseline = build_session(SessionConfig(timeout=30.0, hybrid=False, dual_arm=False), seed=1)
    _, gui = _bridge(baseline, pausable=True)  # position control: no admittance to tune
    assert not _visible(gui, "impedance/stiffness") and _visible(gui, "controls/pause")
    view = Viewer(None, headless=True, arms=("left", "right"))
    view.controls.show(())  # `unsnap view`: no session
    assert isinstance(view.gui, MemoryGui)
    assert not any(
        _visible(view.gui, k) for k in view.gui.widgets if k.startswith(("controls/", "impedance/"))
    )


def test_pause_stops_session_time_and_holds_the_arms_until_resume(running) -> None:
    bridge, gui = running
    s = bridge.session
    gui.click("controls/pause")
    ticker = _Ticker(s, 50)
    # The next tick handles the click at its end and then waits in its callback.
    _wait(lambda: bridge.paused, "pause")
    t, q = s.t, s.cell.data.qpos.copy()
    ticker.thread.join(0.5)  # it stays paused however long it waits
    assert ticker.thread.is_alive()
    assert s.t == t
    np.testing.assert_array_equal(s.cell.data.qpos, q)  # nothing stepped: the arms hold
    gui.click("controls/start")  # Resume
    ticker.join()
    assert s.t > t and not bridge.paused


def test_the_stiffness_slider_sets_the_pulling_arms_admittance_and_is_recorded(running) -> None:
    bridge, gui = running
    s = bridge.session
    arm = s.config.disassembly_arm
    gui.change("impedance/stiffness", 3000.0)
    gui.change("impedance/mass", 12.0)
    s.tick()
    M, D, K = s.controllers[arm].admittance.gains
    np.testing.assert_allclose(K[:3], 3000.0)
    np.testing.assert_allclose(M[:3], 12.0)
    zeta = gui.value("impedance/damping_ratio")
    np.testing.assert_allclose(D[:3], 2 * zeta * np.sqrt(3000.0 * 12.0))
    last = bridge.impedance_changes[-1]
    assert last.arm == arm and last.stiffness[:3] == (3000.0,) * 3 and last.mass[0] == 12.0
    assert 0.0 < last.t <= s.t
    assert any("3000 N/m" in n for n in bridge.frame().notes)
    assert "3000 N/m" in gui["impedance/note"].props["content"]


def test_an_out_of_range_gain_is_clamped_with_a_note_never_applied(running) -> None:
    bridge, gui = running
    s = bridge.session
    arm = s.config.disassembly_arm
    hi = IMPEDANCE_RANGE["stiffness"][1]
    bridge.viewer.commands.put(SetImpedance(ImpedanceParams(stiffness=9000.0, mass=1.0)))
    s.tick()
    M, _, K = s.controllers[arm].admittance.gains
    assert K[0] == hi and M[0] == IMPEDANCE_RANGE["mass"][0]
    note = gui["impedance/note"].props["content"]
    assert "stiffness 9000 is outside" in note and f"{hi:g} applied" in note
    assert gui.value("impedance/stiffness") == hi  # the slider shows what runs


def test_teleops_pause_holds_the_session_which_goes_on_ticking_until_resume() -> None:
    s = _session()
    bridge, gui = _teleop_bridge(s)
    for _ in range(20):
        s.tick()
    gui.click("controls/pause")
    s.tick()  # handled at the end of this tick: the session holds from the next one
    assert s.paused and not bridge.paused  # the session's own pause, not a wait
    t, q = s.t, s.cell.data.qpos.copy()
    ticks = [s.tick() for _ in range(10)]  # it goes on ticking, holding (a paced driver)
    assert all(tk is not None and tk.paused and tk.t == t for tk in ticks)
    np.testing.assert_array_equal(s.cell.data.qpos, q)
    bridge.viewer.update(bridge.frame())  # what the viewer's thread draws
    assert _visible(gui, "controls/start") and not _visible(gui, "controls/pause")  # Resume
    gui.click("controls/start")
    for _ in range(10):
        last = s.tick()
    assert last is not None and not last.paused and s.t > t and not bridge.frame().paused


def test_estop_while_paused_ends_the_session() -> None:
    session = _session()
    bridge, gui = _bridge(session, pausable=True)
    session.tick()
    gui.click("controls/pause")
    ticker = _Ticker(session, 5)
    _wait(lambda: bridge.paused, "pause")
    gui.click("controls/estop")
    ticker.join()
    assert session.phase is Phase.FAILED and session.log.failure is Failure.ESTOP


def test_reset_starts_a_new_session_and_the_end_shows_the_banner() -> None:
    first = _session()
    made: list[Session] = []

    def again() -> Session:
        made.append(_session(timeout=0.05))
        return made[-1]

    bridge, gui = _bridge(first, pausable=True, rebuild=again)
    bridge.viewer.update(bridge.frame())  # drawn once running: no end window yet
    assert ENDED not in gui.modals
    gui.change("impedance/stiffness", 1500.0)
    first.tick()
    gui.click("controls/reset")
    ended: list[Session] = []
    session, result = bridge.run(linger=0.0, on_end=lambda s, r: ended.append(s))
    assert ended == [session]  # the reset session did not end by itself
    assert first.phase is Phase.FAILED and first.log.transitions[-1].note == RESET_NOTE
    assert made and session is made[0] and bridge.session is session
    assert session.seed == first.seed  # the same run again
    # The new session runs its controller's own gains; the sliders say so.
    arm = session.config.disassembly_arm
    K = session.controllers[arm].admittance.gains[2]
    assert K[0] != 1500.0
    assert gui.value("impedance/stiffness") == pytest.approx(K[0])
    # It timed out (0.05 s): the banner and the window over the page say so.
    assert result.failure is Failure.TIMEOUT
    frame = bridge.frame()
    assert (
        frame.result is not None and frame.result.startswith("FAILED") and "timeout" in frame.result
    )
    bridge.viewer.update(frame)
    assert _visible(gui, RESULT) and "✘ FAILED" in gui[RESULT].props["content"]
    title, text = gui.modals[ENDED]
    assert title == ENDED_TITLE and "timeout" in text and "Connecting" in text
    assert set(gui.modal_buttons[ENDED]) == {"Reset", "Close"}
    for key in ("controls/pause", "controls/start", "controls/estop", "impedance/stiffness"):
        assert not _visible(gui, key), key  # nothing left to pause, stop or tune
    assert _visible(gui, "controls/reset")
    gui.click_modal(ENDED, "Close")
    assert ENDED not in gui.modals


def test_reset_from_the_end_window_runs_the_session_again_while_the_viewer_lingers() -> None:
    made: list[Session] = []

    def again() -> Session:
        made.append(_session(timeout=0.05))
        return made[-1]

    first = _session(timeout=0.05)
    bridge, gui = _bridge(first, rebuild=again)
    viewer = bridge.viewer
    clicked = threading.Event()

    def operator() -> None:  # the page: sees the end window, presses its Reset
        _wait(lambda: first.phase.terminal, "the first session's end", timeout=10.0)
        viewer.update(bridge.frame())
        gui.click_modal(ENDED, "Reset")
        clicked.set()

    threading.Thread(target=operator, daemon=True).start()
    # The first session's linger ends at the Reset; the second's runs out (10 s).
    session, result = bridge.run(linger=10.0)
    assert clicked.is_set() and len(made) == 1 and session is made[0]
    assert result.failure is Failure.TIMEOUT and session.phase.terminal


def test_reachability_counts_are_notes_not_warnings(running) -> None:
    bridge, _ = running
    frame = bridge.frame()
    assert any("candidates reachable" in n for n in frame.notes)
    assert not any("candidates reachable" in w for w in frame.warnings)
    assert frame.result is None  # still running: no banner
