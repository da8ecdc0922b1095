"""The admittance filter against the analytic mass-spring-damper, its stability at 1 ms
for stiff settings (where explicit Euler diverges), and its force deadband/saturation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.control.admittance import (
    AdmittanceConfig,
    AdmittanceFilter,
    Discretisation,
    apply_correction,
    discretise,
    shape_wrench,
)
from unsnap.control.defaults import default_admittance
from unsnap.control.fast_so3 import exp_rotvec
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import make_transform, matrix_to_rotvec, rotvec_to_matrix

DT = 0.001


def free_response(t, x0, v0, m, d, k):
    """Analytic solution of m x'' + d x' + k x = 0 from (x0, v0), all three damping cases."""
    wn = math.sqrt(k / m)
    zeta = d / (2.0 * math.sqrt(k * m))
    if zeta < 1.0 - 1e-9:
        s = zeta * wn
        wd = wn * math.sqrt(1.0 - zeta * zeta)
        return np.exp(-s * t) * (x0 * np.cos(wd * t) + (v0 + s * x0) / wd * np.sin(wd * t))
    if zeta <= 1.0 + 1e-9:
        return np.exp(-wn * t) * (x0 + (v0 + wn * x0) * t)
    r = math.sqrt(zeta * zeta - 1.0)
    s1, s2 = -wn * (zeta - r), -wn * (zeta + r)
    c1 = (v0 - s2 * x0) / (s1 - s2)
    return c1 * np.exp(s1 * t) + (x0 - c1) * np.exp(s2 * t)


def step_response(t, f0, m, d, k):
    return f0 / k + free_response(t, -f0 / k, 0.0, m, d, k)


def ramp_response(t, rate, m, d, k):
    """Response to F = rate * t from rest: particular (rate/k)(t - d/k) plus the free part."""
    return rate / k * (t - d / k) + free_response(t, rate * d / k**2, -rate / k, m, d, k)


def _run(cfg, forces):
    f = AdmittanceFilter(cfg, DT)
    out = []
    for fk in forces:
        out.append(f.step(fk, shaped=True))
    return np.array(out)


CASES = {"under": 0.3, "critical": 1.0, "over": 2.5}
M, K = 10.0, 2000.0  # [kg], [N/m]


def _cfg(zeta, method=Discretisation.EXACT, m=M, k=K):
    return AdmittanceConfig.from_stiffness(
        stiffness=k, damping_ratio=zeta, mass=m, discretisation=method
    )


def test_reference_solutions_satisfy_the_ode():
    # The analytic references themselves: residual of m x'' + d x' + k x = F by differences.
    t = np.linspace(0.0, 1.0, 20001)
    h = t[1] - t[0]
    for zeta in CASES.values():
        d = 2 * zeta * math.sqrt(K * M)
        for x, f in (
            (step_response(t, 30.0, M, d, K), 30.0 + 0 * t),
            (ramp_response(t, 40.0, M, d, K), 40.0 * t),
        ):
            acc = (x[2:] - 2 * x[1:-1] + x[:-2]) / h**2
            vel = (x[2:] - x[:-2]) / (2 * h)
            res = M * acc + d * vel + K * x[1:-1] - f[1:-1]
            assert np.abs(res).max() < 1e-3 * np.abs(f).max()
        assert x[0] == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("method", list(Discretisation))
@pytest.mark.parametrize("case", list(CASES))
def test_step_response_matches_analytic_within_1_percent(case, method):
    zeta = CASES[case]
    cfg = _cfg(zeta, method)
    n = 1500
    f0 = np.array([30.0, -12.0, 5.0, 1.5, -0.8, 0.3])  # N and N m per axis
    x = _run(cfg, [f0] * n)
    t = DT * np.arange(1, n + 1)
    for i in range(6):
        ref = step_response(t, f0[i], cfg.mass[i], cfg.damping[i], cfg.stiffness[i])
        err = np.abs(x[:, i] - ref).max() / np.abs(ref).max()
        assert err < 0.01, f"{case} axis {i}: {100 * err:.3f} %"
        if method is Discretisation.EXACT:  # exact at the samples for a held input
            assert err < 1e-9
    # ... and it settles to F / K.
    np.testing.assert_allclose(x[-1, :3], f0[:3] / cfg.stiffness[:3], rtol=0.02)


