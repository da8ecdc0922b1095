"""The appliance of an `Assembly` as free bodies of the simulated cell.

Each part becomes one free body at its assembled pose, with its stated mass; its collision
shape is the exact box decomposition (`boxes.py`) of its mesh with the snap-fit
engagement regions (tongues, lips, windows) cut away: the hooks act through the snap-fit
force law (`snapfits.py`), not through contact with their lips.

Flexible walls. A box is rigid, but the thin walls of a moulded cover that slide along the
part they clip onto (the side and top flanges of the built-in cover) bend: pushed sideways
at a distance d from where they leave the catch part's face, a wall of thickness t and
modulus E is a plate cantilever of stiffness about k = 3 E I / d^3 with I = b t^3 / 12 and
a loaded width b ~ 2 d, so k = E t^3 / (2 d^2) (5.6 kN/m for 3 mm PP at 58 mm). Those
boxes get the contact time constant tau = sqrt(m / k) of the part's mass m on that spring
(MuJoCo's contact reference is mass-normalised), instead of the stiff 4 ms of every other
part geom. As rigid boxes a 0.5 mm sliding fit jams like a drawer when the cover yaws by a
degree, and the jam loads the gripper mount with a force no real flange could carry.
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import Any

import numpy as np

from unsnap.assembly.model import Assembly
from unsnap.geometry.se3 import matrix_to_quat, transform_inverse
from unsnap.robots.sim.boxes import box_decomposition
from unsnap.robots.sim.specs import BodySpec, GeomSpec, WeldSpec

PART_COLOURS = ((0.82, 0.83, 0.80, 1.0), (0.93, 0.93, 0.90, 0.55), (0.6, 0.7, 0.8, 1.0))
PART_FRICTION = (0.5, 0.005, 0.0001)
WALL_TIMECONST = (GeomSpec.solref[0], 0.05)  # [s] bounds of a flexible wall's time constant
WALL_PRIORITY = 1  # the wall's compliance governs its contacts (see GeomSpec.priority)
PLATE_RATIO = 0.25  # a box is a wall when its thinnest half size is below this x its largest


def _quat4(q: Any) -> tuple[float, float, float, float]:
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def appliance_bodies(assembly: Assembly) -> tuple[BodySpec, ...]:
    from unsnap.assembly.obstruction import body_meshes

    meshes = body_meshes(assembly)
    bodies = []
    for i, (name, part) in enumerate(assembly.parts.items()):
        mesh = meshes[name].copy()
        mesh.apply_transform(transform_inverse(part.T_world_part))
        centres, halves = box_decomposition(mesh)
        rgba = PART_COLOURS[1] if name == assembly.target else PART_COLOURS[i % 2 * 2]
        walls = flexible_walls(assembly, name, centres, halves)
        geoms = tuple(
            GeomSpec(
                "box",
                tuple(map(float, h)),
                pos=(float(c[0]), float(c[1]), float(c[2])),
                rgba=rgba,
                friction=PART_FRICTION,
                solref=(walls[j], 1.0) if j in walls else GeomSpec.solref,
                priority=WALL_PRIORITY if j in walls else GeomSpec.priority,
            )
            for j, (c, h) in enumerate(zip(centres, halves, strict=True))
        )
        T = part.T_world_part
        bodies.append(
            BodySpec(
                name=name,
                mass=part.mass,
                pos=(float(T[0, 3]), float(T[1, 3]), float(T[2, 3])),
                quat=_quat4(matrix_to_quat(T[:3, :3])),
                geoms=geoms,
            )
        )
    return tuple(bodies)


def flexible_walls(
    assembly: Assembly, name: str, centres: np.ndarray, halves: np.ndarray
) -> dict[int, float]:
    """Contact time constants [s] of the boxes of part `name` that are flexible walls (see
    the module docstring): index -> tau. centres, halves: (n, 3) [m] in the part's frame.

    A wall is a plate (thinnest half size < PLATE_RATIO x its largest) of a part that carries
    hooks, whose thin axis is across the hooks' separation axis s and whose centre lies
    over the catch part, past the catch part's face toward -s (where the wall leaves it)."""
    mates = [m for m in assembly.mates if m.hook_part == name]
    if not mates:
        return {}
    part = assembly.parts[name]
    s = mates[0].separation_axis
    E = mates[0].material.youngs_modulus
    catch = assembly.parts[mates[0].catch_part]
    T = transform_inverse(part.T_world_part) @ catch.T_world_part
    v = catch.mesh.vertices @ T[:3, :3].T + T[:3, 3]  # catch part in this part's frame
    lo, hi = v.min(axis=0), v.max(axis=0)
    face = float((v @ s).max())  # the catch part's face the hook part comes off toward
    out: dict[int, float] = {}
    for j, (c, h) in enumerate(zip(centres, halves, strict=True)):
        order = np.argsort(h)
        thin = int(order[0])
        if h[thin] >= PLATE_RATIO * h[order[2]] or abs(s[thin]) > 0.5:
            continue
        d = face - float(c @ s)  # distance into the catch part from its face
        across = [k for k in range(3) if abs(s[k]) < 0.5 and k != thin]
        if d <= 0.0 or any(c[k] < lo[k] or c[k] > hi[k] for k in across):
            continue
        k = E * (2.0 * h[thin]) ** 3 / (2.0 * d * d)
        out[j] = min(max(math.sqrt(part.mass / k), WALL_TIMECONST[0]), WALL_TIMECONST[1])
    return out


def appliance_welds(assembly: Assembly) -> tuple[WeldSpec, ...]:
    """Rigid welds for every (hook part, catch part) pair: a stand-in for the snap-fits when
    the force law is not used (the weld is named `<hook>__<catch>`)."""
    pairs = sorted({(m.hook_part, m.catch_part) for m in assembly.mates})
    return tuple(WeldSpec(f"{a}__{b}", b, a) for a, b in pairs)


@lru_cache(maxsize=4)
def appliance_for(assembly: Assembly) -> tuple[tuple[BodySpec, ...], tuple[WeldSpec, ...]]:
    """Bodies and stand-in welds of `assembly`, decomposed once per assembly object."""
    return appliance_bodies(assembly), appliance_welds(assembly)


def builtin_appliance() -> tuple[tuple[BodySpec, ...], tuple[WeldSpec, ...]]:
    from unsnap.assembly.builtin import load_builtin

    return appliance_for(load_builtin())


def attach_snapfits(cell: Any, assembly: Assembly, **law_kwargs: Any) -> list[Any]:
    """Hold the appliance's parts together with the snap-fit force law instead of welds:
    the stand-in welds are switched off and one `SnapFitForces` per (hook part, catch part)
    pair steps with the cell. Returns the list of force laws (ground truth of the hooks)."""
    from unsnap.robots.sim.snapfits import SnapFitForces

    laws = []
    for w in appliance_welds(assembly):
        cell.set_weld_active(w.name, False)
    for hook_part, catch_part in sorted({(m.hook_part, m.catch_part) for m in assembly.mates}):
        sf = SnapFitForces.from_assembly(
            cell.model,
            cell.data,
            assembly,
            hook_body=hook_part,
            catch_body=catch_part,
            hook_part=hook_part,
            catch_part=catch_part,
            **law_kwargs,
        )
        cell.add_step_hook(sf)
        laws.append(sf)
    return laws
