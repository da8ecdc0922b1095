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

# CoACD settings, tried in order until the pieces' volume exceeds the part's by at most
# `MAX_VOLUME_EXCESS` (a piece that bridges a gap or fattens a thin wall would put a finger
# inside the part): first a concavity threshold of 0.05 (of the part's size) with at most
# 16 pieces and a shallow tree search, which on the generated 40 mm blobs and tori keeps
# the excess at 2-4 % in 3-6 s on one core; then 0.01 with no cap on the pieces, which a
# thin-walled part needs (the 0.8 m condenser cover with 3 mm walls: +170 % at the first,
# +5.5 % with 51 pieces in 4.4 s at the second).
_BASE = {
    "preprocess_mode": "off",
    "mcts_iterations": 50,
    "mcts_max_depth": 2,
    "mcts_nodes": 10,
    "seed": 0,
}
COACD_LADDER: tuple[dict[str, object], ...] = (
    {**_BASE, "threshold": 0.05, "max_convex_hull": 16},
    {**_BASE, "threshold": 0.01, "max_convex_hull": -1},
)
MAX_VOLUME_EXCESS = 0.10
DECOMPOSITION_VERSION = "coacd-2"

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
    h.update(repr([sorted(c.items()) for c in COACD_LADDER]).encode())
    h.update(repr(MAX_VOLUME_EXCESS).encode())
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


def volume_excess(part: trimesh.Trimesh, pieces: list[trimesh.Trimesh]) -> float:
    """How much the pieces' total volume exceeds the part's, as a fraction of it."""
    return float(sum(p.volume for p in pieces) / abs(part.volume) - 1.0)


def _coacd(part: trimesh.Trimesh) -> list[trimesh.Trimesh]:
    """The first rung of `COACD_LADDER` whose excess is within `MAX_VOLUME_EXCESS`, else the
    rung with the least excess."""
    import coacd

    coacd.set_log_level("error")
    mesh = coacd.Mesh(np.asarray(part.vertices, float), np.asarray(part.faces, np.int64))
    best: list[trimesh.Trimesh] = []
    for settings in COACD_LADDER:
        out = []
        for v, f in coacd.run_coacd(mesh, **settings):
            piece = trimesh.Trimesh(np.asarray(v, float), np.asarray(f, np.int64)).convex_hull
            if piece.volume > 0:
                out.append(piece)
        if out and (not best or volume_excess(part, out) < volume_excess(part, best)):
            best = out
        if best and volume_excess(part, best) <= MAX_VOLUME_EXCESS:
            break
    if not best:
        raise MeshError("the convex decomposition returned no piece with volume")
    return best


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
