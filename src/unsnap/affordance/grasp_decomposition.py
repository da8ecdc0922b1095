"""Convex decomposition of a part for the physics check: MuJoCo collides every mesh geom as
its convex hull, so a non-convex part is shaken as a set of convex pieces (CoACD,
collision-aware approximate convex decomposition), cached in memory and, when a directory
is given, as npz beside the grasp cache's files.

A part within `CONVEX_VOLUME_TOLERANCE` of its hull's volume is one piece, its hull.
"""

from __future__ import annotations

import hashlib
import os
from collections import OrderedDict
from pathlib import Path

import numpy as np
import trimesh

from unsnap.affordance.grasp_cache import mesh_digest
from unsnap.errors import MeshError

CONVEX_VOLUME_TOLERANCE = 0.01
"""A part counts as convex when its volume is within this fraction of its hull's."""

# CoACD settings: concavity threshold 0.05 (of the part's size) and a shallow tree search;
# on the generated 40 mm blobs and tori this keeps the pieces' volume within 2-4 % of the
# part's in 3-6 s on one core (the defaults take 7-11 s for 1-2 % less).
COACD_SETTINGS = {
    "threshold": 0.05,
    "max_convex_hull": 16,
    "preprocess_mode": "off",
    "mcts_iterations": 50,
    "mcts_max_depth": 2,
    "mcts_nodes": 10,
    "seed": 0,
}
DECOMPOSITION_VERSION = "coacd-1"

_MEMORY: OrderedDict[str, list[trimesh.Trimesh]] = OrderedDict()
_MEMORY_CAPACITY = 16


def is_convex_enough(part: trimesh.Trimesh) -> bool:
    """Whether MuJoCo, which collides a mesh as its convex hull, collides `part` as it is
    (its volume within `CONVEX_VOLUME_TOLERANCE` of its hull's)."""
    hull = part.convex_hull
    return abs(hull.volume - abs(part.volume)) <= CONVEX_VOLUME_TOLERANCE * hull.volume


def decomposition_key(part: trimesh.Trimesh) -> str:
    h = hashlib.sha256()
    h.update(DECOMPOSITION_VERSION.encode())
    h.update(repr(sorted(COACD_SETTINGS.items())).encode())
    h.update(mesh_digest(part).encode())
    return h.hexdigest()[:32]


def convex_pieces(
    part: trimesh.Trimesh, *, cache_dir: str | Path | None = None
) -> list[trimesh.Trimesh]:
    """Convex pieces whose union approximates closed `part` (its own frame [m]): its hull
    when it is convex enough, else CoACD's pieces. Cached by the mesh's digest and the
    settings. Raises `MeshError` for an open mesh (no inside to decompose)."""
    if is_convex_enough(part):
        return [part.convex_hull]
    if not part.is_watertight:
        raise MeshError(
            "the part is not a closed surface, so it has no inside to decompose into convex "
            "pieces for the physics check"
        )
    key = decomposition_key(part)
    if key in _MEMORY:
        _MEMORY.move_to_end(key)
        return list(_MEMORY[key])
    path = None if cache_dir is None else Path(cache_dir) / f"decomp-{key}.npz"
    pieces = _load(path) if path is not None else None
    if pieces is None:
        pieces = _coacd(part)
        if path is not None:
            _save(path, pieces)
    _MEMORY[key] = pieces
    while len(_MEMORY) > _MEMORY_CAPACITY:
        _MEMORY.popitem(last=False)
    return list(pieces)


def _coacd(part: trimesh.Trimesh) -> list[trimesh.Trimesh]:
    import coacd

    coacd.set_log_level("error")
    mesh = coacd.Mesh(np.asarray(part.vertices, float), np.asarray(part.faces, np.int64))
    out = []
    for v, f in coacd.run_coacd(mesh, **COACD_SETTINGS):
        piece = trimesh.Trimesh(np.asarray(v, float), np.asarray(f, np.int64)).convex_hull
        if piece.volume > 0:
            out.append(piece)
    if not out:
        raise MeshError("the convex decomposition returned no piece with volume")
    return out


def _save(path: Path, pieces: list[trimesh.Trimesh]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays: dict[str, np.ndarray] = {}
    for i, p in enumerate(pieces):
        arrays[f"v{i}"] = np.asarray(p.vertices, float)
        arrays[f"f{i}"] = np.asarray(p.faces, np.int64)
    tmp = path.with_name(path.stem + f".{os.getpid()}.tmp.npz")
    np.savez_compressed(tmp, count=np.array(len(pieces)), **arrays)
    tmp.replace(path)


def _load(path: Path) -> list[trimesh.Trimesh] | None:
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as z:
            n = int(z["count"])
            return [trimesh.Trimesh(z[f"v{i}"], z[f"f{i}"]) for i in range(n)]
    except (OSError, KeyError, ValueError):
        path.unlink(missing_ok=True)  # a damaged entry is simply recomputed
        return None
