"""ArmController logic on a perfect servo: bad inputs never move the arm, stale inputs
hold, a hand jump is a bounded motion, out-of-reach targets stop the arm at its limit."""

from __future__ import annotations

import numpy as np
import pytest

from tests.control.kinematic_arm import DT, KinematicArm
from unsnap.control.arm_controller import ArmControllerConfig
from unsnap.control.dual_arm_controller import DualArmController
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.control.modes import ArmMode
from unsnap.errors import ConfigError
from unsnap.models.iiwa import home_configuration
from unsnap.robots.base import ArmState
from unsnap.robots.sim.cell import CellConfig


def _speeds(poses):
    p = np.array([T[:3, 3] for T in poses])
    v = np.diff(p, axis=0) / DT
    return np.linalg.norm(v, axis=1), np.linalg.norm(np.diff(v, axis=0) / DT, axis=1)


def _moving_arm():
    arm = KinematicArm()
    goal = arm.T_home.copy()
    goal[:3, 3] += (0.0, 0.3, 0.0)
    for _ in range(300):  # cruising toward it
        arm.tick(goal)
    return arm, goal


@pytest.mark.parametrize(
    "bad",
    [
        np.full((4, 4), np.nan),
        np.diag([1.0, 1.0, 1.0, 0.0]),
        np.array([[1.0, 0, 0, np.inf], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]]),
    ],
)
def test_a_bad_target_is_rejected_without_moving(bad):
    arm = KinematicArm()
    q0 = arm.q.copy()
    for _ in range(200):
        out = arm.tick(bad)
    assert out.status.target_rejected and out.status.holding
    np.testing.assert_array_equal(arm.q, q0)


def test_a_bad_target_while_moving_stops_the_arm_within_the_limits():
    arm, _goal = _moving_arm()
    poses = [arm.tcp()]
    for _ in range(500):
        out = arm.tick(np.full((4, 4), np.nan))
        poses.append(arm.tcp())
    v, a = _speeds(poses)
    lim = arm.ctl.config.safety.limits
    assert v[-50:].max() < 1e-6  # stopped
    assert v.max() <= lim.linear_speed + 1e-3 and a.max() <= lim.linear_acceleration * 1.1
    assert out.status.holding


@pytest.mark.parametrize("field", ["q", "t"])
def test_a_non_finite_state_holds_the_last_command(field):
    arm, goal = _moving_arm()
    q_last = arm.q.copy()
    s = arm.state()
    s = ArmState(
        t=np.nan if field == "t" else s.t,
        q=np.full(7, np.nan) if field == "q" else s.q,
        dq=s.dq,
        q_cmd=s.q_cmd,
        wrench_mount=s.wrench_mount,
    )
    out = arm.tick(goal, state=s)
    assert out.status.state_rejected
    np.testing.assert_array_equal(out.q, q_last)


def test_a_state_that_stops_updating_holds():
    arm, goal = _moving_arm()
    frozen = arm.state()
    outs = [arm.tick(goal, state=frozen) for _ in range(40)]  # the backend went quiet
    timeout = arm.ctl.config.safety.state_timeout
    assert not outs[0].status.state_rejected
    assert outs[-1].status.state_rejected
    n_ok = sum(not o.status.state_rejected for o in outs)
    assert n_ok == pytest.approx(timeout / DT, abs=2)
    np.testing.assert_array_equal(outs[-1].q, outs[-2].q)


def test_a_non_finite_wrench_holds_and_freezes_the_admittance():
    arm = KinematicArm()
    arm.ctl.set_mode(ArmMode.HYBRID)
    for _ in range(300):
        out = arm.tick(arm.T_home, np.array([0, 20.0, 0, 0, 0, 0]))
    x = out.correction.copy()
    for _ in range(300):
        out = arm.tick(arm.T_home, np.array([0, np.nan, 0, 0, 0, 0]))
    assert out.status.wrench_rejected and out.status.holding
    np.testing.assert_array_equal(out.correction, x)


