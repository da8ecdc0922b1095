"""The control kernels compile (or load from numba's disk cache) when their owners are
built, never in a tick; and their disk cache goes stale with any kernel file of the
package (a kernel inlines callees of other files)."""

from __future__ import annotations

import importlib
import pkgutil

import numpy as np
from numba.core.registry import CPUDispatcher

import unsnap.control
from tests.control.kinematic_arm import KinematicArm
from unsnap.control.arm_controller import ArmControllerConfig
from unsnap.control.compiled import kernel_files_stamp
from unsnap.control.impedance_tuner import TunerConfig
from unsnap.control.modes import ArmMode


def _kernels() -> dict[str, CPUDispatcher]:
    out = {}
    for m in pkgutil.iter_modules(unsnap.control.__path__):
        mod = importlib.import_module(f"unsnap.control.{m.name}")
        for name, obj in vars(mod).items():
            if isinstance(obj, CPUDispatcher) and obj.__module__ == mod.__name__:
                out[f"{m.name}.{name}"] = obj
    return out


def _counts() -> dict[str, int]:
    return {k: len(d.signatures) for k, d in _kernels().items()}


def test_no_kernel_compiles_in_a_tick():
    arm = KinematicArm(ArmControllerConfig(tuner=TunerConfig()))
    before = _counts()
    rng = np.random.default_rng(0)
    u = np.array([0.0, -1.0, 1.0]) / np.sqrt(2.0)
    for mode in (ArmMode.POSITION, ArmMode.HYBRID, ArmMode.LOCKED, ArmMode.HYBRID):
        if mode is ArmMode.HYBRID:
            arm.ctl.tune_pull(direction=u, release_force=40.0, mount_rating=150.0)
        arm.ctl.set_mode(mode)
        for k in range(300):
            T = arm.T_home.copy()
            T[:3, 3] += 0.03 * np.array([np.sin(k * 1e-2), 0.0, 0.0])
            w = np.concatenate([rng.normal(scale=20.0, size=3), rng.normal(scale=2.0, size=3)])
            if k == 150:
                w[:3] = (90.0, 0.0, 0.0)  # into the guard's retreat
            arm.tick(T.tolist() if k % 7 == 0 else T, w if k % 50 else None)
    assert _counts() == before


def test_every_kernel_cache_is_keyed_on_all_kernel_files():
    files = {name for name, _, _ in kernel_files_stamp()}
    assert {"fast_so3.py", "blas.py", "compiled.py", "dls_step.py"} <= files
    for name, d in _kernels().items():
        stamp = d._cache._cache_file._source_stamp
        assert stamp[1] == kernel_files_stamp(), name
