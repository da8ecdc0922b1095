"""The safety layer: input validation, stale-input watchdog, mount wrench guard."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.control.cartesian_limiter import CartesianLimits
from unsnap.control.input_check import finite_vector, valid_transform
from unsnap.control.safety import SafetyConfig, SafetyLayer
from unsnap.control.watchdog import Watchdog
from unsnap.control.wrench_guard import (
    GuardAction,
    GuardLevel,
    WrenchGuard,
    WrenchGuardConfig,
)
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import rotvec_to_matrix

DT = 0.001


def _pose(p=(0.0, 0.0, 0.0)):
    T = np.eye(4)
    T[:3, 3] = p
    return T


def test_safety_module_does_not_import_mujoco():
    # The FRI adapter reuses the layer on hardware: it must stand without the simulator.
    import subprocess
    import sys

    code = (
        "import sys; import unsnap.control.safety, unsnap.control.wrench_guard, "
        "unsnap.control.cartesian_limiter, unsnap.control.watchdog, unsnap.control.input_check;"
        "sys.exit(1 if 'mujoco' in sys.modules else 0)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


@pytest.mark.parametrize(
    "T",
    [
        None,
        np.full((4, 4), np.nan),
        np.eye(3),
        np.diag([1.0, 1.0, -1.0, 1.0]),  # a reflection
        np.diag([2.0, 1.0, 1.0, 1.0]),  # not orthonormal
        np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, np.inf], [0, 0, 0, 1.0]]),
        np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 1, 1.0]]),
        "not a pose",
    ],
)
def test_invalid_transforms_are_refused(T):
    assert not valid_transform(T)


def test_valid_transforms_pass():
    T = _pose((0.1, 0.2, 0.3))
    T[:3, :3] = rotvec_to_matrix([0.3, -1.0, 2.0])
    assert valid_transform(T)
    assert finite_vector(np.zeros(6), 6) and not finite_vector([0, 0, np.nan, 0, 0, 0], 6)
    assert not finite_vector(np.zeros(5), 6) and not finite_vector(None, 6)


def test_watchdog_flags_old_missing_and_future_stamps():
    w = Watchdog(0.1)
    assert w.fresh(1.0, 0.95)
    assert not w.fresh(1.0, 0.85) and w.stale
    assert not w.fresh(1.0, None)
    assert not w.fresh(1.0, float("nan"))
    assert not w.fresh(1.0, 1.5)  # from the future: a clock mix-up, treated as stale
    with pytest.raises(ConfigError, match="target_timeout"):
        Watchdog(0.0, name="target")


def test_guard_grades_force_and_torque_against_their_limits():
    g = WrenchGuard(WrenchGuardConfig(force_limit=100.0, torque_limit=10.0))
    assert g.assess([10, 0, 0, 0, 0, 0]).level is GuardLevel.OK
    assert g.assess([0, 65, 0, 0, 0, 0]).level is GuardLevel.BLOCK
    assert g.assess([0, 0, -85, 0, 0, 0]).level is GuardLevel.RETREAT
    s = g.assess([0, 0, 0, 0, 0, 10.5])
    assert s.level is GuardLevel.OVERLOAD and s.force_level is GuardLevel.OK
    assert s.torque_dir == pytest.approx((0.0, 0.0, 1.0))
    assert g.peak_force == pytest.approx(85.0) and g.peak_torque == pytest.approx(10.5)


def test_guard_removes_motion_into_the_load_and_retreats_along_it():
    c = WrenchGuardConfig(retreat_speed=0.02)
    g = WrenchGuard(c)
    # External force along -y: the tool is pushing into something at +y.
    block = g.assess([0, -70, 0, 0, 0, 0])
    lin, _ = g.constrain([0.001, 0.002, 0.0], [0, 0, 0], block, DT)
    np.testing.assert_allclose(lin, [0.001, 0.0, 0.0])  # the push removed, the slide kept
    lin, _ = g.constrain([0.0, -0.001, 0.0], [0, 0, 0], block, DT)
    np.testing.assert_allclose(lin, [0.0, -0.001, 0.0])  # backing away is allowed
    retreat = g.assess([0, -90, 0, 0, 0, 0])
    lin, _ = g.constrain([0.0, 0.002, 0.0], [0, 0, 0], retreat, DT)
    np.testing.assert_allclose(lin, [0.0, -0.02 * DT, 0.0])
    stop = WrenchGuard(WrenchGuardConfig(action=GuardAction.STOP))
    lin, ang = stop.constrain(
        [0.001, 0.002, 0.0], [0.1, 0, 0], stop.assess([0, -90, 0, 0, 0, 0]), DT
    )
    assert not lin.any() and not ang.any()
    mon = WrenchGuard(WrenchGuardConfig(action=GuardAction.MONITOR))
    lin, _ = mon.constrain([0, 0.002, 0], [0, 0, 0], mon.assess([0, -150, 0, 0, 0, 0]), DT)
    np.testing.assert_allclose(lin, [0, 0.002, 0])


def test_guard_config_checks_the_order_of_the_fractions():
    with pytest.raises(ConfigError, match="retreat_fraction"):
        WrenchGuardConfig(block_fraction=0.8, retreat_fraction=0.7)
    with pytest.raises(ConfigError, match="action"):
        WrenchGuardConfig(action="explode")
    with pytest.raises(ConfigError, match="force_limit"):
        WrenchGuardConfig(force_limit=-1)


def test_layer_blocks_a_push_into_a_growing_load():
    layer = SafetyLayer(SafetyConfig(), DT)
    layer.reset(_pose())
    goal = _pose((0.0, 0.1, 0.0))
    for _ in range(300):
        layer.command(goal, np.zeros(6))
    y0 = layer.T_world_cmd[1, 3]
    assert layer.limiter.linear_velocity[1] > 0.2
    # Contact: 70 N back along -y. The command stops moving in +y at once.
    for _ in range(50):
        T = layer.command(goal, [0, -70.0, 0, 0, 0, 0])
    assert layer.status.guard_level is GuardLevel.BLOCK
    assert T[1, 3] - y0 < 0.25 * DT + 1e-12
    assert layer.limiter.linear_velocity[1] <= 1e-12


def test_layer_holds_when_the_wrench_is_not_finite():
    layer = SafetyLayer(SafetyConfig(limits=CartesianLimits()), DT)
    layer.reset(_pose())
    for _ in range(200):
        layer.command(_pose((0.3, 0, 0)), np.zeros(6))
    stop = layer.hold_pose()
    for _ in range(400):
        T = layer.command(_pose((0.3, 0, 0)), [np.nan] * 6)
    assert layer.status.wrench_rejected
    np.testing.assert_allclose(T, stop, atol=1e-9)


def test_layer_accepts_only_fresh_valid_targets():
    layer = SafetyLayer(SafetyConfig(target_timeout=0.1), DT)
    assert layer.accept_target(1.0, _pose(), 0.95)
    assert not layer.accept_target(1.0, _pose(), 0.8) and layer.status.target_stale
    assert not layer.accept_target(1.0, None, 1.0) and layer.status.target_stale
    bad = _pose()
    bad[0, 3] = np.nan
    assert not layer.accept_target(1.0, bad, 1.0) and layer.status.target_rejected


def test_safety_config_from_dict_names_the_source():
    c = SafetyConfig.from_dict({"limits": {"linear_speed": 0.1}, "target_timeout": 0.2})
    assert c.limits.linear_speed == 0.1 and c.target_timeout == 0.2
    with pytest.raises(ConfigError, match=r"arm.yaml: linear_speed"):
        SafetyConfig.from_dict({"limits": {"linear_speed": -1}}, source="arm.yaml")
    with pytest.raises(ConfigError, match=r"arm.yaml: safety"):
        SafetyConfig.from_dict({"bogus": 1}, source="arm.yaml")
