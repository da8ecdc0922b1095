"""Shared fixtures of the perception tests: a camera, hand poses, real photos."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from unsnap.perception.intrinsics import CameraIntrinsics

OPENCV_DOC = Path("/usr/share/doc/opencv-doc/opencv4/html")


@pytest.fixture
def K640() -> CameraIntrinsics:
    """A 640x480 RGB-D colour stream like the Femto Mega's or a D435's at that size."""
    return CameraIntrinsics(width=640, height=480, fx=605.0, fy=604.0, cx=321.3, cy=238.7)


@pytest.fixture
def opencv_doc():
    """Path of a photo from Debian's opencv-doc package; CI must install it (skipped locally
    if not)."""
    return _opencv_doc_image


def _opencv_doc_image(name: str) -> Path:
    p = OPENCV_DOC / name
    if not p.is_file():
        if os.environ.get("CI"):
            pytest.fail(f"{p} missing: CI must `apt-get install -y opencv-doc`")
        pytest.skip(f"{p} missing (apt-get install opencv-doc)")
    return p
