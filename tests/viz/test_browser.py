"""The viewer in a real browser: Debian's chromium driven by Playwright (never a browser
download). The 3D canvas renders non-blank, the HUD's phase follows the frames, and the
page's E-STOP button reaches the server. Screenshots are saved as test artifacts (to
$UNSNAP_TEST_ARTIFACTS when set)."""

from __future__ import annotations

import io
import time
from pathlib import Path

import numpy as np
import pytest

from tests.viz.browser import BROWSER_MARKS, CHROMIUM, CHROMIUM_FLAGS, artifacts
from tests.viz.conftest import box_cell
from tests.viz.helpers import make_candidates, make_directions, make_hooks
from unsnap.viz import ArmStatus, BodyPoses, EStop, Viewer, ViewerFrame

pytestmark = BROWSER_MARKS


def _scene_is_drawn(png: bytes) -> tuple[bool, float]:
    """Whether the 3D area (left of the GUI panel) shows more than one flat background:
    the fraction of pixels that differ from the most common colour."""
    from PIL import Image

    a = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)
    h, w = a.shape[:2]
    region = a[int(0.3 * h) : int(0.9 * h), int(0.2 * w) : int(0.6 * w)].reshape(-1, 3) // 8
    keys = region[:, 0] * 1024 + region[:, 1] * 32 + region[:, 2]
    _, counts = np.unique(keys, return_counts=True)
    frac = 1.0 - counts.max() / keys.size
    return frac > 0.05 and counts.size > 20, float(frac)


def test_viewer_renders_and_the_estop_button_reaches_the_server(
    free_port: int, tmp_path: Path
) -> None:
    sync_api = pytest.importorskip("playwright.sync_api")
    out = artifacts(tmp_path)
    cell = box_cell()
    viewer = Viewer(cell.model, port=free_port, hooks=make_hooks(), rate_hz=20.0)
    grasps, directions = (make_candidates(6),), make_directions()
    arms = (ArmStatus("left"), ArmStatus("right"))

    def show(phase: str) -> None:
        f = ViewerFrame(
            t=cell.t,
            phase=phase,
            bodies=BodyPoses.capture(cell.data),
            arms=arms,
            grasps=grasps,
            directions=directions,
        )
        viewer.submit(f)
        assert viewer.wait_drawn(f)

    try:
        show("fixation approach")
        t0 = time.perf_counter()
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(
                executable_path=str(CHROMIUM), headless=True, args=CHROMIUM_FLAGS
            )
            try:
                page = browser.new_page(viewport={"width": 1000, "height": 700})
                assert viewer.url is not None
                page.goto(viewer.url)
                page.wait_for_selector("canvas", timeout=30_000)
                page.get_by_text("fixation approach").first.wait_for(timeout=30_000)

                drawn, frac = False, 0.0
                deadline = time.monotonic() + 40.0
                while not drawn and time.monotonic() < deadline:
                    png = page.screenshot()
                    drawn, frac = _scene_is_drawn(png)
                first_render = time.perf_counter() - t0
                (out / "viewer_first_render.png").write_bytes(png)
                assert drawn, (
                    f"3D view still blank after {first_render:.1f} s ({frac:.1%} non-background)"
                )
                print(f"first render {first_render:.1f} s after launching the browser")

                # The HUD follows the session's phase.
                cell.step(50)
                show("pull along the arrows")
                page.get_by_text("pull along the arrows").first.wait_for(timeout=10_000)

                # Pressing E-STOP in the page reaches the session's command queue.
                viewer.commands.drain()
                t1 = time.perf_counter()
                page.get_by_role("button", name="E-STOP").click()
                assert viewer.commands.estop.wait(10.0), "the e-stop click never arrived"
                print(f"e-stop reached the server {time.perf_counter() - t1:.2f} s after the click")
                assert any(isinstance(c, EStop) for c in viewer.commands.drain())
                page.screenshot(path=str(out / "viewer_after_estop.png"))
            finally:
                browser.close()
    finally:
        viewer.close()
