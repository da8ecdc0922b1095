"""A stand-in `pyfri` package for the CLI tests that build iiwas from a cell file: the
project's faithful fake FRI client (robots/kuka/fake_fri.py) under pyFRI's names, bound to a
scripted robot. It is imported by name, as the real bindings are, in the test's process and
in every FRI process spawned from it (they inherit sys.path / PYTHONPATH)."""

from __future__ import annotations

from pathlib import Path

_MODULE = '''"""Stand-in pyFRI for a test: the fake FRI client and a scripted robot."""
from unsnap.robots.kuka.fake_fri import FakeFRI, FakeRobotScript, default_phases

_fri = FakeFRI({script})
LBRClient = _fri.LBRClient
UdpConnection = _fri.UdpConnection
ClientApplication = _fri.ClientApplication
ESessionState = _fri.ESessionState
EClientCommandMode = _fri.EClientCommandMode
EConnectionQuality = _fri.EConnectionQuality
EOverlayType = _fri.EOverlayType
'''


def write_pyfri(site: Path, script: str) -> Path:
    """Write the package into `site` (a folder to put on the path); `script` is the Python
    expression of its `FakeRobotScript`. Returns `site`."""
    (site / "pyfri").mkdir(parents=True, exist_ok=True)
    (site / "pyfri" / "__init__.py").write_text(_MODULE.format(script=script), encoding="utf-8")
    return site
