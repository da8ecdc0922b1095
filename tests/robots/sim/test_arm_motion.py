"""Joint position servos: bounded-speed motion to far goals, clipping, refusal of bad input."""

import numpy as np
import pytest

from unsnap.robots.sim.sim import SimCell


def test_far_step_settles_within_half_degree_and_never_exceeds_speed_limits():
    cell = SimCell()
    arm = cell.arms["right"]
    q0 = arm.read_state().q
    goal = q0 + np.radians([60, 40, -70, 50, 90, -60, 120])
    result = arm.send_joint_command(goal)
    assert result.rate_limited and not result.any_clipped
    vmax = arm.limits.velocity
    peak = np.zeros(7)
    for _ in range(4000):  # 4 s
        cell.step()
        peak = np.maximum(peak, np.abs(arm.read_state().dq))
    err = np.degrees(np.abs(arm.read_state().q - goal))
    assert err.max() < 0.5, err
    assert np.all(peak <= vmax), np.degrees(peak) / np.degrees(vmax)
    # It did move at a good fraction of the rated speed, not crawl.
    assert np.max(peak / vmax) > 0.8


def test_command_outside_limits_is_clipped_and_reported():
    cell = SimCell()
    arm = cell.arms["left"]
    lim = arm.limits
    q = np.array([3.5, 0.1, -3.5, 0.2, 0.0, 2.5, 0.0])
    r = arm.send_joint_command(q)
    np.testing.assert_array_equal(r.clipped, [True, False, True, False, False, True, False])
    assert r.any_clipped and "joint limits" in r.reason
    assert r.sent[0] == pytest.approx(lim.upper[0])
    assert r.sent[2] == pytest.approx(lim.lower[2])
    assert r.sent[5] == pytest.approx(lim.upper[5])
    cell.run_for(5.0)
    q_meas = arm.read_state().q
    assert np.all(q_meas <= lim.upper + 1e-3) and np.all(q_meas >= lim.lower - 1e-3)


@pytest.mark.parametrize("bad", [[np.nan] * 7, [0.0] * 6, [0, 0, np.inf, 0, 0, 0, 0]])
def test_non_finite_or_malformed_command_is_rejected_and_arm_holds(bad):
    cell = SimCell()
    arm = cell.arms["left"]
    q_before = arm.read_state().q
    r = arm.send_joint_command(bad)
    assert r.rejected and "holding" in r.reason
    cell.run_for(0.5)
    assert np.abs(arm.read_state().q - q_before).max() < 1e-3


def test_same_seed_gives_identical_runs_and_other_seed_other_noise():
    def run(seed):
        from unsnap.robots.sim.cell import CellConfig

        cell = SimCell(CellConfig(seed=seed))
        arm = cell.arms["left"]
        arm.send_joint_command(arm.read_state().q + 0.3)
        out = []
        for _ in range(5):
            cell.run_for(0.1)
            s = arm.read_state()
            out.append(np.concatenate([s.q, s.wrench_mount]))
        return np.array(out)

    a, b, c = run(3), run(3), run(4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[:, 7:], c[:, 7:])
    np.testing.assert_allclose(a[:, :7], c[:, :7], atol=1e-9)  # noise only in the sensor
