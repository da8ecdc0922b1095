"""What the browser tests share: Debian's chromium, its flags, markers and artifacts."""

from __future__ import annotations

import os
from pathlib import Path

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
