"""Grasps on one part of an assembly: every other part, and the table, become obstacles
expressed in that part's frame.

Works with any object shaped like `unsnap.assembly.model.Assembly` (a `parts` mapping of
name -> part with `.mesh` in the part frame and `.T_world_part`).
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.affordance.grasp_set import GraspSet
from unsnap.affordance.grasps import GraspPlanner, default_planner, table_obstacle
from unsnap.errors import ConfigError

F64 = NDArray[np.float64]


class _PartLike(Protocol):
    mesh: trimesh.Trimesh
    T_world_part: F64


def part_and_obstacles(
    assembly: Any,
    part: str,
    *,
    table_height: float | None = 0.0,
) -> tuple[trimesh.Trimesh, list[trimesh.Trimesh], F64]:
    """(part mesh in its frame, obstacles in the part frame, T_world_part (4, 4)).

    table_height: z [m] of the table top in the world (DESIGN §3: 0); None = no table.
    """
    parts = assembly.parts
    if part not in parts:
        raise ConfigError(f"no part {part!r}; parts: {', '.join(parts)}", field="part")
    target: _PartLike = parts[part]
    T_world_part = np.asarray(target.T_world_part, dtype=float)
    T_part_world = np.linalg.inv(T_world_part)
    obstacles = []
    for name, other in parts.items():
        if name == part:
            continue
        m = other.mesh.copy()
        m.apply_transform(T_part_world @ np.asarray(other.T_world_part, dtype=float))
        obstacles.append(m)
    if table_height is not None:
        t = table_obstacle(table_height)
        t.apply_transform(T_part_world)
        obstacles.append(t)
    return target.mesh, obstacles, T_world_part


def plan_assembly_grasps(
    assembly: Any,
    part: str,
    *,
    planner: GraspPlanner | None = None,
    table_height: float | None = 0.0,
) -> tuple[GraspSet, F64]:
    """Plan grasps on `part` clear of every other part and the table; returns the grasps
    (part frame) and T_world_part (4, 4) for placing them in the world. Without a
    `planner`, the shared `default_planner()` (memory-cached) is used."""
    mesh, obstacles, T_world_part = part_and_obstacles(assembly, part, table_height=table_height)
    pl = planner or default_planner()
    gs = pl.plan(mesh, obstacles=obstacles, R_world_part=T_world_part[:3, :3], part_name=part)
    return gs, T_world_part
