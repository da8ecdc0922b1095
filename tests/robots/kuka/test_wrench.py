"""Flange wrench from external joint torques: the Jacobian against finite differences, and
known wrenches recovered from synthetic torques computed by an independent path
(MuJoCo's mj_applyFT on the kinematic model)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from unsnap.geometry.se3 import matrix_to_rotvec
from unsnap.robots.kuka.config import WrenchEstimateConfig
from unsnap.robots.kuka.wrench import ExternalWrenchEstimator, IiwaKinematics

KIN = IiwaKinematics()
Q = np.array([0.3, 0.7, -0.4, -1.3, 0.5, 0.9, -0.2])
NO_TOOL = WrenchEstimateConfig(controller_load_compensated=False)


def torques_for(q: np.ndarray, wrench_flange: np.ndarray) -> np.ndarray:
    """tau (7,) that a wrench (flange frame, about the flange origin) on the flange causes."""
    m, d = KIN.model, KIN.data
    d.qpos[:7] = q
    mujoco.mj_forward(m, d)
    site = d.site("flange")
    R = site.xmat.reshape(3, 3)
    qfrc = np.zeros(m.nv)
    body = m.site_bodyid[site.id]
    mujoco.mj_applyFT(
        m, d, R @ wrench_flange[:3], R @ wrench_flange[3:], site.xpos.copy(), body, qfrc
    )
    return qfrc[:7]


def test_jacobian_matches_finite_differences():
    J, R0 = KIN.flange_jacobian(Q)
    T0 = KIN.T_base_flange(Q)
    h = 1e-6
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = h
        T1 = KIN.T_base_flange(Q + dq)
        v_base = (T1[:3, 3] - T0[:3, 3]) / h
        w_base = matrix_to_rotvec(T1[:3, :3] @ T0[:3, :3].T) / h
        assert np.allclose(J[:3, j], R0.T @ v_base, atol=1e-5)
        assert np.allclose(J[3:, j], R0.T @ w_base, atol=1e-5)


def test_flange_height_at_zero_is_the_published_1306_mm():
    assert KIN.T_base_flange(np.zeros(7))[:3, 3] == pytest.approx([0, 0, 1.306], abs=1e-9)


@pytest.mark.parametrize(
    "wrench",
    [
        [20.0, -15.0, 30.0, 2.0, -1.5, 1.0],
        [0.0, 0.0, -50.0, 0.0, 0.0, 0.0],
        [5.0, 8.0, 0.0, 0.0, 0.0, 3.0],
    ],
)
def test_known_wrench_recovered_within_5_percent_with_noisy_torques(wrench):
    w_true = np.array(wrench)
    est = ExternalWrenchEstimator(NO_TOOL, dt=0.001)
    rng = np.random.default_rng(0)
    tau = torques_for(Q, w_true)
    for _ in range(400):  # 0.4 s at 1 kHz: the 10 Hz low-pass has settled
        w = est.update(Q, tau + rng.normal(0.0, 0.3, 7))  # 0.3 N m joint-torque noise
    assert np.linalg.norm(w - w_true) <= 0.05 * np.linalg.norm(w_true)
    assert np.linalg.norm(w[:3] - w_true[:3]) <= 0.05 * np.linalg.norm(w_true[:3]) + 0.2


def test_exact_without_noise():
    w_true = np.array([12.0, -4.0, 7.0, 0.8, 0.6, -1.1])
    est = ExternalWrenchEstimator(NO_TOOL, dt=0.001)
    assert est.update(Q, torques_for(Q, w_true)) == pytest.approx(w_true, rel=1e-3, abs=1e-3)


def test_deadband_zeroes_small_wrenches():
    est = ExternalWrenchEstimator(NO_TOOL, dt=0.001)
    w = est.update(Q, torques_for(Q, np.array([1.0, -1.0, 1.0, 0.2, 0.2, -0.2])))
    assert np.all(w == 0.0)
    est.reset()
    w = est.update(Q, torques_for(Q, np.array([3.0, 0.0, 0.0, 0.2, 0.0, 0.0])))
    assert w[:3] == pytest.approx([3.0, 0, 0], abs=1e-3) and np.all(w[3:] == 0.0)


def test_low_pass_step_response():
    est = ExternalWrenchEstimator(NO_TOOL, dt=0.001)
    est.update(Q, np.zeros(7))
    tau = torques_for(Q, np.array([0.0, 0.0, 40.0, 0.0, 0.0, 0.0]))
    fz = [est.update(Q, tau)[2] for _ in range(100)]
    tau_s = 1.0 / (2 * np.pi * NO_TOOL.cutoff_hz)  # time constant [s]
    k = round(tau_s / 0.001)
    assert fz[k - 1] == pytest.approx(40.0 * (1 - np.exp(-1)), rel=0.02)
    assert np.all(np.diff(fz[5:]) >= 0)


def test_tool_weight_added_back_when_the_controller_compensates_it():
    cfg = WrenchEstimateConfig(
        controller_load_compensated=True, tool_mass=1.3, tool_com=(0, 0, 0.07)
    )
    est = ExternalWrenchEstimator(cfg, dt=0.001)
    w = est.update(np.zeros(7), np.zeros(7))  # flange pointing up: weight along -z_flange
    assert w == pytest.approx([0, 0, -1.3 * 9.81, 0, 0, 0], abs=1e-9)
    _, R = KIN.flange_jacobian(Q)
    assert est.update(Q, np.zeros(7)) == pytest.approx(est.tool_weight_wrench(R), abs=1e-9)


def test_torque_sign_flips_the_estimate():
    w_true = np.array([10.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    est = ExternalWrenchEstimator(
        WrenchEstimateConfig(controller_load_compensated=False, torque_sign=-1), dt=0.001
    )
    assert est.update(Q, torques_for(Q, w_true)) == pytest.approx(-w_true, rel=1e-3, abs=1e-3)
