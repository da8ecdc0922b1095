"""Grasp planning speed: the built-in condenser cover and generated parts of about 1e3, 1e4
and 1e5 faces, with the time split by stage, candidates per second, the cached-lookup time,
and how planning time grows with the face count (slope of log time vs log faces; 1 = linear).

Run: python benchmarks/grasps.py [--repeat 3] [--physics 0]
"""

from __future__ import annotations

import argparse
import itertools
import statistics
import time
from typing import Any

import numpy as np

from unsnap.affordance.grasp_primitives import rounded_box
from unsnap.affordance.grasps import GraspPlanner, plan_grasps

STAGES = ("prepare", "facets", "sampling", "rays", "poses", "collision", "scoring", "output")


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
    for faces in (1_000, 10_000, 100_000):
        m = rounded_box((0.045, 0.035, 0.09), faces=faces, roundness=0.35)
        cases.append((f"rounded box ~{faces:.0e}", m, [], np.eye(4)))
    return cases


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per case; the median is shown")
    ap.add_argument("--physics", type=int, default=0, help="lift-and-shake the N best per case")
    args = ap.parse_args()

    rows = []
    for name, mesh, obstacles, T in _cases():
        runs = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            gs = plan_grasps(mesh, obstacles=obstacles, R_world_part=T[:3, :3], part_name=name)
            runs.append((time.perf_counter() - t0, gs))
        wall = statistics.median(r[0] for r in runs)
        gs = min(runs, key=lambda r: abs(r[0] - wall))[1]
        planner = GraspPlanner()
        planner.plan(mesh, obstacles=obstacles)
        t0 = time.perf_counter()
        planner.plan(mesh, obstacles=obstacles)
        cached = time.perf_counter() - t0
        c = gs.meta["counts"]
        rows.append((name, len(mesh.faces), wall, gs, cached))
        print(f"\n{name}: {len(mesh.faces)} faces, {len(obstacles)} obstacles")
        print(
            f"  {wall * 1e3:8.1f} ms (median of {args.repeat}), {gs.n_grasps} grasps kept of "
            f"{c['collision_free']} collision-free / {c['poses']} poses from {c['pairs']} pairs, "
            f"{c['samples']} samples at {c['spacing_m'] * 1e3:.1f} mm"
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
        if args.physics:
            from unsnap.affordance.grasp_physics import hold_fraction
            from unsnap.errors import MeshError

            try:
                frac, trials = hold_fraction(mesh, gs, top=args.physics)
            except MeshError as e:
                print(f"  physics: skipped ({e})")
            else:
                print(f"  physics: {sum(tr.held for tr in trials)}/{len(trials)} held ({frac:.0%})")

    gen = [(f, w) for n, f, w, _, _ in rows if n.startswith("rounded")]
    if len(gen) >= 2:
        x = np.log([f for f, _ in gen])
        y = np.log([w for _, w in gen])
        slope = float(np.polyfit(x, y, 1)[0])
        print(
            f"\ngrowth: time ~ faces^{slope:.2f} over {gen[0][0]}..{gen[-1][0]} faces (1.00 = linear)"
        )
        for (f0, w0), (f1, w1) in itertools.pairwise(gen):
            print(f"  {f0} -> {f1} faces (x{f1 / f0:.1f}): time x{w1 / w0:.2f}")
    cover = [r for r in rows if r[0].startswith("cover")]
    if cover:
        w = cover[0][2]
        print(
            f"cover: {w * 1e3:.0f} ms = {w:.2f} of the 1 s aim ({'met' if w < 1.0 else 'NOT met'})"
        )


if __name__ == "__main__":
    main()