def test_a_stale_target_holds_and_a_fresh_one_resumes():
    arm, goal = _moving_arm()
    timeout = arm.ctl.config.safety.target_timeout
    t_last = arm.t
    poses = []
    for _ in range(600):
        out = arm.tick(goal, target_time=t_last)  # the same old target, never refreshed
        poses.append(arm.tcp())
    assert out.status.target_stale and out.status.holding
    v, _ = _speeds(poses)
    assert v[-50:].max() < 1e-6  # stopped short of the goal
    assert np.linalg.norm(arm.tcp()[:3, 3] - goal[:3, 3]) > 0.05
    # It kept going for the timeout, then braked: it stopped within that distance.
    lim = arm.ctl.config.safety.limits
    s_timeout = lim.linear_speed * timeout + lim.linear_speed**2 / (2 * lim.linear_acceleration)
    travelled = np.linalg.norm(poses[-1][:3, 3] - poses[0][:3, 3])
    assert travelled <= s_timeout + 1e-3
    for _ in range(3000):
        out = arm.tick(goal)
    assert not out.status.holding
    np.testing.assert_allclose(arm.tcp()[:3, 3], goal[:3, 3], atol=1e-5)


def test_a_03m_hand_step_is_a_bounded_motion():
    arm = KinematicArm()
    goal = arm.T_home.copy()
    goal[:3, 3] += (0.3, 0.0, 0.0)
    poses = [arm.tcp()]
    for _ in range(2500):
        out = arm.tick(goal)
        poses.append(arm.tcp())
    v, a = _speeds(poses)
    lim = arm.ctl.config.safety.limits
    # The TCP (FK of the joint command) within the Cartesian limits, not only the pose command.
    assert v.max() <= lim.linear_speed * (1 + 1e-3)
    assert a.max() <= lim.linear_acceleration * 1.05
    np.testing.assert_allclose(arm.tcp()[:3, 3], goal[:3, 3], atol=1e-5)
    assert not out.status.range_of_motion_exceeded


def test_out_of_reach_target_stops_the_arm_at_its_limit_and_recovers():
    arm = KinematicArm()
    far = arm.T_home.copy()
    far[:3, 3] += (0.0, 1.2, 0.2)
    flagged_at = None
    for k in range(8000):
        out = arm.tick(far)
        if out.status.range_of_motion_exceeded and flagged_at is None:
            flagged_at = k
    assert flagged_at is not None
    lim = arm.kin.limits
    assert np.all(arm.q >= lim.lower) and np.all(arm.q <= lim.upper)
    # The command does not run away from the arm: at most the windup (plus the one step
    # taken from there this tick) ahead of it.
    gap = np.linalg.norm(out.T_world_cmd[:3, 3] - arm.tcp()[:3, 3])
    step = arm.ctl.config.safety.limits.linear_speed * DT
    assert gap <= arm.ctl.config.windup_position + step
    q_stop = arm.q.copy()
    for _ in range(100):
        arm.tick(far)
    assert np.abs(arm.q - q_stop).max() < 1e-3  # it stays at the limit
    # Bring the hand back: the flag clears and the arm follows.
    for _ in range(8000):
        out = arm.tick(arm.T_home)
    assert not out.status.range_of_motion_exceeded
    np.testing.assert_allclose(arm.tcp()[:3, 3], arm.T_home[:3, 3], atol=1e-4)


def test_tick_before_reset_and_bad_config_are_refused():
    mount = CellConfig().arms[0]
    from unsnap.control.arm_controller import ArmController

    ctl = ArmController(ArmKinematics(T_world_base_from_mount(mount.base_pos, mount.base_yaw)))
    q = home_configuration()
    with pytest.raises(ConfigError, match="reset"):
        ctl.tick(0.0, np.eye(4), ArmState(0.0, q, q * 0, q, np.zeros(6)), None)
    with pytest.raises(ConfigError, match="posture"):
        ArmControllerConfig(posture=(0.0,) * 6)
    with pytest.raises(ConfigError, match="blend_time"):
        ArmControllerConfig(blend_time=-1.0)


