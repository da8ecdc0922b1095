"""The parts as obstacles to each other: their meshes at the assembled pose with the hooks'
engagement regions cut away. The direction search tests its paths against them, and the
simulated cell decomposes them into its collision boxes, so both see the same bodies.
"""

from __future__ import annotations

import trimesh

from unsnap.assembly.hook_geometry import engagement_box
from unsnap.assembly.model import Assembly

_BODY_CACHE: dict[int, dict[str, trimesh.Trimesh]] = {}


def body_meshes(assembly: Assembly) -> dict[str, trimesh.Trimesh]:
    """Each part's mesh in the world at the assembled pose, with every mate's engagement
    region (tongue, lip, window) cut away, so the hooks never count as obstructions.

    Cached per assembly object; treat the meshes as read-only."""
    key = id(assembly)
    if key in _BODY_CACHE:
        return _BODY_CACHE[key]
    boxes = []
    for m in assembly.mates:
        T_part_box, ext = engagement_box(m)
        boxes.append(
            trimesh.creation.box(
                extents=ext, transform=assembly.part(m.hook_part).T_world_part @ T_part_box
            )
        )
    out: dict[str, trimesh.Trimesh] = {}
    for name, part in assembly.parts.items():
        mesh = part.mesh_world()
        mine = [
            b
            for b, m in zip(boxes, assembly.mates, strict=True)
            if name in (m.hook_part, m.catch_part)
        ]
        if mine and mesh.is_watertight:
            mesh = trimesh.boolean.difference([mesh, *mine], engine="manifold")
        out[name] = mesh
    _BODY_CACHE[key] = out
    return out
