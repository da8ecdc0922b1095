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
