"""Modes: POSITION / HYBRID / LOCKED, and switching between them without a jump."""

from __future__ import annotations

import numpy as np
import pytest

from tests.control.kinematic_arm import DT, KinematicArm
from unsnap.control.modes import ArmMode, BumplessBlend, smoothstep5
from unsnap.errors import ConfigError


def test_smoothstep5_is_monotone_with_flat_ends():
    s = np.linspace(0, 1, 1001)
    y = np.array([smoothstep5(v) for v in s])
    assert y[0] == 0.0 and y[-1] == 1.0 and np.all(np.diff(y) >= 0)
    h = 1e-6
    assert smoothstep5(h) < 1e-15 and 1.0 - smoothstep5(1 - h) < 1e-15


def test_blend_starts_at_the_last_output_and_ends_at_the_new_reference():
    b = BumplessBlend(0.5)
    last, new = np.eye(4), np.eye(4)
    last[:3, 3] = (0.1, 0.0, 0.0)
    b.start(last, new, t=2.0)
    np.testing.assert_allclose(b.apply(new, 2.0), last)
    np.testing.assert_allclose(b.apply(new, 2.25)[0, 3], 0.05)
    np.testing.assert_allclose(b.apply(new, 2.5), new)
    assert not b.active


def _max_step(poses):
    p = np.array([T[:3, 3] for T in poses])
    return np.linalg.norm(np.diff(p, axis=0), axis=1).max()


def test_hybrid_to_position_to_locked_and_back_never_jumps():
    arm = KinematicArm()
    T_hat = arm.T_home.copy()
    push = np.array([0.0, 30.0, 0.0, 0.0, 0.0, 0.5])  # a steady pull on the gripper
    lim = arm.ctl.config.safety.limits
    refs, cmds, tcps = [], [], []

    def run(n, wrench, target=T_hat):
        for _ in range(n):
            out = arm.tick(target, wrench)
            refs.append(out.T_world_ref)
            cmds.append(out.T_world_cmd)
            tcps.append(arm.tcp())
        return out

    run(100, push)  # POSITION ignores the pull
    np.testing.assert_allclose(arm.tcp()[:3, 3], T_hat[:3, 3], atol=1e-6)
    arm.ctl.set_mode(ArmMode.HYBRID)
    out = run(1500, push)  # the correction builds up to F / K
    assert out.status.mode is ArmMode.HYBRID
    K = arm.ctl.config.admittance.stiffness[1]
    db = arm.ctl.config.admittance.force_deadband
    assert out.correction[1] == pytest.approx((30.0 - db) / K, rel=0.02)
    arm.ctl.set_mode(ArmMode.POSITION)  # with the pull still on: correction fades out
    run(800, push)
    np.testing.assert_allclose(arm.tcp()[:3, 3], T_hat[:3, 3], atol=1e-5)
    arm.ctl.set_mode(ArmMode.LOCKED)
    T_lock = arm.tcp()
    away = T_hat.copy()
    away[:3, 3] += (0.2, -0.1, 0.1)
    run(500, push, target=away)  # the operator moves away: the locked arm stays
    np.testing.assert_allclose(arm.tcp(), T_lock, atol=1e-6)
    arm.ctl.set_mode(ArmMode.POSITION)
    run(2500, push, target=away)  # and follows again once unlocked
    np.testing.assert_allclose(arm.tcp()[:3, 3], away[:3, 3], atol=1e-5)
    # No jump anywhere: per-tick motion of reference and command bounded.
    assert _max_step(cmds) <= lim.linear_speed * DT + 1e-9
    assert _max_step(tcps) <= lim.linear_speed * DT + 1e-6
    assert _max_step(refs[:-2500]) < 0.2 * DT  # the fades are gentle (the jump to `away`
    # after unlocking is the operator's, bounded above by the limiter)


def test_locking_holds_the_pose_of_that_tick_even_with_stale_or_bad_targets():
    arm = KinematicArm()
    arm.ctl.set_mode(ArmMode.LOCKED)
    arm.tick(arm.T_home)
    q0 = arm.q.copy()
    bad = np.full((4, 4), np.nan)
    for target in (None, bad, arm.T_home + 0.0):
        out = arm.tick(target, target_time=-10.0)
        np.testing.assert_allclose(out.q, q0, atol=1e-12)


def test_unknown_mode_is_refused():
    arm = KinematicArm()
    with pytest.raises(ConfigError, match="mode"):
        arm.ctl.set_mode("impedance")