@pytest.mark.parametrize("case", list(CASES))
def test_ramp_response_matches_analytic_within_1_percent(case):
    zeta = CASES[case]
    cfg = _cfg(zeta)
    n = 1500
    rate = 40.0  # [N/s]
    t = DT * np.arange(1, n + 1)
    # The filter holds each sample over the next step; sample the ramp mid-step.
    forces = [np.full(6, rate * (k + 0.5) * DT) for k in range(n)]
    x = _run(cfg, forces)
    ref = ramp_response(t, rate, cfg.mass[0], cfg.damping[0], cfg.stiffness[0])
    err = np.abs(x[:, 0] - ref).max() / np.abs(ref).max()
    assert err < 0.01, f"{100 * err:.3f} %"


def _explicit_euler(m, d, k, f0, n):
    x = v = 0.0
    out = []
    for _ in range(n):
        x, v = x + DT * v, v + DT * (f0 - k * x - d * v) / m
        out.append(x)
    return np.array(out)


@pytest.mark.parametrize("method", list(Discretisation))
def test_stiff_setting_is_stable_at_1ms_where_explicit_euler_diverges(method):
    # omega_n = sqrt(1e6 / 0.1) = 3162 rad/s: omega_n * dt = 3.2 > 2 (explicit Euler's bound).
    cfg = _cfg(1.0, method, m=0.1, k=1e6)
    n = 400
    x = _run(cfg, [np.full(6, 20.0)] * n)[:, 0]
    assert np.all(np.isfinite(x))
    assert x[-1] == pytest.approx(20.0 / 1e6, rel=1e-6)
    assert np.abs(x).max() <= 1.0001 * 20.0 / 1e6  # critically damped: no overshoot
    euler = _explicit_euler(0.1, cfg.damping[0], 1e6, 20.0, n)
    assert abs(euler[-1]) > 1e6 * 20.0 / 1e6  # blown up


@settings(max_examples=200, deadline=None)
@given(
    m=st.floats(1e-3, 1e3),
    d=st.floats(1e-3, 1e5),
    k=st.floats(0.0, 1e7),
    dt=st.floats(1e-4, 0.05),
    method=st.sampled_from(list(Discretisation)),
)
def test_discretisation_is_stable_for_any_positive_parameters(m, d, k, dt, method):
    Ad, Bd = discretise(m, d, k, dt, method)
    rho = max(abs(np.linalg.eigvals(Ad)))
    assert rho <= 1.0 + 1e-12
    if k > 0 and rho < 1.0 - 1e-6:
        # The fixed point for a constant force is x = F / K at rest (to the conditioning of
        # I - Ad, which is poor when the slowest time constant is 1e6 steps long).
        s = np.linalg.solve(np.eye(2) - Ad, Bd)
        assert s[0] == pytest.approx(1.0 / k, rel=1e-3)
        assert abs(s[1]) < 1e-6 / k + 1e-12


def test_deadband_is_continuous_and_saturation_caps_the_norm():
    cfg = AdmittanceConfig(
        mass=1.0,
        damping=1.0,
        stiffness=1.0,
        force_deadband=2.0,
        torque_deadband=0.2,
        force_saturation=10.0,
        torque_saturation=1.0,
    )
    # Inside the deadband: nothing.
    np.testing.assert_array_equal(shape_wrench([1.2, -1.0, 0.5, 0.1, 0.1, 0.0], cfg), 0.0)
    # Just past it: the excess only, same direction (no jump at the edge).
    d = np.array([3.0, 4.0, 0.0]) / 5.0
    out = shape_wrench([*(2.001 * d), 0, 0, 0], cfg)
    np.testing.assert_allclose(out[:3], 0.001 * d, atol=1e-12)
    out = shape_wrench([*(7.0 * d), *(0.7 * d)], cfg)
    np.testing.assert_allclose(out, [*(5.0 * d), *(0.5 * d)])
    # Far past it: saturated in norm, direction kept.
    out = shape_wrench([*(500.0 * d), *(-50.0 * d)], cfg)
    np.testing.assert_allclose(out, [*(10.0 * d), *(-1.0 * d)])


