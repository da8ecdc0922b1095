"""Differential IK: convergence (pink style: the error falls at every step, then is tiny),
joint limits never exceeded, damping at singularities, and the range-of-motion signal."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.control.fast_so3 import exp_rotvec
from unsnap.control.ik import DifferentialIK, IKConfig
from unsnap.control.ik_mink import MinkIK
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.control.range_of_motion import RangeOfMotionMonitor
from unsnap.errors import ConfigError
from unsnap.robots.sim.cell import CellConfig

DT = 0.001
# The start of every IK test: fixed here, not the cell's home pose (which others tune), so
# the targets below stay reachable from it. The elbow is 16 deg from its limit: targets down
# and back toward the base are out of reach with this orientation.
Q_HOME = np.array([0.0, -0.34, 0.0, -1.82, 0.0, 0.88, 0.0])
MOUNTS = {a.name: a for a in CellConfig().arms}

# Reachable targets relative to the TCP at Q_HOME: translation [m] (world), rotation [rad].
REACHABLE = [
    ((0.10, 0.15, -0.10), (0.3, 0.0, 0.2)),
    ((-0.15, 0.10, 0.05), (0.0, -0.4, 0.0)),
    ((0.0, 0.25, 0.10), (0.0, 0.0, -0.6)),
    ((0.08, 0.10, -0.05), (0.2, 0.2, 0.2)),
    ((0.0, 0.0, 0.0), (0.0, 0.0, 1.2)),
]


def _kin(arm: str) -> ArmKinematics:
    m = MOUNTS[arm]
    return ArmKinematics(T_world_base_from_mount(m.base_pos, m.base_yaw))


@pytest.fixture(scope="module", params=["left", "right"])
def kin(request):
    return _kin(request.param)


def _target(kin, dp, dr):
    T = kin.fk(Q_HOME)
    T[:3, 3] += dp
    T[:3, :3] = exp_rotvec(*dr) @ T[:3, :3]
    return T


W_ROT = IKConfig().orientation_weight


def _weighted(r, w=W_ROT):
    return math.hypot(r.position_error, w * r.orientation_error)


def _converge(ik, T, q0, steps=4000):
    q = q0.copy()
    errors = []
    for _ in range(steps):
        r = ik.step(q, T, DT, q_posture=q0)
        errors.append(r)
        q = r.q
        if r.position_error < 1e-6 and r.orientation_error < 1e-6:
            break
    return q, errors


@pytest.mark.parametrize("dp,dr", REACHABLE)
def test_error_decreases_every_step_to_below_1mm_and_half_a_degree(kin, dp, dr):
    ik = DifferentialIK(kin)
    T = _target(kin, dp, dr)
    q, steps = _converge(ik, T, Q_HOME)
    w = [_weighted(r) for r in steps]
    assert all(b < a for a, b in itertools.pairwise(w)), "error rose at some step"
    final = ik.step(q, T, DT)  # error reported at q, before that step
    assert final.position_error < 1e-3
    assert math.degrees(final.orientation_error) < 0.5
    assert not any(r.joint_limited for r in steps)


@pytest.mark.parametrize("dp,dr", REACHABLE[:3])
def test_mink_reference_reaches_the_same_targets(dp, dr):
    # Same quality check on mink's QP, the solver the DLS was measured against.
    kin = _kin("left")
    T = _target(kin, dp, dr)
    dls_q, _ = _converge(DifferentialIK(kin), T, Q_HOME)
    mink = MinkIK(kin)
    q = Q_HOME.copy()
    for _ in range(3000):
        r = mink.step(q, T, DT, q_posture=Q_HOME)
        q = r.q
    r = mink.step(q, T, DT)
    assert r.position_error < 1e-3 and math.degrees(r.orientation_error) < 0.5
    np.testing.assert_allclose(kin.fk(q), kin.fk(dls_q), atol=1e-3)


targets = st.tuples(
    st.floats(-0.9, 0.9),
    st.floats(-0.9, 0.9),
    st.floats(-0.5, 1.2),
    st.floats(-np.pi, np.pi),
    st.floats(-np.pi, np.pi),
    st.floats(-np.pi, np.pi),
)


@settings(max_examples=40, deadline=None)
@given(target=targets, start=st.lists(st.floats(0.0, 1.0), min_size=7, max_size=7))
def test_joint_limits_are_never_exceeded(target, start):
    kin = _kin("right")
    c = IKConfig()
    ik = DifferentialIK(kin, c)
    lim = kin.limits
    lo, hi = lim.lower + c.limit_margin, lim.upper - c.limit_margin
    q = lo + np.array(start) * (hi - lo)
    T = np.eye(4)
    T[:3, :3] = exp_rotvec(*target[3:])
    T[:3, 3] = np.array(MOUNTS["right"].base_pos) + np.array(target[:3])
    vmax = c.velocity_fraction * lim.velocity * DT
    for _ in range(300):
        r = ik.step(q, T, DT, q_posture=Q_HOME)
        assert np.all(r.q >= lo - 1e-12) and np.all(r.q <= hi + 1e-12)
        assert np.all(np.abs(r.dq) <= vmax + 1e-12)
        q = r.q


def test_joints_outside_the_margin_may_only_move_back_in():
    kin = _kin("left")
    ik = DifferentialIK(kin)
    q = Q_HOME.copy()
    q[3] = kin.limits.lower[3] + 0.005  # inside the 2 deg margin
    T = _target(kin, (0.0, -0.2, -0.2), (0, 0, 0))  # pulls the elbow further in
    for _ in range(200):
        r = ik.step(q, T, DT)
        assert r.q[3] >= q[3] - 1e-15
        q = r.q


@pytest.mark.parametrize("arm", ["left", "right"])
def test_unreachable_target_stops_the_arm_at_its_limit_and_raises_range_of_motion(arm):
    kin = _kin(arm)
    ik = DifferentialIK(kin)
    rom = RangeOfMotionMonitor()
    T = _target(kin, (0.0, 1.5, 0.3), (0, 0, 0))  # 1.5 m beyond the home TCP
    q = Q_HOME.copy()
    flags = []
    for _ in range(4000):
        r = ik.step(q, T, DT, q_posture=Q_HOME)
        flags.append(rom.update(r.joint_limited or r.damped, r.position_error, r.orientation_error))
        q = r.q
    assert flags[-1], "range of motion not reported"
    assert not flags[0]  # reported after persisting, not at once
    # Stopped: the last steps barely move, and the TCP got as close as the arm allows.
    tail = [ik.step(q, T, DT, q_posture=Q_HOME) for _ in range(3)]
    assert max(np.abs(t.dq).max() for t in tail) < 2e-4
    lim = kin.limits
    assert np.all(q >= lim.lower) and np.all(q <= lim.upper)
    reach = np.linalg.norm(kin.fk(q)[:3, 3] - T[:3, 3])
    assert reach < 1.5 - 0.3  # moved a long way toward it


def test_reachable_target_does_not_raise_range_of_motion():
    kin = _kin("left")
    ik = DifferentialIK(kin)
    rom = RangeOfMotionMonitor()
    _, steps = _converge(ik, _target(kin, *REACHABLE[0]), Q_HOME)
    assert not any(
        rom.update(r.joint_limited or r.damped, r.position_error, r.orientation_error)
        for r in steps
    )


def test_steps_stay_bounded_through_a_singularity():
    # Stretched straight up: the arm is singular; a target beyond it must not blow up.
    kin = _kin("left")
    ik = DifferentialIK(kin)
    q = np.zeros(7)
    q[1] = q[3] = 1e-3
    T = kin.fk(q)
    T[:3, 3] += (0.0, 0.0, 0.2)
    damped = False
    for _ in range(500):
        r = ik.step(q, T, DT)
        damped |= r.damped
        assert np.all(np.isfinite(r.q))
        assert np.abs(r.dq).max() <= IKConfig().velocity_fraction * kin.limits.velocity.max() * DT
        q = r.q
    assert damped


def test_config_errors_name_the_field():
    with pytest.raises(ConfigError, match=r"gain: .*\(0, 1\]"):
        IKConfig(gain=1.5)
    with pytest.raises(ConfigError, match="velocity_fraction"):
        IKConfig(velocity_fraction=0.0)
