"""What the browser tests share: Debian's chromium, its flags, markers and artifacts."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_FLAGS = [
    "--no-sandbox",
    "--disable-gpu",  # viser's WebGL then runs on SwiftShader; keep the software rasterizer
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]

BROWSER_MARKS = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        not CHROMIUM.exists(), reason="needs Debian's chromium (apt-get install chromium)"
    ),
]


def artifacts(tmp_path: Path) -> Path:
    """Where screenshots go: $UNSNAP_TEST_ARTIFACTS/viz, else the test's temp folder."""
    out = Path(os.environ.get("UNSNAP_TEST_ARTIFACTS", tmp_path)) / "viz"
    out.mkdir(parents=True, exist_ok=True)
    return out


@contextlib.contextmanager
def viewer_page(url: str | None, *, width: int = 900, height: int = 600) -> Iterator[Any]:
    """A chromium page on the viewer at `url`, its 3D canvas there; closed on exit."""
    sync_api = pytest.importorskip("playwright.sync_api")
    assert url is not None, "the viewer serves no page (headless)"
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_FLAGS
        )
        try:
            page = browser.new_page(viewport={"width": width, "height": height})
            page.goto(url)
            page.wait_for_selector("canvas", timeout=60_000)
            yield page
        finally:
            browser.close()


def builtin_session_viewer(port: int, **bridge: Any) -> tuple[Any, Any, Any]:
    """(session, viewer, bridge): a seed-1 session on the built-in unit and its browser
    viewer on `port` at 10 Hz (a light load on a small machine; the HUD needs no more),
    attached through a `SessionViewer` made with `bridge`'s options."""
    from unsnap.assembly.builtin import load_builtin
    from unsnap.teleop.build import build_session
    from unsnap.viz.session_viewer import SessionViewer
    from unsnap.viz.sources import hooks_from_assembly
    from unsnap.viz.viewer import Viewer

    session = build_session(seed=1)
    asm = load_builtin()
    viewer = Viewer(
        session.cell.model,
        hooks=hooks_from_assembly(asm),
        translucent=(asm.target,),
        port=port,
        rate_hz=10.0,
    )
    b = SessionViewer(session, viewer, **bridge)
    b.attach()
    return session, viewer, b
