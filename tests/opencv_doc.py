"""Real hand photographs from Debian's opencv-doc package, shared by the tests that need
them. CI installs the package and sets CI, so there a missing photo fails the test; on a
machine without the package the test is skipped and says how to get it."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

OPENCV_DOC = Path("/usr/share/doc/opencv-doc/opencv4/html")


def opencv_doc_image(name: str) -> Path:
    p = OPENCV_DOC / name
    if not p.is_file():
        if os.environ.get("CI"):
            pytest.fail(f"{p} missing: CI must `apt-get install -y opencv-doc`")
        pytest.skip(f"{p} missing (apt-get install opencv-doc)")
    return p
