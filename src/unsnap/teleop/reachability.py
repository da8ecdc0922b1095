"""Which grasp candidates an arm can actually reach: the affordance shows only those.

A candidate counts as reachable when the arm's own differential IK, run from the arm's
current joints toward the pre-grasp pose and then the grasp pose, converges to both within
tolerance without ending on a joint limit, and when it can follow the operator's reach to
it, slow or fast (`follows`): the straight line (and the shortest turn) from the gripper's
pose now to the grasp, the path a hand that reaches for the ghost takes
(`teleop.operator`), and the path the controller's Cartesian limiter makes of a hand that
is there at once, without a joint limit holding it off the path for as long as the
range-of-motion monitor allows (`control.range_of_motion`: an arm that is stopped there
fails the session) and without coming close to one on the way. Converging
alone is not enough: the IK can reach a pose by swinging the base joint half a turn, which
a hand's straight reach never does. This is the same IK the controller runs, so "shown"
and "reachable" agree.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from collections.abc import Iterator

import numpy as np

from unsnap.control.cartesian_limiter import CartesianLimiter, CartesianLimits
from unsnap.control.fast_so3 import rotvec_between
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
FOLLOW_SETTLE = 1.0  # [s] a fast reach is followed this long after the command arrived
ARRIVED = 1e-12  # [m, -] the limited command is on the goal
# How far inside the IK's joint range a followed reach must stay (the IK's own margin is
# 2 deg): the operator's aim and the tracker's noise move the path by a few millimetres,
# which near the elbow's limit is a degree or more.
FOLLOW_JOINT_MARGIN = math.radians(4.0)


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
    limits: CartesianLimits | None = None,
) -> bool:
    """Can the IK follow the operator's reach from T_start to T_goal (4, 4) from joints q0?

    Two reaches bound what a hand does: a slow one, which the command follows exactly (the
    min-jerk line with the shortest turn), and a fast one, a hand already at the goal, which
    the command approaches at the controller's Cartesian `limits` (position and turn each
    at its own limit, so the turn ends long before the travel and the path through joint
    space is another one). Each fails when a joint limit holds the TCP off the path, by
    more than the range-of-motion tolerances `rom`, for its `ticks` of the session's
    `control_period` [s], or when a joint comes within `FOLLOW_JOINT_MARGIN` of the IK's
    range on the way: a reach that only just clears a limit is missed by a hand a few
    millimetres off the line."""
    c = rom or RangeOfMotionConfig()
    limit_steps = max(1, round(c.ticks * control_period / FOLLOW_DT))
    lo, hi = ik.joint_bounds
    lo, hi = lo + FOLLOW_JOINT_MARGIN, hi - FOLLOW_JOINT_MARGIN
    q_start = np.asarray(q0, dtype=float)

    def along(targets: Iterator[F64], steps: int) -> bool:
        q = q_start.copy()
        run = 0
        for T in targets:
            for _ in range(steps):
                r = ik.step(q, T, FOLLOW_DT, q_start)
                q = r.q
                off = (
                    r.position_error > c.position_tolerance
                    or r.orientation_error > c.orientation_tolerance
                )
                run = run + 1 if (r.joint_limited and off) else 0
                if run >= limit_steps:
                    return False
            if (q < lo).any() or (q > hi).any():
                return False
        return True

    reach = MinJerkReach(T_start, T_goal, 0.0, 1.0)
    slow = (reach(i / FOLLOW_WAYPOINTS) for i in range(1, FOLLOW_WAYPOINTS + 1))
    if not along(slow, FOLLOW_STEPS):
        return False
    return along(_limited_reach(T_start, T_goal, limits or CartesianLimits()), 1)


def _limited_reach(T_start: F64, T_goal: F64, limits: CartesianLimits) -> Iterator[F64]:
    """The commands a Cartesian limiter gives, every FOLLOW_DT, toward a goal that is
    there from the start, until it has arrived, then the goal for FOLLOW_SETTLE [s] while
    the arm settles on it (at most the time to arrive at the speed limits, plus that)."""
    lim = CartesianLimiter(limits, FOLLOW_DT)
    lim.reset(T_start)
    goal = T_goal[:3, 3]
    dist = float(np.linalg.norm(goal - T_start[:3, 3]))
    turn = float(np.linalg.norm(rotvec_between(T_goal[:3, :3], T_start[:3, :3])))
    settle = round(FOLLOW_SETTLE / FOLLOW_DT)
    t_max = dist / limits.linear_speed + turn / limits.angular_speed + FOLLOW_SETTLE
    for _ in range(int(t_max / FOLLOW_DT) + 1):
        T = lim.step(T_goal)
        yield T
        if (
            float(np.abs(lim.p - goal).max()) < ARRIVED
            and float(np.abs(lim.R - T_goal[:3, :3]).max()) < ARRIVED
        ):
            break  # landed: from here on the limiter gives the goal to the last bits
    else:
        return
    for _ in range(settle):
        yield T_goal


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
    limits: CartesianLimits | None = None,
) -> np.ndarray:
    """(n,) bool for (n, 4, 4) TCP candidates (remembered for the same arm, start joints,
    candidates and settings). rom and control_period [s]: the arm controller's
    range-of-motion monitor and rate, which the reach must not trip; limits: its Cartesian
    limits, which shape a fast reach (`follows`)."""
    T_all = np.asarray(T_world_tcp, dtype=float)
    rom = rom or RangeOfMotionConfig()
    limits = limits or CartesianLimits()
    key = _key(kin, q_start, T_all, float(pregrasp_distance), rom, float(control_period), limits)
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit.copy()
    out = _reachable(kin, q_start, T_all, pregrasp_distance, rom, control_period, limits)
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
    limits: CartesianLimits,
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
        out[i] = ok and follows(
            ik, q_start, T_now, T, rom=rom, control_period=control_period, limits=limits
        )
    return out
