"""Without the `robotiq` extra (pymodbus, pyserial) and without pyFRI, the hardware modules
and the cell file still import; only connecting needs the libraries."""

from __future__ import annotations

import subprocess
import sys

CODE = """
import sys
for m in ("pymodbus", "serial", "pyfri", "pyFRI"):
    sys.modules[m] = None
from unsnap.robots.cell_config import example_cell, build_backends
from unsnap.errors import MissingDependencyError
robots, grippers = build_backends(example_cell(), robot="iiwa", gripper="hande")
try:
    grippers["left"].connect()
except MissingDependencyError as e:
    assert "unsnap[robotiq]" in str(e), e
else:
    raise SystemExit("connect() should need pymodbus")
print("ok")
"""


def test_hardware_modules_import_without_their_libraries():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"
