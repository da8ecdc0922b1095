"""The parts as obstacles to each other: their meshes at the assembled pose with the hooks'
engagement regions cut away. The direction search tests its paths against them, and the
simulated cell decomposes them into its collision boxes, so both see the same bodies.
"""

from __future__ import annotations

from collections import OrderedDict

import trimesh

from unsnap.assembly.hook_geometry import engagement_box
from unsnap.assembly.model import Assembly

# id(assembly) -> (the assembly, its meshes). The entry holds the assembly itself: an id is
# only unique among live objects, and a later assembly that got a freed one's id must not
# be handed that one's meshes (it was: an experiment over 20 generated assemblies, whose
# workers load and drop them, shook a housing built from another file's geometry).
_BODY_CACHE: OrderedDict[int, tuple[Assembly, dict[str, trimesh.Trimesh]]] = OrderedDict()
BODY_CACHE_SIZE = 8


def body_meshes(assembly: Assembly) -> dict[str, trimesh.Trimesh]:
    """Each part's mesh in the world at the assembled pose, with every mate's engagement
    region (tongue, lip, window) cut away, so the hooks never count as obstructions.

    Cached per assembly object (the last `BODY_CACHE_SIZE`); treat the meshes as
    read-only."""
    key = id(assembly)
    hit = _BODY_CACHE.get(key)
    if hit is not None and hit[0] is assembly:
        _BODY_CACHE.move_to_end(key)
        return hit[1]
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
    _BODY_CACHE[key] = (assembly, out)
    _BODY_CACHE.move_to_end(key)
    while len(_BODY_CACHE) > BODY_CACHE_SIZE:
        _BODY_CACHE.popitem(last=False)
    return out
