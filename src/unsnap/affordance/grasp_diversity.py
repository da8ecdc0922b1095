"""Diversity of grasp candidates: which candidates share a contact pair, and a ranking whose
first k candidates are k distinct contact pairs.

The rule: a contact pair is the two contacts the fingers touch. Every gripper rotation about
the closing axis, every depth offset and both finger orders of one pair are one pair. Pairs
the planner found twice (midpoints within half the sample spacing and axes within 10 deg,
`grasp_antipodal.dedupe_pairs`) are already merged, so distinct pairs differ by at least
that much.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from unsnap.affordance.grasp_set import GraspSet

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
B = NDArray[np.bool_]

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


def lazy_diverse_order(
    group: I64,
    quality: F64,
    is_free: Callable[[I64], B],
    *,
    limit: int,
    all_below: float = 0.5,
) -> tuple[I64, int, int]:
    """The first `limit` of `diverse_order` over the candidates that `is_free` accepts,
    asking it only about those needed: each group's candidates best first, until every
    group has as many free ones as the tiers that fill `limit` take (the rest cannot
    enter). Returns (order (<= limit,) indices into all candidates, candidates asked,
    free among them); the same order as `diverse_order` on the free candidates.
    is_free: (k,) candidate indices -> (k,) bool, asked in batches: a group still short of
    free candidates asks for twice as many next time, so a part whose poses mostly collide
    takes a few rounds, not one per pose; and when fewer than `all_below` of the first
    round's candidates are free, the rest are asked at once (most would be needed)."""
    n = len(quality)
    by_quality = np.argsort(-quality, kind="stable")
    g = np.asarray(group)[by_quality]
    within = np.argsort(g, kind="stable")  # by group, each group best first
    ranked = by_quality[within]  # candidates, grouped, best first in each group
    gs = g[within]
    start = np.flatnonzero(np.r_[True, gs[1:] != gs[:-1]]) if n else np.zeros(0, np.int64)
    end = np.r_[start[1:], n].astype(np.int64)
    nxt = start.astype(np.int64)  # next candidate to ask, per group
    n_free = np.zeros(len(start), dtype=np.int64)
    free_at = np.zeros(n, dtype=bool)  # by position in `ranked`
    step = np.ones(len(start), dtype=np.int64)  # how many a group asks for next
    asked = 0
    need = 1
    while True:
        active = np.flatnonzero((n_free < need) & (nxt < end))
        if len(active) == 0:
            if int(np.minimum(n_free, need).sum()) >= limit or bool((nxt >= end).all()):
                break
            need += 1
            continue
        take = np.minimum(step[active], end[active] - nxt[active])
        owner = np.repeat(active, take)
        pos = np.repeat(nxt[active] - np.cumsum(take) + take, take) + np.arange(int(take.sum()))
        ok = np.asarray(is_free(ranked[pos]), dtype=bool)
        asked += len(pos)
        free_at[pos[ok]] = True
        n_free += np.bincount(owner[ok], minlength=len(start))
        nxt[active] += take
        step[active] *= 2
        if asked == len(pos) and ok.mean() < all_below:
            rest = np.flatnonzero(~free_at)
            rest = rest[rest >= np.repeat(nxt, end - start)[rest]]  # not asked yet
            ok = np.asarray(is_free(ranked[rest]), dtype=bool)
            asked += len(rest)
            free_at[rest[ok]] = True
            break
    free = np.sort(ranked[free_at])  # in index order, so ties break as in diverse_order
    if len(free) == 0:
        return np.zeros(0, dtype=np.int64), asked, 0
    # the free candidates found, in diverse order: the tiers below `need` are complete (each
    # group's free candidates were asked best first, without gaps); the later tiers are not,
    # but come after `limit`
    sub = diverse_order(np.asarray(group)[free], quality[free])
    return free[sub][:limit], asked, len(free)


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
