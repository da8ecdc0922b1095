"""Grasp planning speed and quality: the built-in condenser cover, a box, generated curved
parts (ellipsoid, torus, scan-like blobs; `grasp_shapes`) and rounded boxes of about 1e3,
1e4 and 1e5 faces. Per part: faces, time (split by stage), grasps, distinct contact pairs,
% of grasps with both normals inside the mu = 0.4 and 0.5 cones, the cached-lookup time;
with --physics N the fraction of the N best (distinct pairs) that hold in the shake on the
part's convex decomposition and the AUC of the quality score for predicting hold over the
shaken grasps; with --physics-all M also how many of the best M distinct pairs of a curved
part hold at all (the bound on the top N's fraction). Ends with how planning time grows
with the face count (slope of log time vs log faces; 1 = linear) and a table of all parts.

Run: python benchmarks/grasps.py [--repeat 3] [--physics 20 [--physics-all 100]]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from typing import Any

import numpy as np

from unsnap.affordance.grasp_antipodal import cone_cosines
from unsnap.affordance.grasp_config import GraspPlannerConfig, ScoreWeights
from unsnap.affordance.grasp_primitives import primitive, rounded_box
from unsnap.affordance.grasp_shapes import curved_shapes
from unsnap.affordance.grasps import GraspPlanner, plan_grasps

STAGES = (
    "prepare",
    "facets",
    "sampling",
    "rays",
    "patch",
    "poses",
    "collision",
    "scoring",
    "output",
)


def in_cone(gs: Any, mu: float) -> float:
    """Fraction of grasps whose two normals both lie inside the cone of half-angle atan(mu)."""
    u = gs.unique()
    if len(u) == 0:
        return float("nan")
    c1, c2 = cone_cosines(u.contacts[:, 0], u.normals[:, 0], u.contacts[:, 1], u.normals[:, 1])
    c = float(np.cos(np.arctan(mu)))
    return float(np.mean((c1 >= c) & (c2 >= c)))


def auc(score: Any, label: Any) -> float:
    """Area under the ROC curve of `score` for the boolean `label` (Mann-Whitney, ties half)."""
    s, y = np.asarray(score, float), np.asarray(label, bool)
    pos, neg = s[y], s[~y]
    if len(pos) == 0 or len(neg) == 0:
        return float("nan")
    diff = pos[:, None] - neg[None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


def _cases() -> list[tuple[str, Any, list[Any], Any]]:
    cases = []
    try:
        from unsnap.affordance.grasp_assembly import part_and_obstacles
        from unsnap.assembly import load_builtin

        asm = load_builtin()
        mesh, obstacles, T = part_and_obstacles(asm, asm.target)
        cases.append((f"cover ({asm.target})", mesh, obstacles, T))
    except ImportError as e:  # the assembly package is optional for this benchmark
        print(f"(no built-in assembly: {e})")
    cases.append(("box 40x35x100", primitive("box:0.04,0.035,0.1"), [], np.eye(4)))
    for name, mesh in curved_shapes().items():
        cases.append((name, mesh, [], np.eye(4)))
    for faces in (1_000, 10_000, 100_000):
        m = rounded_box((0.045, 0.035, 0.09), faces=faces, roundness=0.35)
        cases.append((f"rounded box ~{faces:.0e}", m, [], np.eye(4)))
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per case; the median is shown")
    ap.add_argument("--physics", type=int, default=0, help="lift-and-shake the N best per case")
    ap.add_argument(
        "--physics-all",
        type=int,
        default=0,
        help="also shake the best grasp of each of up to N distinct pairs per curved part: how "
        "many of its pairs can hold at all (the bound on the top-k's hold fraction)",
    )
    ap.add_argument(
        "--curved-hold-weight",
        type=float,
        default=None,
        help="weight of the hold term on curved surfaces (default: the planner's, "
        f"{ScoreWeights().curved_hold:g}; 0 ranks curved pairs as flat ones)",
    )
    args = ap.parse_args()
    cfg = GraspPlannerConfig()
    if args.curved_hold_weight is not None:
        cfg = GraspPlannerConfig(weights=ScoreWeights(curved_hold=args.curved_hold_weight))

    rows = []
    shaken: list[tuple[float, bool]] = []
    for name, mesh, obstacles, T in _cases():
        runs = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            gs = plan_grasps(
                mesh, obstacles=obstacles, R_world_part=T[:3, :3], part_name=name, config=cfg
            )
            runs.append((time.perf_counter() - t0, gs))
        wall = statistics.median(r[0] for r in runs)
        gs = min(runs, key=lambda r: abs(r[0] - wall))[1]
        planner = GraspPlanner(cfg)
        planner.plan(mesh, obstacles=obstacles)
        t0 = time.perf_counter()
        planner.plan(mesh, obstacles=obstacles)
        cached = time.perf_counter() - t0
        c = gs.meta["counts"]
        row: dict[str, Any] = {
            "name": name,
            "faces": len(mesh.faces),
            "time": wall,
            "grasps": gs.n_grasps,
            "pairs": c["distinct_pairs"],
            "cone": in_cone(gs, 0.4),
            "hold": float("nan"),
            "auc": float("nan"),
            "bound": "",
        }
        rows.append(row)
        print(f"\n{name}: {len(mesh.faces)} faces, {len(obstacles)} obstacles")
        print(
            f"  {wall * 1e3:8.1f} ms (median of {args.repeat}), {gs.n_grasps} grasps kept of "
            f"{c['collision_free']} collision-free of {c['checked_poses']} checked / {c['poses']} "
            f"poses from {c['pairs']} pairs, "
            f"{c['samples']} samples ({c['samples_surface']} on curved faces)"
        )
        print(
            f"  pairs: {c['antipodal_pairs']} antipodal, {c['rejected_patch']} failed the pad "
            f"patch test, {c['merged_repeats']} repeats merged, {c['pairs_on_curved_surface']} "
            "on a curved surface"
        )
        print(
            f"  {c['poses'] / wall:10.0f} poses/s   {c['collision_free'] / wall:8.0f} collision-free/s   "
            f"cached lookup {cached * 1e3:.2f} ms ({wall / max(cached, 1e-9):.0f}x faster)"
        )
        t = gs.meta["timings_s"]
        print("  stages [ms]: " + "  ".join(f"{s} {t.get(s, 0.0) * 1e3:.1f}" for s in STAGES))
        print(
            f"  collision stages: palm ray rejected {c['rejected_palm_ray']}, lattice "
            f"{c['rejected_lattice']}, fcl checked {c['checked_fcl']} (rejected {c['rejected_fcl']}, "
            f"containment {c['rejected_containment']})"
        )
        budget = 0.5 * max(1.0, len(mesh.faces) / 3000)
        print(
            f"  {gs.n_grasps} grasps on {c['distinct_pairs']} distinct contact pairs; in the "
            f"mu = 0.4 cone {in_cone(gs, 0.4):.0%}, mu = 0.5 {in_cone(gs, 0.5):.0%}; "
            f"budget (0.5 s per 3k faces, at least 0.5 s) {budget:.2f} s: "
            f"{'met' if wall <= budget else 'NOT met'}"
        )
        if args.physics and gs.n_grasps and len(mesh.faces) <= 20_000:
            from unsnap.robots.sim.grasp_physics import hold_fraction

            frac, trials = hold_fraction(mesh, gs, top=args.physics)
            best = gs.top(args.physics)
            held = [t.held for t in trials]
            shaken.extend(zip(best.quality, held, strict=True))
            row["hold"], row["auc"] = frac, auc(best.quality, held)
            print(
                f"  physics: {sum(held)}/{len(trials)} of the best distinct grasps held "
                f"({frac:.0%}); quality AUC for hold {row['auc']:.2f}"
            )
            if args.physics_all and c["pairs_on_curved_surface"]:
                n = min(args.physics_all, c["distinct_pairs"])
                _, every = hold_fraction(mesh, gs, top=n)
                k = sum(t.held for t in every)
                row["bound"] = f"{k}/{n}"
                print(
                    f"  of its {n} best distinct pairs {k} hold: the top {args.physics} can hold "
                    f"at most {min(k, args.physics)}/{min(n, args.physics)}"
                )

    gen = [(r["faces"], r["time"]) for r in rows if r["name"].startswith("rounded")]
    if len(gen) >= 2:
        x = np.log([f for f, _ in gen])
        y = np.log([w for _, w in gen])
        slope = float(np.polyfit(x, y, 1)[0])
        print(
            f"\ngrowth: time ~ faces^{slope:.2f} over {gen[0][0]}..{gen[-1][0]} faces (1.00 = linear)"
        )
        for (f0, w0), (f1, w1) in itertools.pairwise(gen):
            print(f"  {f0} -> {f1} faces (x{f1 / f0:.1f}): time x{w1 / w0:.2f}")
    if shaken:
        q, h = zip(*shaken, strict=True)
        print(
            f"\nquality vs hold over all {len(shaken)} shaken grasps: AUC {auc(q, h):.2f}, "
            f"held {np.mean(h):.0%}"
        )
    cover = [r for r in rows if r["name"].startswith("cover")]
    if cover:
        w = cover[0]["time"]
        print(
            f"cover: {w * 1e3:.0f} ms = {w:.2f} of the 1 s aim ({'met' if w < 1.0 else 'NOT met'})"
        )
    top = args.physics or 20
    print(
        f"\n{'part':24s} {'faces':>6s} {'time ms':>8s} {'grasps':>6s} {'pairs':>5s} "
        f"{'in cone':>7s} {f'hold top {top}':>11s} {'AUC':>5s} {'can hold':>8s}"
    )
    for r in rows:
        print(
            f"{r['name']:24s} {r['faces']:6d} {r['time'] * 1e3:8.0f} {r['grasps']:6d} "
            f"{r['pairs']:5d} {r['cone']:7.0%} {r['hold']:11.0%} {r['auc']:5.2f} {r['bound']:>8s}"
        )


if __name__ == "__main__":
    main()
