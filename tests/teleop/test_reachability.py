"""Reachable grasp candidates: the IK's answer, remembered by its inputs."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.control.kinematics import ArmKinematics
from unsnap.teleop import reachability


@pytest.fixture
def arm() -> tuple[ArmKinematics, np.ndarray, np.ndarray]:
    kin = ArmKinematics(np.eye(4))
    q = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])
    kin.update(q)
    near = kin.T_world_tcp().copy()
    near[:3, 3] += [0.03, 0.0, -0.02]  # a few centimetres from the TCP: reachable
    far = near.copy()
    far[:3, 3] = [3.0, 0.0, 0.5]  # 3 m away: beyond the arm's 0.82 m reach
    return kin, q, np.stack([near, far])


def test_the_mask_is_the_iks_answer_and_is_remembered(arm, monkeypatch) -> None:
    kin, q, T = arm
    reachability._CACHE.clear()
    calls = []
    real = reachability._reachable

    def counted(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(reachability, "_reachable", counted)
    first = reachability.reachable_mask(kin, q, T, pregrasp_distance=0.05)
    assert first.tolist() == [True, False]
    first[:] = False  # the caller's copy: the remembered answer is not changed
    again = reachability.reachable_mask(kin, q, T, pregrasp_distance=0.05)
    assert again.tolist() == [True, False] and len(calls) == 1
    # any input that differs asks the IK again
    reachability.reachable_mask(kin, q + 1e-9, T, pregrasp_distance=0.05)
    reachability.reachable_mask(kin, q, T, pregrasp_distance=0.06)
    T2 = T.copy()
    T2[0, 0, 3] += 1e-9
    reachability.reachable_mask(kin, q, T2, pregrasp_distance=0.05)
    T_base = np.eye(4)
    T_base[0, 3] = 0.5  # the same arm mounted 0.5 m along x
    reachability.reachable_mask(ArmKinematics(T_base), q, T, pregrasp_distance=0.05)
    assert len(calls) == 5


def test_the_memory_is_bounded(arm) -> None:
    kin, q, T = arm
    reachability._CACHE.clear()
    for i in range(reachability.CACHE_SIZE + 3):
        reachability.reachable_mask(kin, q, T[:1], pregrasp_distance=0.05 + 1e-3 * i)
    assert len(reachability._CACHE) == reachability.CACHE_SIZE


def test_a_reach_a_joint_limit_stops_is_not_followed(arm) -> None:
    """The IK converges to both ends of a sweep past the base column, but a hand's
    straight reach from one to the other (the tool's orientation kept) takes the wrist
    through the column: the elbow's limit holds the gripper off the path, longer than
    the range-of-motion monitor allows. Such a candidate is not shown."""
    from unsnap.control.ik import DifferentialIK

    kin, q, T = arm
    ik = DifferentialIK(kin)
    kin.update(q)
    T_now = kin.T_world_tcp().copy()
    assert reachability.follows(ik, q, T_now, T[0])  # a few centimetres: followed
    a, b = T_now.copy(), T_now.copy()
    a[:3, 3], b[:3, 3] = (0.25, 0.5, 0.4), (0.25, -0.5, 0.4)
    ok, q_a = reachability.converge(ik, q, a)
    assert ok
    assert reachability.converge(ik, q_a, b)[0]  # the end alone is reachable
    kin.update(q_a)
    assert not reachability.follows(ik, q_a, kin.T_world_tcp().copy(), b)


def test_a_fast_reach_is_followed_as_the_limiter_shapes_it(arm, monkeypatch) -> None:
    """A hand that is at the goal at once: the controller's Cartesian limiter turns the
    gripper at its angular limit and moves it at its linear one, so the turn ends long
    before the travel and the arm takes another path through joint space than a slow
    reach along the line. Here the slow reach keeps 4 deg from every joint limit, the
    limited one comes closer: the candidate is not shown."""
    from unsnap.control.cartesian_limiter import CartesianLimits
    from unsnap.control.fast_so3 import exp_rotvec
    from unsnap.control.ik import DifferentialIK

    kin, q, _ = arm
    ik = DifferentialIK(kin)
    kin.update(q)
    T_now = kin.T_world_tcp().copy()
    goal = T_now.copy()
    goal[:3, 3] += (0.192, -0.136, -0.032)
    goal[:3, :3] = np.asarray(exp_rotvec(0.236, -1.445, 0.262)).dot(T_now[:3, :3])
    assert reachability.converge(ik, q, goal)[0]
    lo, hi = ik.joint_bounds

    def closest(targets, steps: int) -> float:
        """The smallest distance of any joint to the IK's range on the way [rad]."""
        qq, least = q.copy(), np.inf
        for T in targets:
            for _ in range(steps):
                qq = ik.step(qq, T, reachability.FOLLOW_DT, q).q
            least = min(least, float(np.min(qq - lo)), float(np.min(hi - qq)))
        return least

    reach = reachability.MinJerkReach(T_now, goal, 0.0, 1.0)
    slow = closest((reach(i / 60) for i in range(1, 61)), reachability.FOLLOW_STEPS)
    fast = closest(reachability._limited_reach(T_now, goal, CartesianLimits()), 1)
    assert slow > reachability.FOLLOW_JOINT_MARGIN > fast
    assert not reachability.follows(ik, q, T_now, goal)
    # judged by the slow reach alone it would be shown
    monkeypatch.setattr(reachability, "_limited_reach", lambda *a: iter(()))
    assert reachability.follows(ik, q, T_now, goal)
