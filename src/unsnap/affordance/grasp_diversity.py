"""Diversity of grasp candidates: which candidates share a contact pair, and a ranking whose
first k candidates are k distinct contact pairs.

The rule: a contact pair is the two contacts the fingers touch. Every gripper rotation about
the closing axis, every depth offset and both finger orders of one pair are one pair. Pairs
the planner found twice (midpoints within half the sample spacing and axes within 10 deg,
`grasp_antipodal.dedupe_pairs`) are already merged, so distinct pairs differ by at least
that much.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from unsnap.affordance.grasp_set import GraspSet

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

KEY_RESOLUTION = 1e-7  # [m] contacts equal to this resolution are the same contact


def diverse_order(group: I64, quality: F64) -> I64:
    """Indices that order candidates by tier, then quality: first the best candidate of
    every group (best group first), then every group's second best, and so on; within a
    group the order is by quality. group, quality: (n,)."""
    n = len(quality)
    by_quality = np.argsort(-quality, kind="stable")
    g = np.asarray(group)[by_quality]
    within = np.lexsort((np.arange(n), g))  # by group, each group best first
    tier = np.empty(n, dtype=np.int64)
    gs = g[within]
    start = np.flatnonzero(np.r_[True, gs[1:] != gs[:-1]])
    tier[within] = np.arange(n) - np.repeat(start, np.diff(np.r_[start, n]))
    return by_quality[np.lexsort((np.arange(n), tier))]


def pair_ids(grasps: GraspSet) -> I64:
    """(n,) an id per candidate, equal for candidates on the same contact pair (either
    finger order), numbered in order of first appearance (0 = the best pair)."""
    if len(grasps) == 0:
        return np.zeros(0, dtype=np.int64)
    k = np.round(np.asarray(grasps.contacts, float) / KEY_RESOLUTION).astype(np.int64)
    a, b = k[:, 0], k[:, 1]
    diff = a - b
    first = np.argmax(diff != 0, axis=1)
    swap = diff[np.arange(len(k)), first] > 0
    lo = np.where(swap[:, None], b, a)
    hi = np.where(swap[:, None], a, b)
    _, first_row, inverse = np.unique(
        np.concatenate([lo, hi], axis=1), axis=0, return_index=True, return_inverse=True
    )
    inverse = inverse.reshape(-1)
    rank = np.empty(len(first_row), dtype=np.int64)
    rank[np.argsort(first_row, kind="stable")] = np.arange(len(first_row))
    return rank[inverse]


def distinct_pairs(grasps: GraspSet) -> int:
    """Number of distinct contact pairs among the candidates."""
    return int(np.unique(pair_ids(grasps)).size)