def test_filter_ignores_forces_inside_the_deadband_and_saturates_large_ones():
    cfg = AdmittanceConfig.from_stiffness(
        stiffness=1000.0,
        damping_ratio=1.0,
        mass=5.0,
        force_deadband=3.0,
        force_saturation=20.0,
    )
    f = AdmittanceFilter(cfg, DT)
    for _ in range(2000):
        x = f.step([2.9, 0, 0, 0, 0, 0])
    assert np.abs(x).max() == 0.0
    f.reset()
    for _ in range(3000):
        x = f.step([1000.0, 0, 0, 0, 0, 0])
    assert x[0] == pytest.approx(20.0 / 1000.0, rel=1e-3)  # capped at the saturation


def test_config_by_stiffness_and_raw_agree_and_bad_values_name_the_field():
    a = AdmittanceConfig.from_stiffness(stiffness=(2000, 50), damping_ratio=0.7, mass=(10, 1))
    np.testing.assert_allclose(a.damping_ratio, 0.7)
    np.testing.assert_allclose(a.natural_frequency[:3], math.sqrt(200))
    b = AdmittanceConfig(mass=a.mass, damping=a.damping, stiffness=a.stiffness)
    np.testing.assert_array_equal(a.damping, b.damping)
    with pytest.raises(ConfigError, match=r"mass\[ry\].*\(0, inf\]"):
        AdmittanceConfig(mass=[1, 1, 1, 1, -1, 1], damping=1, stiffness=1)
    with pytest.raises(ConfigError, match="stiffness"):
        AdmittanceConfig(mass=1, damping=1, stiffness=-5)
    with pytest.raises(ConfigError, match="force_saturation"):
        AdmittanceConfig(mass=1, damping=1, stiffness=1, force_saturation=0.0)
    with pytest.raises(ConfigError, match="discretisation"):
        AdmittanceConfig(mass=1, damping=1, stiffness=1, discretisation="euler")
    with pytest.raises(ConfigError, match="shape"):
        AdmittanceConfig(mass=[1, 2, 3], damping=1, stiffness=1)
    c = AdmittanceConfig.from_dict(
        {"mass": [10, 1], "stiffness": [2000, 50], "damping_ratio": 1.0}, source="cell.yaml"
    )
    np.testing.assert_allclose(c.damping_ratio, 1.0)
    with pytest.raises(ConfigError, match=r"cell.yaml: .*unknown keys \['kp'\]"):
        AdmittanceConfig.from_dict({"kp": 1}, source="cell.yaml")
    with pytest.raises(ConfigError, match=r"cell.yaml: mass"):
        AdmittanceConfig.from_dict({"mass": 0, "damping": 1, "stiffness": 1}, source="cell.yaml")


def test_apply_correction_adds_translation_and_rotates_about_world_axes():
    T_hat = make_transform(p=(0.1, 0.2, 0.3))
    T = apply_correction(T_hat, [0.01, 0, -0.02, 0, 0, 0.1])
    np.testing.assert_allclose(T[:3, 3], [0.11, 0.2, 0.28])
    np.testing.assert_allclose(matrix_to_rotvec(T[:3, :3]), [0, 0, 0.1], atol=1e-12)
    np.testing.assert_array_equal(apply_correction(T_hat, np.zeros(6)), T_hat)


def _apply_correction_numpy(T_world_hat, x):
    """The numpy formulation `apply_correction` had before it went to python floats."""
    T = np.array(T_world_hat, dtype=float)
    c = np.asarray(x, dtype=float)
    T[:3, 3] += c[:3]
    if np.any(c[3:] != 0.0):
        T[:3, :3] = exp_rotvec(*c[3:].tolist()) @ T[:3, :3]
    return T


def _shape_wrench_numpy(w, config):
    w = np.asarray(w, dtype=float)
    out = np.zeros(6)
    for sl, dead, sat in (
        (slice(0, 3), config.force_deadband, config.force_saturation),
        (slice(3, 6), config.torque_deadband, config.torque_saturation),
    ):
        n = math.sqrt(float(w[sl][0] ** 2 + w[sl][1] ** 2 + w[sl][2] ** 2))
        m = min(max(n - dead, 0.0), sat)
        out[sl] = w[sl] * (m / n if m > 0.0 else 0.0)
    return out


