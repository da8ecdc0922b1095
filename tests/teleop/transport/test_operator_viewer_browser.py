"""`unsnap operator --viewer` + `unsnap controller` as two processes on loopback, and the
operator's page in Debian's chromium (Playwright, never a browser download): the page shows
the controller's grasp candidates, then its release arrows, and the arms moving (a TCP the
HUD gives moves, and so do the canvas's pixels where the arms are drawn), all drawn
from the Tick records the controller sends; the page's Pause holds the controller's session
(the time shown stands still) and Resume lets it go on; its E-STOP stops the controller's
session, and the banner says so.

The test waits on what the page and the processes show (markers), never on wall-clock time
bounds; the limits only stop a hung run. Screenshots go to $UNSNAP_TEST_ARTIFACTS/viz."""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tests.viz.browser import BROWSER_MARKS, artifacts, viewer_page

from .ports import free_port
from .procs import start, stop, wait_line

pytestmark = BROWSER_MARKS
pytest.importorskip("zenoh", reason="eclipse-zenoh (extra `zenoh`) not installed")

NS = "unsnap/view"
TCP = re.compile(r"TCP \((-?\d+), (-?\d+), (-?\d+)\) mm")
LIMIT_MS = 600_000  # only stops a hung run


def _text(page: Any) -> str:
    return str(page.inner_text("body"))


T_SHOWN = re.compile(r"t = (\d+\.\d+) s")


def _shown_time(page: Any) -> float | None:
    m = T_SHOWN.search(_text(page))
    return float(m[1]) if m else None


def _tcps(page: Any) -> np.ndarray | None:
    """(2, 3) the TCPs the HUD shows [mm], left then right; None before it shows both."""
    found = TCP.findall(_text(page))
    return None if len(found) != 2 else np.array(found, dtype=float)


def _wait(page: Any, cond: Any, what: str, limit_s: float = LIMIT_MS / 1000) -> Any:
    end = time.monotonic() + limit_s
    while True:
        got = cond()
        if got is not None and got is not False:
            return got
        if time.monotonic() > end:
            raise AssertionError(f"the page never showed {what}:\n{_text(page)}")
        page.wait_for_timeout(200)


def test_the_operator_page_shows_candidates_arrows_and_moving_arms(tmp_path: Path) -> None:
    out = artifacts(tmp_path)
    ep = f"tcp/127.0.0.1:{free_port()}"
    port = free_port()
    clog, olog = tmp_path / "ctrl.log", tmp_path / "op.log"
    ctrl = start(
        "controller",
        *("--listen", ep, "--namespace", NS, "--timeout", "60", "--wait-operator", "300"),
        *("--lost-timeout", "30", "--pace", "0.1"),  # slow motion: the page keeps up
        # chromium's software rendering and the operator share two busy cores: a command a
        # second late is load, not a lost link (staleness is tested in test_remote_session)
        *("--max-age", "2", "--max-lag", "2", "--json", str(tmp_path / "report.json")),
        log=clog,
    )
    op = start(
        "operator",
        *("--connect", ep, "--namespace", NS, "--connect-timeout", "120", "--seed", "0"),
        *("--first-view-timeout", "300", "--viewer", "--port", str(port), "--linger", "300"),
        *("--wait-viewer", "600"),  # the simulated operator starts once the page is open
        log=olog,
    )
    try:
        m, _ = wait_line(olog, r"viewer: (http://\S+)", op)
        with viewer_page(m[1], height=700) as page:
            page.get_by_text(re.compile(r"\d+ grasp candidates")).first.wait_for(timeout=LIMIT_MS)
            first = _wait(page, lambda: _tcps(page), "the arms' TCPs")
            clip = {"x": 0, "y": 0, "width": 360, "height": 700}  # the arms, not the HUD
            shot0 = page.screenshot(clip=clip)
            page.screenshot(path=str(out / "operator_candidates.png"))
            moved = _wait(
                page,
                lambda: (
                    (tcp := _tcps(page)) is not None
                    and float(np.linalg.norm(tcp - first, axis=1).max()) > 20.0
                    and tcp
                ),
                "an arm moving 20 mm",
            )
            shot1 = page.screenshot(clip=clip)
            assert shot1 != shot0  # the drawn arm moved with it
            # The page's Pause holds the controller's session: the time it shows stands
            # still (over a few of the page's redraws); Resume lets it go on.
            assert not page.get_by_role("button", name="Reset").is_visible()
            page.get_by_role("button", name="Pause").click(force=True, timeout=LIMIT_MS)
            page.get_by_text("PAUSED").first.wait_for(timeout=LIMIT_MS)
            page.get_by_role("button", name="Resume").wait_for(timeout=LIMIT_MS)
            held = _shown_time(page)
            assert held is not None
            for _ in range(4):
                page.wait_for_timeout(500)
                assert _shown_time(page) == held
            page.screenshot(path=str(out / "operator_paused.png"))
            page.get_by_role("button", name="Resume").click(force=True)
            _wait(page, lambda: (t := _shown_time(page)) is not None and t > held, "time again")
            page.get_by_text(re.compile(r"release arrow")).first.wait_for(timeout=LIMIT_MS)
            page.screenshot(path=str(out / "operator_arrows.png"))
            # The station's E-STOP stops the controller's session.
            page.get_by_role("button", name="E-STOP").click(force=True)
            verdict = _wait(
                page, lambda: re.search(r"FAILED[^\n]*operator e-stop", _text(page)), "the e-stop"
            )
            page.screenshot(path=str(out / "operator_ended.png"))
        code = ctrl.wait(300)
    finally:
        stop(op)
        stop(ctrl)
    report = clog.read_text()
    feed = re.search(r"tick feed to the viewer[^\n]*", report)
    print(
        f"TCPs {first.tolist()} -> {moved.tolist()} mm; banner {verdict[0]!r}; controller exit {code}; "
        f"{feed[0] if feed else 'no tick feed line'}"
    )
    assert code == 1 and "phase failed (operator e-stop)" in report, report
    notes = json.loads((tmp_path / "report.json").read_text())["notes"]
    assert any("operator station E-STOP" in n for n in notes), notes
    assert any("paused from the operator station" in n for n in notes), notes
    assert any("resumed from the operator station" in n for n in notes), notes
    assert feed is not None, report
    rate = re.search(r"(\d+)/s, (\d+) kB/s", feed[0])
    assert rate is not None and int(rate[1]) <= 30, feed[0]