def test_dual_arm_controller_is_two_independent_arms():
    arms = {a.name: a for a in CellConfig().arms}
    kins = {
        n: ArmKinematics(T_world_base_from_mount(m.base_pos, m.base_yaw)) for n, m in arms.items()
    }
    dual = DualArmController.build(kins)
    q = home_configuration()
    states = {n: ArmState(0.0, q, q * 0, q, np.zeros(6)) for n in arms}
    dual.reset(states)
    dual.set_mode("left", ArmMode.LOCKED)
    T_r = kins["right"].fk(q)
    T_r[:3, 3] += (0.0, 0.05, 0.0)
    qs = {n: q.copy() for n in arms}
    for k in range(1000):
        t = k * DT
        st = {n: ArmState(t, qs[n], q * 0, qs[n], np.zeros(6)) for n in arms}
        out = dual.tick(t, {"right": T_r, "left": None}, st, {})
        qs = {n: o.q for n, o in out.items()}
    assert out["left"].status.mode is ArmMode.LOCKED
    np.testing.assert_allclose(qs["left"], q, atol=1e-9)
    np.testing.assert_allclose(kins["right"].fk(qs["right"])[:3, 3], T_r[:3, 3], atol=1e-5)
    with pytest.raises(ConfigError, match="no arm"):
        dual.set_mode("middle", ArmMode.HYBRID)


def test_config_from_a_yaml_section_names_the_file_and_the_field():
    c = ArmControllerConfig.from_dict(
        {
            "admittance": {"mass": [10, 1], "stiffness": [2000, 50], "damping_ratio": 1.0},
            "safety": {"wrench": {"force_limit": 80.0}, "target_timeout": 0.2},
            "ik": {"posture_gain": 2.0},
            "blend_time": 0.5,
        },
        source="cell.yaml",
    )
    assert c.safety.wrench.force_limit == 80.0 and c.ik.posture_gain == 2.0
    for bad, field in (
        ({"admittance": {"mass": 0, "damping": 1, "stiffness": 1}}, r"mass\[x\]"),
        ({"safety": {"limits": {"linear_speed": -1}}}, "linear_speed"),
        ({"ik": {"gain": 3}}, "gain"),
        ({"speed": 1}, "unknown keys"),
    ):
        with pytest.raises(
            ConfigError, match=rf"^cell.yaml: {field}|^cell.yaml: controller: {field}"
        ):
            ArmControllerConfig.from_dict(bad, source="cell.yaml")


def test_tune_pull_runs_the_admittance_in_the_release_frame_with_tuned_gains():
    from unsnap.control.impedance_tuner import TunerConfig

    u = np.array([0.0, -1.0, 1.0]) / np.sqrt(2.0)
    arm = KinematicArm(ArmControllerConfig(tuner=TunerConfig(across_ratio=2.0)))
    arm.ctl.tune_pull(direction=u, release_force=62.2, mount_rating=150.0)
    arm.ctl.set_mode(ArmMode.HYBRID)
    p0, outs, f = arm.T_home[:3, 3].copy(), [], np.zeros(6)
    for i in range(800):  # the hand pulls at 40 mm/s into a 20 kN/m wall
        T = arm.T_home.copy()
        T[:3, 3] += u * 0.04 * i * DT
        outs.append(arm.tick(T, f))
        f = np.concatenate(
            [-2.0e4 * max((outs[-1].T_world_cmd[:3, 3] - p0) @ u, 0.0) * u, np.zeros(3)]
        )
    tu = outs[-1].tuning
    assert tu is not None and tu.budget == pytest.approx(90.0)
    np.testing.assert_allclose(tu.frame[:, 0], u)
    # the gains left the defaults: softer along than across, heavier and better damped
    assert tu.gains.stiffness[0] < tu.gains.stiffness[1]
    assert tu.gains.damping[0] > ArmControllerConfig().admittance.damping[0]
    assert tu.estimated and tu.stiffness_estimate[0] == pytest.approx(2.0e4, rel=0.15)
    # the arm yields along -u, the way the wall pushes it
    assert outs[-1].correction[:3] @ u < -1e-3
    # without a tuner the command is refused with the field named
    with pytest.raises(ConfigError, match="tuner"):
        KinematicArm().ctl.tune_pull(direction=u, release_force=60.0, mount_rating=150.0)