def test_float_paths_equal_the_numpy_formulas_bit_for_bit():
    rng = np.random.default_rng(4)
    cfg = default_admittance()
    f = AdmittanceFilter(cfg, DT)
    x, v = np.zeros(6), np.zeros(6)
    c = np.empty((6, 6))  # a11, a12, a21, a22, b1, b2 per axis
    for i in range(6):
        Ad, Bd = discretise(
            float(cfg.mass[i]),
            float(cfg.damping[i]),
            float(cfg.stiffness[i]),
            DT,
            cfg.discretisation,
        )
        c[i] = (Ad[0, 0], Ad[0, 1], Ad[1, 0], Ad[1, 1], Bd[0], Bd[1])
    for k in range(300):
        T_hat = make_transform(rotvec_to_matrix(rng.normal(size=3)), rng.normal(size=3))
        corr = rng.normal(scale=0.01, size=6) if k % 3 else np.r_[rng.normal(size=3), 0, 0, 0]
        np.testing.assert_array_equal(
            apply_correction(T_hat, corr), _apply_correction_numpy(T_hat, corr)
        )
        w = rng.normal(scale=[20, 20, 20, 2, 2, 2]) * (k % 4 != 0)
        fs = _shape_wrench_numpy(w, cfg)
        np.testing.assert_array_equal(shape_wrench(w, cfg), fs)
        x, v = c[:, 0] * x + c[:, 1] * v + c[:, 4] * fs, c[:, 2] * x + c[:, 3] * v + c[:, 5] * fs
        np.testing.assert_array_equal(f.step(w), x)
        np.testing.assert_array_equal(f.v, v)


def test_a_task_frame_with_isotropic_gains_gives_the_world_filters_correction():
    cfg = default_admittance()
    world, task = AdmittanceFilter(cfg, DT), AdmittanceFilter(cfg, DT)
    task.set_frame(rotvec_to_matrix(np.array([0.3, -0.7, 0.2])))
    rng = np.random.default_rng(3)
    for _ in range(200):
        w = rng.normal(size=6) * (30, 30, 30, 2, 2, 2)
        np.testing.assert_allclose(task.step(w), world.step(w), atol=1e-12)
    np.testing.assert_allclose(task.v, world.v, atol=1e-10)


def test_task_frame_gains_act_along_the_frames_axes():
    """Soft along u, stiff across: a steady force along u moves the correction F/K_u along
    u; across, F/K_n."""
    cfg = default_admittance()
    f = AdmittanceFilter(cfg, DT)
    u = np.array([0.0, -1.0, 1.0]) / math.sqrt(2.0)
    R = np.column_stack([u, [1.0, 0.0, 0.0], np.cross(u, [1.0, 0.0, 0.0])])
    f.set_frame(R)
    f.set_gains(
        (40.0, 40.0, 40.0, 1.0, 1.0, 1.0),
        (1500.0,) * 3 + (14.0,) * 3,
        (1000.0, 4000.0, 4000.0, 50.0, 50.0, 50.0),
    )
    F = 20.0
    for _ in range(20000):
        x = f.step(np.concatenate([F * u + F * R[:, 1], np.zeros(3)]), shaped=True)
    np.testing.assert_allclose(x[:3] @ u, F / 1000.0, rtol=1e-4)
    np.testing.assert_allclose(x[:3] @ R[:, 1], F / 4000.0, rtol=1e-4)


def test_new_gains_keep_the_state_and_step_like_a_fresh_filter():
    cfg = default_admittance()
    f = AdmittanceFilter(cfg, DT)
    for _ in range(100):
        f.step(np.array([30.0, 0, 0, 0, 0, 0]))
    x, v = f.x, f.v
    f.set_gains((20.0, 10.0), (900.0, 10.0), (3000.0, 40.0))
    np.testing.assert_array_equal(f.x, x)
    np.testing.assert_array_equal(f.v, v)
    Ad, Bd = discretise(20.0, 900.0, 3000.0, DT, Discretisation.EXACT)
    want = Ad @ np.array([x[0], v[0]]) + Bd * 29.0  # deadband 1 N
    np.testing.assert_allclose(f.step(np.array([30.0, 0, 0, 0, 0, 0]))[0], want[0], rtol=1e-12)
    with pytest.raises(ConfigError, match=r"mass\[y\]"):
        f.set_gains((20.0, -1.0, 20.0, 1.0, 1.0, 1.0), 900.0, 3000.0)
    with pytest.raises(ConfigError, match="frame"):
        f.set_frame(np.eye(3) * 2.0)
