"""Shared fixtures of the perception tests: a camera, hand poses, real photos."""

from __future__ import annotations

import pytest

from tests.opencv_doc import opencv_doc_image
from unsnap.perception.intrinsics import CameraIntrinsics


@pytest.fixture
def K640() -> CameraIntrinsics:
    """A 640x480 RGB-D colour stream like the Femto Mega's or a D435's at that size."""
    return CameraIntrinsics(width=640, height=480, fx=605.0, fy=604.0, cx=321.3, cy=238.7)


@pytest.fixture
def opencv_doc():
    """Path of a photo from Debian's opencv-doc package; CI must install it (skipped locally
    if not)."""
    return opencv_doc_image
