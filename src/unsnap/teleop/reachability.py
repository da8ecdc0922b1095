"""Which grasp candidates an arm can actually reach: the affordance shows only those.

A candidate counts as reachable when the arm's own differential IK, run from the arm's
current joints toward the pre-grasp pose and then the grasp pose, converges to both within
tolerance without ending on a joint limit. This is the same IK the controller runs, so
"shown" and "reachable" agree.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict

import numpy as np

from unsnap.control.ik import DifferentialIK
from unsnap.control.kinematics import ArmKinematics
from unsnap.geometry.se3 import F64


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


# Answers of `reachable_mask` by their inputs: the trials of an experiment in one worker
# process ask the same question (the same arm, start joints and candidates) each time, and
# the IK takes about a second per arm.
_CACHE: OrderedDict[bytes, np.ndarray] = OrderedDict()
CACHE_SIZE = 16


def _key(kin: ArmKinematics, q_start: F64, T: F64, pregrasp_distance: float) -> bytes:
    h = hashlib.sha256()
    for a in (kin.T_world_base, np.asarray(q_start, dtype=float), np.asarray(T, dtype=float)):
        h.update(np.ascontiguousarray(a).tobytes())
    h.update(repr((kin.params, float(pregrasp_distance), T.shape)).encode())
    return h.digest()


def reachable_mask(
    kin: ArmKinematics,
    q_start: F64,
    T_world_tcp: F64,
    *,
    pregrasp_distance: float,
) -> np.ndarray:
    """(n,) bool for (n, 4, 4) TCP candidates (remembered for the same arm, start joints,
    candidates and pre-grasp distance)."""
    T_all = np.asarray(T_world_tcp, dtype=float)
    key = _key(kin, q_start, T_all, pregrasp_distance)
    hit = _CACHE.get(key)
    if hit is not None:
        _CACHE.move_to_end(key)
        return hit.copy()
    out = _reachable(kin, q_start, T_all, pregrasp_distance)
    _CACHE[key] = out.copy()
    while len(_CACHE) > CACHE_SIZE:
        _CACHE.popitem(last=False)
    return out


def _reachable(
    kin: ArmKinematics, q_start: F64, T_world_tcp: F64, pregrasp_distance: float
) -> np.ndarray:
    ik = DifferentialIK(kin)
    out = np.zeros(len(T_world_tcp), dtype=bool)
    for i, T in enumerate(np.asarray(T_world_tcp, dtype=float)):
        T_pre = T.copy()
        T_pre[:3, 3] -= pregrasp_distance * T[:3, 2]
        ok, q = converge(ik, q_start, T_pre)
        if ok:
            ok, _ = converge(ik, q, T, iters=100)
        out[i] = ok
    return out
