"""The affordance the session shows, computed from an assembly's geometry: grasp
candidates per part (affordance/grasps) and the target part's disassembly arrows
(affordance/directions), both in the part's own frame."""

from __future__ import annotations

import math

import numpy as np

from unsnap.affordance.directions import estimate_directions
from unsnap.affordance.grasp_assembly import plan_assembly_grasps
from unsnap.assembly.model import Assembly
from unsnap.geometry.se3 import transform_inverse
from unsnap.models.hande import HANDE
from unsnap.teleop.session import PartAffordance
from unsnap.teleop.view import Arrow

# [m] shortest arrow the session follows (the pull guide takes up the next arrow after
# this much travel along one). It is not a drawing rule: every view draws arrows by
# viz.sources.display_steps (0.08-0.25 m), whatever their length here.
MIN_ARROW = 0.02
# [m] grasps on the target part farther than this from the pull line are not offered: a
# pinch far off the line through the hooks' centre turns the part in the fingers (the
# pads' torsional friction holds ~2 N m, an off-centre pull makes tens).
MAX_PULL_OFFSET = 0.15


def part_affordances(
    assembly: Assembly, *, parts: tuple[str, ...] | None = None
) -> dict[str, PartAffordance]:
    """Candidates (one finger order per grasp, best first) for every part, and arrows for
    the assembly's target part."""
    out: dict[str, PartAffordance] = {}
    report = estimate_directions(assembly, assembly.target)
    for name in parts or tuple(assembly.parts):
        gs, T_world_part = plan_assembly_grasps(assembly, name)
        u = gs.unique()
        if name == assembly.target and len(u):
            d = report.direction
            T_w = u.poses_in(T_world_part)
            tcp = T_w[:, :3, 3] + HANDE.tcp_offset * T_w[:, :3, 2]
            rel = tcp - d.pull_point_world
            along = rel @ d.direction_world
            off = np.linalg.norm(rel - np.outer(along, d.direction_world), axis=1)
            near = off < MAX_PULL_OFFSET
            if near.any():
                u = u.take(np.flatnonzero(near))
        arrows: tuple[Arrow, ...] = ()
        peak = math.nan
        if name == assembly.target:
            T_part_world = transform_inverse(T_world_part)
            R, p = T_part_world[:3, :3], T_part_world[:3, 3]
            arr = []
            for a in report.direction.arrows:
                length = float(np.linalg.norm(a.vector))
                if length < 1e-9:
                    continue
                arr.append(Arrow(R @ a.start + p, R @ (a.vector / length), max(length, MIN_ARROW)))
            # Chain the arrows again after lengthening: each starts at the previous tip.
            for i in range(1, len(arr)):
                arr[i] = Arrow(arr[i - 1].tip, arr[i].direction, arr[i].length)
            arrows = tuple(arr)
            peak = report.direction.peak_force
        out[name] = PartAffordance(
            body=name,
            T_part_gripper=u.T_part_gripper,
            quality=u.quality,
            arrows=arrows,
            peak_force=peak,
        )
    return out
