"""The controller on the simulated arm: free-space tracking, a hand jump, and pushing into
a rigid obstacle in POSITION vs HYBRID mode (the reason the hybrid controller exists)."""

from __future__ import annotations

import numpy as np
import pytest

from tests.control.sim_loop import home_tcp, make_loop
from unsnap.control.arm_controller import ArmControllerConfig
from unsnap.control.modes import ArmMode
from unsnap.control.safety import SafetyConfig
from unsnap.control.wrench_guard import GuardAction, GuardLevel, WrenchGuardConfig
from unsnap.geometry.se3 import matrix_to_quat
from unsnap.models.hande import HANDE
from unsnap.robots.sim.specs import BodySpec, GeomSpec

DT = 0.001
SPEED = 0.2  # [m/s]


def _circle_target(T0, t, radius=0.08):
    """A horizontal circle through the home TCP, bending away from the base, reached by
    accelerating at 0.4 m/s^2 for 0.5 s to 0.2 m/s (a hand that starts moving)."""
    s = 0.4 * t**2 / 2 if t < 0.5 else SPEED * (t - 0.25)
    ph = s / radius
    T = T0.copy()
    T[:3, 3] = T0[:3, 3] + radius * np.array([np.sin(ph), 1.0 - np.cos(ph), 0.0])
    return T


def _track(seconds=2.5):
    loop = make_loop("left")
    T0 = loop.tcp()
    cmd_err, tcp_err = [], []
    for k in range(round(seconds / DT)):
        T = _circle_target(T0, (k + 1) * DT)
        out = loop.tick(T)
        cmd_err.append(np.linalg.norm(out.T_world_cmd[:3, 3] - T[:3, 3]))
        tcp_err.append(np.linalg.norm(loop.tcp()[:3, 3] - T[:3, 3]))
    steady = slice(round(0.7 / DT), None)  # at 0.2 m/s from 0.5 s on
    return np.array(cmd_err)[steady], np.array(tcp_err)[steady], out


def test_free_space_command_tracks_a_02_mps_target_exactly():
    cmd_err, tcp_err, out = _track()
    assert cmd_err.max() < 1e-6  # within the limits: the safety layer is transparent
    assert not out.status.speed_limited and not out.status.range_of_motion_exceeded
    assert tcp_err.max() < 0.012  # see the next test for what lags


def test_free_space_tcp_tracking_error_at_02_mps_is_under_5mm():
    _, tcp_err, _ = _track()
    assert tcp_err.max() < 5e-3, f"{1e3 * tcp_err.max():.2f} mm"


def _step_03m():
    loop = make_loop("left")
    goal = loop.tcp()
    goal[:3, 3] += (0.3, 0.0, 0.0)
    p = [loop.tcp()[:3, 3]]
    cmd = [loop.ctl.T_world_cmd[:3, 3]]
    for _ in range(2500):
        out = loop.tick(goal)
        p.append(loop.tcp()[:3, 3])
        cmd.append(out.T_world_cmd[:3, 3])
    p, cmd = np.array(p), np.array(cmd)
    v = np.linalg.norm(np.diff(p, axis=0), axis=1) / DT
    v10 = (p[10:] - p[:-10]) / (10 * DT)  # accelerations averaged over 10 ms
    a10 = np.linalg.norm(v10[10:] - v10[:-10], axis=1) / (10 * DT)
    return loop, goal, p, cmd, v, a10, out


def test_a_03m_hand_step_is_a_bounded_motion_of_the_real_arm():
    loop, goal, p, cmd, v, a10, out = _step_03m()
    lim = loop.ctl.config.safety.limits
    v_cmd = np.diff(cmd, axis=0) / DT
    assert np.linalg.norm(v_cmd, axis=1).max() <= lim.linear_speed + 1e-9
    a_cmd = np.diff(v_cmd, axis=0) / DT
    assert np.linalg.norm(a_cmd, axis=1).max() <= lim.linear_acceleration * (1 + 1e-6)
    # The measured TCP follows as a bounded motion, not a jump; its peaks (0.283-0.288 m/s,
    # 5.4 m/s^2 over 10 ms, varying with the sim's revision) exceed the command's because
    # the sim's per-joint setpoint generator lags each joint and then catches up and stops
    # it on its own curve (0.282 m/s, 8.8 m/s^2 at the setpoints); see the next test.
    assert v.max() <= 1.3 * lim.linear_speed
    assert a10.max() <= 4.0 * lim.linear_acceleration
    assert np.linalg.norm(p[-1] - goal[:3, 3]) < 2e-3
    assert not out.status.range_of_motion_exceeded


