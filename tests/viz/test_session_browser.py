"""A real session in a real browser: `build_session` (seed 1) stepped in a background
thread at the wall clock's pace, a viser `Viewer` on a free loopback port fed by
`SessionViewer`, and Debian's chromium driven by Playwright (never a browser download). The
HUD's phase follows the session, and the page's E-STOP ends it as failed (e-stop) with the
arms holding still. Screenshots go to $UNSNAP_TEST_ARTIFACTS/viz when set."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest

from tests.viz.browser import (
    BROWSER_MARKS,
    CHROMIUM,
    CHROMIUM_FLAGS,
    artifacts,
    builtin_session_viewer,
)
from unsnap.teleop.phases import Failure, Phase

pytestmark = BROWSER_MARKS


class _Stepper:
    """Ticks the session from a daemon thread once `go` is set, never faster than `pace`
    times real time. `HOLD_AFTER_S` of session time after the first phase change it pauses
    (`held` set) until `resume`, so a slow page can catch up with a known phase."""

    HOLD_AFTER_S = 0.3  # [s] long enough for a few frames at the viewer's rate

    def __init__(self, session) -> None:
        self.session = session
        self.go = threading.Event()
        self.held = threading.Event()
        self.resume = threading.Event()
        self.stop = threading.Event()
        self.error: BaseException | None = None
        self.pace = 1.0
        self.thread = threading.Thread(target=self._run, name="session", daemon=True)
        self.thread.start()

    def _run(self) -> None:
        s = self.session
        self.go.wait()
        first, changed_at = s.phase, None
        wall = time.monotonic()
        try:
            while not s.phase.terminal and not self.stop.is_set():
                t = s.t
                s.tick()
                if changed_at is None and s.phase is not first:
                    changed_at = s.t
                if (
                    changed_at is not None
                    and not self.held.is_set()
                    and s.t - changed_at >= self.HOLD_AFTER_S
                ):
                    self.held.set()
                    self.resume.wait()
                    wall = time.monotonic()
                wall += (s.t - t) / self.pace
                ahead = wall - time.monotonic()
                if ahead > 0.002:
                    time.sleep(ahead)
                elif ahead < -0.1:
                    wall = time.monotonic()  # fell behind (a slow machine): never catch up
        except BaseException as e:  # surfaced by the test, never lost in the thread
            self.error = e


def _tcps(session) -> np.ndarray:
    return np.array([session.cell.T_world_site(f"{a}/tcp")[:3, 3] for a in session.arm_names])


def test_a_running_session_in_the_browser_advances_and_its_estop_stops_it(
    free_port: int, tmp_path: Path
) -> None:
    sync_api = pytest.importorskip("playwright.sync_api")
    t_start = time.perf_counter()
    out = artifacts(tmp_path)
    session, viewer, bridge = builtin_session_viewer(free_port)
    first = bridge.frame()  # the scene before the first tick
    viewer.submit(first)
    assert viewer.wait_drawn(first, timeout=20.0)
    stepper = _Stepper(session)
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_FLAGS
            )
            try:
                page = browser.new_page(viewport={"width": 900, "height": 600})
                assert viewer.url is not None
                page.goto(viewer.url)
                page.wait_for_selector("canvas", timeout=30_000)
                page.get_by_text("fixation approach", exact=True).first.wait_for(timeout=40_000)
                t_page = time.perf_counter() - t_start

                # Let the session run: the HUD follows it to the next phase.
                stepper.go.set()
                assert stepper.held.wait(40.0), "the session never left its first phase"
                assert stepper.error is None, stepper.error
                shown = session.phase.value
                assert session.phase not in (Phase.FIXATION_APPROACH, Phase.FAILED, Phase.DONE)
                page.get_by_text(shown, exact=True).first.wait_for(timeout=40_000)
                stepper.pace = 0.2  # time for the click on a loaded machine, before "done"
                stepper.resume.set()

                # E-STOP in the page ends the running session: failed, reason e-stop.
                t_click = time.perf_counter()
                # force: skip Playwright's wait for a stable element (slow on SwiftShader)
                page.get_by_role("button", name="E-STOP").click(force=True)
                stepper.thread.join(timeout=20.0)
                assert not stepper.thread.is_alive(), "the session kept running after E-STOP"
                t_stopped = time.perf_counter() - t_click
                assert stepper.error is None, stepper.error
                assert session.phase is Phase.FAILED
                assert session.log.failure is Failure.ESTOP
                assert session.log.transitions[-1].note == Failure.ESTOP.value

                # The bridge sends frames at the viewer's rate, so the terminal tick may not
                # be among them: show the final state and check that the page gets it.
                viewer.submit(bridge.frame())
                page.get_by_text("failed", exact=True).first.wait_for(timeout=20_000)
                page.screenshot(path=str(out / "session_after_estop.png"))
            finally:
                browser.close()
        print(
            f"page showed the session {t_page:.1f} s after the start; HUD moved on to "
            f"{shown!r}; e-stop ended the session {t_stopped:.2f} s after the click"
        )

        # The arms hold: the session sends nothing more and the servos keep the last command.
        goals = [session.cell.arms[a].goal.copy() for a in session.arm_names]
        p0 = _tcps(session)
        for _ in range(250):  # 0.5 s of physics; a finished session's tick does nothing
            session.tick()
            session.cell.step(session.steps_per_tick)
        p_half = _tcps(session)
        session.cell.step(250 * session.steps_per_tick)
        p_end = _tcps(session)
        assert np.abs(p_end - p_half).max() < 5e-4  # at rest
        assert np.abs(p_end - p0).max() < 0.01  # stopped where it was, no motion on
        for a, goal in zip(session.arm_names, goals, strict=True):
            np.testing.assert_array_equal(session.cell.arms[a].goal, goal)  # no new command
        print(f"whole test {time.perf_counter() - t_start:.1f} s")
    finally:
        stepper.stop.set()
        stepper.go.set()
        stepper.thread.join(timeout=10.0)
        viewer.close()
