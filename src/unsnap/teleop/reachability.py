"""Which grasp candidates an arm can actually reach: the affordance shows only those.

A candidate counts as reachable when the arm's own differential IK, run from the arm's
current joints toward the pre-grasp pose and then the grasp pose, converges to both within
tolerance without ending on a joint limit, and when it can follow the operator's reach to
it: the straight line (and the shortest turn) from the gripper's pose now to the grasp,
the path a hand that reaches for the ghost takes (`teleop.operator`), without a joint limit
holding it off the path for as long as the range-of-motion monitor allows
(`control.range_of_motion`: an arm that is stopped there fails the session). Converging
alone is not enough: the IK can reach a pose by swinging the base joint half a turn, which
a hand's straight reach never does. This is the same IK the controller runs, so "shown"
and "reachable" agree.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict

import numpy as np

from unsnap.control.ik import DifferentialIK
from unsnap.control.kinematics import ArmKinematics
from unsnap.control.range_of_motion import RangeOfMotionConfig
from unsnap.geometry.se3 import F64
from unsnap.teleop.session_config import SessionConfig
from unsnap.teleop.trajectory import MinJerkReach

# The operator's reach, followed: waypoints along it and IK steps of `dt` per waypoint.
FOLLOW_WAYPOINTS = 60
FOLLOW_STEPS = 4
FOLLOW_DT = 0.01  # [s]


def converge(
    ik: DifferentialIK,
    q0: F64,
    T_world_tcp: F64,
    *,
    iters: int = 300,
    dt: float = 0.01,
    tol: tuple[float, float] = (0.002, math.radians(2.0)),
) -> tuple[bool, F64]:
    """Iterate the IK toward the pose; (converged without a joint limit, final joints)."""
    q = np.asarray(q0, dtype=float).copy()
    posture = q.copy()
    for _ in range(iters):
        r = ik.step(q, T_world_tcp, dt, posture)
        q = r.q
        if r.position_error < tol[0] and r.orientation_error < tol[1]:
            return not r.joint_limited, q
    return False, q


def follows(
    ik: DifferentialIK,
    q0: F64,
    T_start: F64,
    T_goal: F64,
    *,
    rom: RangeOfMotionConfig | None = None,
    control_period: float = SessionConfig.control_period,
) -> bool:
    """Can the IK follow the straight reach from T_start to T_goal (4, 4) from joints q0?
    False when a joint limit holds the TCP off the path, by more than the range-of-motion
    tolerances `rom`, for as long as its `ticks` of the session's `control_period` [s]."""
    c = rom or RangeOfMotionConfig()
    limit_steps = max(1, round(c.ticks * control_period / FOLLOW_DT))
    reach = MinJerkReach(T_start, T_goal, 0.0, 1.0)
    q = np.asarray(q0, dtype=float).copy()
    posture = q.copy()
    run = 0
    for i in range(1, FOLLOW_WAYPOINTS + 1):
        T = reach(i / FOLLOW_WAYPOINTS)
        for _ in range(FOLLOW_STEPS):
            r = ik.step(q, T, FOLLOW_DT, posture)
            q = r.q
            off = (
                r.position_error > c.position_tolerance
                or r.orientation_error > c.orientation_tolerance
            )
            run = run + 1 if (r.joint_limited and off) else 0
            if run >= limit_steps:
                return False
    return True


# Answers of `reachable_mask` by their inputs: the trials of an experiment in one worker
# process ask the same question (the same arm, start joints and candidates) each time, and
# the IK takes about a second per arm.
_CACHE: OrderedDict[bytes, np.ndarray] = OrderedDict()
CACHE_SIZE = 16


def _key(kin: ArmKinematics, q_start: F64, T: F64, *settings: object) -> bytes:
    h = hashlib.sha256()
    for a in (kin.T_world_base, np.asarray(q_start, dtype=float), np.asarray(T, dtype=float)):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr((kin.params, T.shape, *settings)).encode())
    return h.digest()


def reachable_mask(
    kin: ArmKinematics,
    q_start: F64,
    T_world_tcp: F64,
    *,
    pregrasp_distance: float,
    rom: RangeOfMotionConfig | None = None,
    control_period: float = SessionConfig.control_period,
) -> np.ndarray:
    """(n,) bool for (n, 4, 4) TCP candidates (remembered for the same arm, start joints,
    candidates and settings). rom and control_period [s]: the arm controller's
    range-of-motion monitor and rate, which the reach must not trip (`follows`)."""
    T_all = np.asarray(T_world_tcp, dtype=float)
    rom = rom or RangeOfMotionConfig()
    key = _key(kin, q_start, T_all, float(pregrasp_distance), rom, float(control_period))
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit.copy()
    out = _reachable(kin, q_start, T_all, pregrasp_distance, rom, control_period)
    _CACHE[key] = out.copy()
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return out


def _reachable(
    kin: ArmKinematics,
    q_start: F64,
    T_world_tcp: F64,
    pregrasp_distance: float,
    rom: RangeOfMotionConfig,
    control_period: float,
) -> np.ndarray:
    ik = DifferentialIK(kin)
    kin.update(np.asarray(q_start, dtype=float))
    T_now = kin.T_world_tcp().copy()
    out = np.zeros(len(T_world_tcp), dtype=bool)
    for i, T in enumerate(np.asarray(T_world_tcp, dtype=float)):
        T_pre = T.copy()
        T_pre[:3, 3] -= pregrasp_distance * T[:3, 2]
        ok, q = converge(ik, q_start, T_pre)
        if ok:
            ok, _ = converge(ik, q, T, iters=100)
        out[i] = ok and follows(ik, q_start, T_now, T, rom=rom, control_period=control_period)
    return out