def test_a_03m_hand_step_keeps_the_measured_tcp_near_the_limits():
    loop, _, _, _, v, a10, _ = _step_03m()
    lim = loop.ctl.config.safety.limits
    assert v.max() <= 1.12 * lim.linear_speed
    assert a10.max() <= 1.5 * lim.linear_acceleration


# --- pushing into a rigid obstacle 20 mm past contact ------------------------------------

GAP = 0.03  # [m] fingertips to the obstacle's face at the home pose
DEPTH = 0.02  # [m] operator target past contact
APPROACH = 0.02  # [m/s]
TOUCH = round(GAP / APPROACH / DT)  # [ticks] when the target reaches the face (impact follows)


def _wall(T0):
    """A fixed block whose face is normal to the tool axis, GAP ahead of the fingertips."""
    z = T0[:3, 2]
    tip = T0[:3, 3] + z * (HANDE.fingertip_z - HANDE.tcp_offset)
    half = 0.05
    return BodySpec(
        "wall",
        5.0,
        tuple(tip + z * (GAP + half)),
        (GeomSpec("box", (0.1, 0.1, half)),),
        quat=tuple(matrix_to_quat(T0[:3, :3])),
        free=False,
    )


def _push(mode, action=GuardAction.MONITOR, hold=1.5):
    T0 = home_tcp("left")
    z = T0[:3, 2]
    cfg = ArmControllerConfig(safety=SafetyConfig(wrench=WrenchGuardConfig(action=action)))
    loop = make_loop("left", cfg, bodies=(_wall(T0),))
    loop.cell.grippers["left"].move(0.0, 0.15, 50.0)  # fingers together: a flat tip
    for _ in range(500):
        loop.tick(T0)
    loop.tare()
    if mode is ArmMode.HYBRID:
        loop.ctl.set_mode(ArmMode.HYBRID)
    forces, levels = [], []
    n = round(((GAP + DEPTH) / APPROACH + hold) / DT)
    for k in range(n):
        T = T0.copy()
        T[:3, 3] += z * min(APPROACH * k * DT, GAP + DEPTH)
        out = loop.tick(T)
        forces.append(float(np.linalg.norm(loop.wrench_world()[:3])))
        levels.append(out.status.guard_level)
    return np.array(forces), levels, out, loop


def test_position_mode_drives_the_mount_wrench_over_the_limit():
    forces, levels, out, loop = _push(ArmMode.POSITION)
    limit = loop.ctl.config.safety.wrench.force_limit
    assert forces.max() > 2.0 * limit
    assert out.status.mount_overloaded and GuardLevel.OVERLOAD in levels


def test_hybrid_mode_stays_near_k_times_penetration_and_under_the_limit():
    forces, levels, out, loop = _push(ArmMode.HYBRID)
    adm = loop.ctl.config.admittance
    k, db = adm.stiffness[0], adm.force_deadband
    limit = loop.ctl.config.safety.wrench.force_limit
    final = forces[-200:].mean()
    # The admittance yields: the force is K times the correction (plus the deadband) ...
    x = np.linalg.norm(out.correction[:3])
    assert final == pytest.approx(k * x + db, rel=0.03)
    # ... and the correction is the penetration less what the arm and contact deflect.
    assert 0.8 * k * DEPTH < final < 1.05 * k * DEPTH + db
    # Under the limit throughout. The first touch at 20 mm/s is a 1 ms impact spike the
    # admittance cannot shape (measured 44-75 N depending on the sim's finger end stops);
    # after it the force stays under the guard's first level.
    assert forces.max() < limit and not out.status.mount_overloaded
    after = slice(TOUCH + 100, None)
    assert forces[after].max() < 0.6 * limit
    assert max(levels[after]) is GuardLevel.OK


def test_the_guard_keeps_position_mode_under_the_limit_by_acting_first():
    forces, levels, _, loop = _push(ArmMode.POSITION, action=GuardAction.RETREAT)
    limit = loop.ctl.config.safety.wrench.force_limit
    assert forces.max() < limit  # the first-touch impact spike included (75 N measured)
    assert GuardLevel.BLOCK in levels and GuardLevel.OVERLOAD not in levels
    # Held at the block level (60 %), where it stopped pushing: 61 N measured.
    assert forces[TOUCH + 100 :].max() < 0.7 * limit
