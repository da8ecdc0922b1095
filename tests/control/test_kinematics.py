"""The IK's own arm model: same forward kinematics as the simulated cell, Jacobian equal to
finite differences, and no coupling to the simulator's state."""

import mujoco
import numpy as np
import pytest

from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.robots.sim.sim import SimCell


@pytest.fixture(scope="module")
def cell():
    return SimCell()


@pytest.mark.parametrize("arm", ["left", "right"])
def test_forward_kinematics_matches_the_cell(cell, arm):
    mount = next(a for a in cell.config.arms if a.name == arm)
    kin = ArmKinematics(T_world_base_from_mount(mount.base_pos, mount.base_yaw))
    rng = np.random.default_rng(1)
    sim_arm = cell.arms[arm]
    import mujoco

    for _ in range(10):
        q = rng.uniform(kin.limits.lower, kin.limits.upper)
        cell.data.qpos[sim_arm._qadr] = q
        mujoco.mj_kinematics(cell.model, cell.data)
        np.testing.assert_allclose(kin.fk(q), cell.T_world_site(sim_arm.tcp_site), atol=1e-12)
        np.testing.assert_allclose(kin.T_world_ft(), cell.T_world_site(sim_arm.ft_site), atol=1e-12)
    cell.reset()


def test_jacobian_matches_finite_differences():
    kin = ArmKinematics(T_world_base_from_mount((0.3, -0.5, 0.0), 1.2))
    from unsnap.control.fast_so3 import rotvec_between

    rng = np.random.default_rng(2)
    J = np.zeros((6, 7))
    for _ in range(5):
        q = rng.uniform(kin.limits.lower, kin.limits.upper)
        kin.update(q)
        kin.jacobian_into(J)
        T0 = kin.T_world_tcp()
        h = 1e-7
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = h
            T1 = kin.fk(q + dq)
            num = np.concatenate(
                [(T1[:3, 3] - T0[:3, 3]) / h, np.array(rotvec_between(T1[:3, :3], T0[:3, :3])) / h]
            )
            np.testing.assert_allclose(J[:, i], num, atol=1e-6)


def test_model_has_seven_joints_and_leaves_the_simulator_alone(cell):
    before = cell.data.qpos.copy()
    kin = ArmKinematics(T_world_base_from_mount((-0.55, -0.75, 0.0), np.pi / 2))
    assert kin.model.nq == kin.model.nv == 7
    kin.fk(np.ones(7) * 0.3)
    np.testing.assert_array_equal(cell.data.qpos, before)


def test_update_at_the_same_joints_is_skipped_and_a_new_one_is_not():
    kin = ArmKinematics(T_world_base_from_mount((0.3, -0.5, 0.0), 1.2))
    ref = ArmKinematics(T_world_base_from_mount((0.3, -0.5, 0.0), 1.2))
    rng = np.random.default_rng(3)
    J, Jr = np.zeros((6, 7)), np.zeros((6, 7))
    qs = [rng.uniform(kin.limits.lower, kin.limits.upper) for _ in range(4)]
    for q in (qs[0], qs[0].copy(), qs[1], qs[0], list(qs[0]), qs[2], qs[2], qs[3]):
        kin.update(q)
        ref.data.qpos[:] = q  # the reference always recomputes
        mujoco.mj_kinematics(ref.model, ref.data)
        mujoco.mj_comPos(ref.model, ref.data)
        np.testing.assert_array_equal(kin.T_world_tcp(), ref.T_world_tcp())
        np.testing.assert_array_equal(kin.T_world_ft(), ref.T_world_ft())
        np.testing.assert_array_equal(kin.tcp_position_view, ref.data.site_xpos[ref._tcp])
        np.testing.assert_array_equal(
            kin.tcp_rotation_view, ref.data.site_xmat[ref._tcp].reshape(3, 3)
        )
        kin.jacobian_into(J)
        mujoco.mj_jacSite(ref.model, ref.data, Jr[:3], Jr[3:], ref._tcp)
        np.testing.assert_array_equal(J, Jr)
    # An update the cache would wrongly skip raises as before: wrong length.
    with pytest.raises(ValueError):
        kin.update(np.zeros(6))


def test_a_copy_computes_on_its_own_data() -> None:
    """deepcopy (a session branched mid-run) gives kinematics and an IK whose cached views
    are of the copy's own buffers: updating the copy moves the copy's TCP only."""
    import copy

    from unsnap.control.ik import DifferentialIK

    kin = ArmKinematics(np.eye(4))
    ik = DifferentialIK(kin)
    q = np.array([0.1, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
    kin.update(q)
    twin_ik = copy.deepcopy(ik)
    twin = twin_ik.kin
    before = kin.tcp_position_view.copy()
    twin.update(q + 0.2)
    assert np.array_equal(kin.tcp_position_view, before)
    np.testing.assert_array_equal(twin.tcp_position_view, twin.data.site_xpos[twin._tcp])
    assert not np.allclose(twin.tcp_position_view, before)
    assert np.shares_memory(twin_ik._Jp, twin_ik._J) and np.shares_memory(twin_ik._Jr, twin_ik._J)
    # one step of the copy's IK equals a fresh IK's at the same joints and target
    T = kin.fk(q + 0.05)
    fresh = DifferentialIK(ArmKinematics(np.eye(4)))
    a = twin_ik.step(q + 0.2, T, 0.01, q)
    b = fresh.step(q + 0.2, T, 0.01, q)
    np.testing.assert_array_equal(a.q, b.q)
