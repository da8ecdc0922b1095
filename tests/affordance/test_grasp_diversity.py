"""Diversity of the ranking: the first k grasps lie on k distinct contact pairs, each pair's
best pose first; pair ids ignore finger order, rotation and depth."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.affordance.grasp_diversity import distinct_pairs, diverse_order, pair_ids
from unsnap.affordance.grasp_primitives import primitive
from unsnap.affordance.grasp_shapes import blob
from unsnap.affordance.grasps import GraspPlannerConfig, plan_grasps, table_obstacle


def test_diverse_order_takes_every_groups_best_before_any_second_best():
    group = np.array([0, 0, 0, 1, 1, 2])
    quality = np.array([0.9, 0.8, 0.7, 0.85, 0.1, 0.2])
    order = diverse_order(group, quality)
    assert order.tolist() == [0, 3, 5, 1, 4, 2]


@pytest.mark.parametrize(
    "name, make",
    [("box", lambda: primitive("box:0.04,0.035,0.1")), ("blob", lambda: blob(0))],
)
def test_top_k_grasps_are_k_distinct_pairs(name, make):
    gs = plan_grasps(make(), part_name=name)
    n_pairs = gs.meta["counts"]["distinct_pairs"]
    assert n_pairs == distinct_pairs(gs) and n_pairs >= 10
    for k in (1, 5, 10, min(20, n_pairs)):
        assert distinct_pairs(gs.top(k)) == k
    # every pair's first grasp comes before any pair's second
    pid = pair_ids(gs.unique())
    first_seen = np.r_[True, [pid[i] not in pid[:i] for i in range(1, len(pid))]]
    assert np.all(first_seen[:n_pairs]) and not first_seen[n_pairs:].any()


def test_quality_order_alone_repeats_pairs():
    # the problem the ranking solves: the best 20 poses by quality alone come from few pairs
    # (each pair at many rotations about its axis)
    gs = plan_grasps(blob(0), config=GraspPlannerConfig(max_candidates=100_000))
    u = gs.unique()
    by_quality = u.take(np.argsort(-u.quality, kind="stable")[:20])
    assert distinct_pairs(by_quality) < 10
    assert distinct_pairs(gs.top(20)) == 20


def test_pair_ids_ignore_finger_order_rotation_and_depth():
    gs = plan_grasps(primitive("box:0.04,0.035,0.1"))  # 400 grasps on 144 pairs
    pid = pair_ids(gs)
    # both finger orders of a grasp share its pair
    assert np.all(pid[0::2] == pid[1::2])
    # a pair's grasps share their contacts but differ in pose
    u = gs.unique()
    pu = pair_ids(u)
    for p in np.unique(pu):
        rows = np.flatnonzero(pu == p)
        assert np.allclose(u.contacts[rows], u.contacts[rows[0]])
    assert len(pu) > np.unique(pu).size


def test_cli_reports_distinct_pairs_and_numbers_them():
    import re

    import typer
    from typer.testing import CliRunner

    from unsnap.affordance.grasp_cli import grasps

    app = typer.Typer()
    app.command("grasps")(grasps)
    app.callback()(lambda: None)
    r = CliRunner().invoke(app, ["grasps", "box:0.04,0.035,0.1", "--no-cache", "--top", "5"])
    assert r.exit_code == 0, r.output
    flat = " ".join(r.output.split())
    m = re.search(r"(\d+) grasps on primitive .*?obstacles\): (\d+) distinct contact pairs", flat)
    assert m is not None, r.output
    box = primitive("box:0.04,0.035,0.1")
    same = plan_grasps(box, obstacles=[table_obstacle(-0.05)])  # what the CLI plans
    assert (int(m.group(1)), int(m.group(2))) == (400, same.meta["counts"]["distinct_pairs"])
    # the table's pair column: the best five grasps are on pairs 1..5
    rows = re.findall(r"^\W*(\d+)\W+(\d+)\W+0\.\d{3}", r.output, flags=re.M)
    assert [(int(a), int(b)) for a, b in rows] == [(i, i) for i in range(1, 6)], r.output


@pytest.mark.parametrize("seed", range(6))
def test_lazy_order_equals_the_full_order_of_the_free_candidates(seed):
    from unsnap.affordance.grasp_diversity import lazy_diverse_order

    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 300))
    group = rng.integers(0, int(rng.integers(1, 40)), n)
    quality = np.round(rng.random(n), 2)  # ties too
    free = rng.random(n) < rng.random()
    asked: list[int] = []

    def is_free(idx):
        asked.extend(idx.tolist())
        return free[idx]

    limit = int(rng.integers(1, 120))
    order, n_asked, n_free = lazy_diverse_order(group, quality, is_free, limit=limit)
    f = np.flatnonzero(free)
    expected = f[diverse_order(group[f], quality[f])][:limit]
    np.testing.assert_array_equal(order, expected)
    assert n_asked == len(asked) == len(set(asked)) <= n  # nobody is asked twice
    assert n_free == int(free[asked].sum())
