"""The compiled admittance step, wrench shaping and correction against their float forms
(tests/control/float_reference.py): the same state and outputs to the bit, step after
step, with random gains, gain changes, a task frame, wrenches across the deadband and
the saturation, and zero rotations."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from tests.control.float_reference import (
    FloatAdmittanceFilter,
    float_apply_correction,
    float_shape,
    numpy_products_are_fma_chains,
)
from unsnap.control.admittance import (
    AdmittanceConfig,
    AdmittanceFilter,
    Discretisation,
    apply_correction,
    shape_wrench,
)
from unsnap.geometry.se3 import rotvec_to_matrix

DT = 0.001


def _config(rng: np.random.Generator, method: Discretisation) -> AdmittanceConfig:
    return AdmittanceConfig(
        mass=rng.uniform(0.5, 20.0, 6),
        damping=rng.uniform(5.0, 500.0, 6),
        stiffness=rng.choice([0.0, 50.0, 2000.0], 6),
        force_deadband=rng.uniform(0.0, 3.0),
        torque_deadband=rng.uniform(0.0, 0.3),
        force_saturation=rng.uniform(20.0, 100.0),
        torque_saturation=rng.uniform(2.0, 10.0),
        discretisation=method,
    )


def _wrench(rng: np.random.Generator) -> np.ndarray:
    kind = rng.integers(4)
    if kind == 0:
        return np.zeros(6)
    scale = (0.5, 20.0, 300.0)[kind - 1]  # inside the deadband, between, saturated
    return rng.normal(scale=scale, size=6)


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_filter_is_the_float_filter_to_the_bit(seed):
    rng = np.random.default_rng(seed)
    config = _config(rng, (Discretisation.EXACT, Discretisation.IMPLICIT_EULER)[seed % 2])
    f, ref = AdmittanceFilter(config, DT), FloatAdmittanceFilter(config, DT)
    for k in range(1500):
        if k == 500:  # gains change mid-run (the tuner's)
            g = (rng.uniform(0.5, 20.0, 6), rng.uniform(5.0, 500.0, 6), rng.uniform(0, 900, 6))
            f.set_gains(*g)
            ref.set_gains(*g)
        if k == 900:  # the translational axes move into a task frame, then back
            R = rotvec_to_matrix(rng.normal(size=3))
            f.set_frame(R)
            ref.set_frame(R)
        if k == 1300:
            f.set_frame(None)
            ref.set_frame(None)
        w = _wrench(rng)
        shaped = bool(rng.integers(2))
        np.testing.assert_array_equal(f.step(w, shaped=shaped), ref.step(w, shaped=shaped))
        for a, b in zip(f.state_task, ref.state_task, strict=True):
            np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(f.v, ref.v)
    f.reset()
    ref.reset()
    np.testing.assert_array_equal(f.x, ref.x)


def test_shaping_is_the_float_shaping_to_the_bit():
    rng = np.random.default_rng(7)
    config = _config(rng, Discretisation.EXACT)
    for _ in range(3000):
        w = _wrench(rng)
        np.testing.assert_array_equal(shape_wrench(w, config), float_shape(w.tolist(), config))


def test_the_correction_is_the_float_correction_to_the_bit():
    same = np.testing.assert_array_equal
    if not numpy_products_are_fma_chains():  # another BLAS kernel: to an ulp
        same = functools.partial(np.testing.assert_allclose, rtol=1e-12, atol=1e-15)
    rng = np.random.default_rng(8)
    for k in range(3000):
        T = np.eye(4)
        T[:3, :3] = rotvec_to_matrix(rng.normal(size=3))
        T[:3, 3] = rng.normal(size=3)
        x = rng.normal(scale=(1e-3, 0.1, 3.0)[k % 3], size=6)
        if k % 5 == 0:
            x[3:] = 0.0  # no rotation: the pose's own rotation, untouched
        same(apply_correction(T, x), float_apply_correction(T, x))
        view = np.eye(5)[:4, :4]  # not C-ordered: converted, same result
        view[:] = T
        same(apply_correction(view, x), float_apply_correction(T, x))
