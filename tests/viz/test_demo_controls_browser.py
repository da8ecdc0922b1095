"""`unsnap demo`'s viewer in a real browser (Debian's chromium through Playwright, never a
browser download): the session runs as the demo runs it (`SessionViewer.run` in its own
thread, as fast as it goes), the page's Pause stops the session time it shows and the
simulation (the arms hold exactly), Resume lets it go on, and at the end the page shows the
result banner and the "Session ended" window. The stiffness slider's field sets the pulling
arm's K (read back from its controller and from the next Ticks). Screenshots go to $UNSNAP_TEST_ARTIFACTS/viz
when set."""

from __future__ import annotations

import re
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.viz.browser import BROWSER_MARKS, artifacts, builtin_session_viewer, viewer_page

pytestmark = BROWSER_MARKS

T_SHOWN = re.compile(r"t = (\d+\.\d+) s")


def _shown_time(page: Any) -> float | None:
    m = T_SHOWN.search(page.inner_text("body"))
    return float(m.group(1)) if m else None


def test_pause_resume_and_the_result_banner_in_the_browser(free_port: int, tmp_path: Path) -> None:
    from unsnap.viz import EStop

    out = artifacts(tmp_path)
    session, viewer, bridge = builtin_session_viewer(free_port, pausable=True)
    # Until the pause, the session goes no faster than `pace` x real time, so that a click
    # on a loaded machine lands mid-run (the demo itself runs flat out).
    pace = {"x": 0.2}
    wall: dict[str, float] = {}

    def paced(tick: Any) -> None:  # subscribed after the bridge: runs after its handler
        if pace["x"] > 0:
            w0 = wall.setdefault("t0", time.monotonic() - tick.t / pace["x"])
            ahead = w0 + tick.t / pace["x"] - time.monotonic()
            if ahead > 0.002:
                time.sleep(ahead)

    session.subscribe(paced)
    first = bridge.frame()
    viewer.submit(first)
    assert viewer.wait_drawn(first, timeout=20.0)
    go = threading.Event()
    done: dict[str, Any] = {}

    def drive() -> None:
        go.wait()
        try:
            done["result"] = bridge.run(linger=0.0)[1]
        except BaseException as e:  # surfaced by the test
            done["error"] = e

    thread = threading.Thread(target=drive, name="demo", daemon=True)
    thread.start()
    try:
        with viewer_page(viewer.url, height=650) as page:
            page.get_by_text("fixation approach", exact=True).first.wait_for(timeout=60_000)
            assert page.get_by_role("button", name="Pause").is_visible()
            assert not page.get_by_role("button", name="Resume").is_visible()
            go.set()
            t_go = time.perf_counter()

            # Pause: the page says PAUSED, and the time it shows stands still.
            page.get_by_role("button", name="Pause").click(force=True)
            t_click = time.perf_counter() - t_go
            page.get_by_text("PAUSED").first.wait_for(timeout=60_000)
            t_seen = time.perf_counter() - t_go
            assert bridge.paused and "error" not in done
            t_paused, q_paused = session.t, session.cell.data.qpos.copy()
            shown = _shown_time(page)
            assert shown is not None and shown == pytest.approx(t_paused, abs=0.006)
            for _ in range(4):  # about 2 s of the page's own redraws
                page.wait_for_timeout(500)
                assert _shown_time(page) == shown
            assert session.t == t_paused
            joint_change = float(np.abs(session.cell.data.qpos - q_paused).max())
            assert joint_change < 1e-4  # nothing stepped: the arms hold
            page.screenshot(path=str(out / "demo_paused.png"))

            # The stiffness slider's number field: the pulling arm's K follows, paused too.
            arm = session.config.disassembly_arm
            fields = page.locator("input:not([type=hidden])")  # the slider's own is hidden
            values = page.evaluate(
                "() => [...document.querySelectorAll('input:not([type=hidden])')].map(e => e.value)"
            )
            k_field = fields.nth(values.index("2000"))
            k_field.fill("3000")
            k_field.press("Enter")
            # the bridge writes its note after it gave the arm the gains: wait for the note
            page.get_by_text(re.compile(r"K 3000 N/m")).first.wait_for(timeout=300_000)
            assert session.controllers[arm].admittance.gains[2][0] == 3000.0
            assert bridge.impedance_changes[-1].stiffness[:3] == (3000.0,) * 3
            assert session.t == t_paused  # still paused
            # the next Ticks report the new K (subscribed while the session thread waits)
            next_k: list[float] = []
            session.subscribe(lambda tk: next_k.append(float(tk.arms[arm].gains[2][0])))

            # Resume: the time moves on, and at the end the banner gives the result.
            pace["x"] = 0.0  # flat out from here, as the demo runs
            page.get_by_role("button", name="Resume").click(force=True)
            thread.join(timeout=300.0)
            assert not thread.is_alive(), "the session never ended"
            assert "error" not in done, done.get("error")
            result = done["result"]
            assert session.t > t_paused
            assert next_k and next_k[0] == 3000.0  # the first Tick after the change has it
            verdict = "SUCCESS" if result.success else "FAILED"
            page.get_by_text("Session ended").first.wait_for(timeout=60_000)
            page.get_by_text(re.compile(verdict)).first.wait_for(timeout=60_000)
            shown_end = _shown_time(page)
            assert shown_end is not None and shown_end > shown
            page.screenshot(path=str(out / "demo_ended.png"))
        print(
            f"Pause clicked {t_click:.1f} s after the start, PAUSED shown at {t_seen:.1f} s; "
            f"paused at t = {t_paused:.2f} s (shown {shown:.2f} s, joints moved "
            f"{joint_change:.1e} rad while paused); ended {verdict} at {session.t:.2f} s"
        )
    finally:
        go.set()
        if thread.is_alive():  # a failed check: stop the session, paused or not
            viewer.commands.put(EStop())
            thread.join(timeout=60.0)
        viewer.close()
