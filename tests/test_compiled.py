"""`unsnap.compiled`, the numba wrapper of every kernel (the snap-fit law, the control tick,
the sim's loops): cached on disk where it can be, still compiled (per process) where no
cache folder can be written, and a caller's cache refreshed when a callee's file changes."""

from __future__ import annotations

import numba
import pytest

from unsnap import compiled as compiled_module
from unsnap.affordance import snapfit
from unsnap.compiled import compiled


def _twice(x: float) -> float:
    return 2.0 * x


def test_the_law_is_cached_on_disk() -> None:
    assert snapfit.mate_force_core._cache.__class__.__name__ == "FunctionCache"  # type: ignore[attr-defined]


def test_without_a_writable_cache_it_compiles_anyway(monkeypatch: pytest.MonkeyPatch) -> None:
    """numba refuses cache=True at decoration where neither the source's __pycache__ nor
    its user cache can be written (a read-only install, no writable home)."""
    real = numba.njit

    def no_locator(*args: object, **kwargs: object) -> object:
        if kwargs.get("cache"):
            raise RuntimeError("cannot cache function '_twice': no locator available for file")
        return real(*args, **kwargs)

    monkeypatch.setattr(compiled_module.numba, "njit", no_locator)
    f = compiled(_twice)
    assert f(1.5) == 3.0
    assert f.__class__.__name__ == "CPUDispatcher"
    assert f._cache.__class__.__name__ == "NullCache"  # type: ignore[attr-defined]


CALLEE = """
from unsnap.compiled import compiled

@compiled
def law(x):
    return x + {k}
"""
CALLER = """
from callee import law
from unsnap.compiled import compiled_calling

@compiled_calling(law)
def step(x):
    return 10.0 * law(x)
"""


def test_a_cached_caller_sees_its_callees_file_change(tmp_path) -> None:
    """numba's disk cache of a function that calls a compiled function of another file is
    refreshed when that file changes (numba alone would keep the old callee)."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import unsnap

    (tmp_path / "caller.py").write_text(CALLER)
    src = str(Path(unsnap.__file__).parents[1])
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), src])}
    outs = []
    for k, stamp in ((1.0, 1_000_000_000), (2.0, 1_000_000_100)):
        callee = tmp_path / "callee.py"
        callee.write_text(CALLEE.format(k=k))
        os.utime(callee, (stamp, stamp))  # whatever the file system's clock resolution
        run = subprocess.run(
            [sys.executable, "-c", "import caller; print(caller.step(1.0))"],
            env=env, cwd=tmp_path, capture_output=True, text=True, check=True,
        )  # fmt: skip
        outs.append(run.stdout.strip())
    assert outs == ["20.0", "30.0"]
    assert list((tmp_path / "__pycache__").glob("caller.step-*.nbi"))  # it was cached
