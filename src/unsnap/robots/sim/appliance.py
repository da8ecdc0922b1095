"""The appliance of an `Assembly` as free bodies of the simulated cell.

Each part becomes one free body at its assembled pose, with its stated mass; its collision
shape is the exact box decomposition (`boxes.py`) of its mesh with the snap-fit
engagement regions (tongues, lips, windows) cut away: the hooks act through the snap-fit
force law (`snapfits.py`), not through contact with their lips.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

from unsnap.assembly.model import Assembly
from unsnap.geometry.se3 import matrix_to_quat, transform_inverse
from unsnap.robots.sim.boxes import box_decomposition
from unsnap.robots.sim.cell import BodySpec, GeomSpec, WeldSpec

PART_COLOURS = ((0.82, 0.83, 0.80, 1.0), (0.93, 0.93, 0.90, 0.55), (0.6, 0.7, 0.8, 1.0))
PART_FRICTION = (0.5, 0.005, 0.0001)


def _quat4(q: Any) -> tuple[float, float, float, float]:
    return (float(q[0]), float(q[1]), float(q[2]), float(q[3]))


def appliance_bodies(assembly: Assembly) -> tuple[BodySpec, ...]:
    from unsnap.affordance.directions import body_meshes

    meshes = body_meshes(assembly)
    bodies = []
    for i, (name, part) in enumerate(assembly.parts.items()):
        mesh = meshes[name].copy()
        mesh.apply_transform(transform_inverse(part.T_world_part))
        centres, halves = box_decomposition(mesh)
        rgba = PART_COLOURS[1] if name == assembly.target else PART_COLOURS[i % 2 * 2]
        geoms = tuple(
            GeomSpec(
                "box",
                tuple(map(float, h)),
                pos=(float(c[0]), float(c[1]), float(c[2])),
                rgba=rgba,
                friction=PART_FRICTION,
            )
            for c, h in zip(centres, halves, strict=True)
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
