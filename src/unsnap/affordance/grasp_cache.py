"""Cache of planned grasps keyed by what determines them: the part mesh, the obstacles
(in the part frame), the gripper, the planner settings and the planner's version.

In memory (a small LRU) and, when a directory is given, on disk as npz files. The default
directory is $UNSNAP_CACHE_DIR/grasps, else $XDG_CACHE_HOME/unsnap/grasps, else
~/.cache/unsnap/grasps; nothing is written unless a caller asks for a directory.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections import OrderedDict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from unsnap.affordance.grasp_set import GraspSet
from unsnap.errors import ConfigError

PLANNER_VERSION = "2"


def default_cache_dir() -> Path:
    if os.environ.get("UNSNAP_CACHE_DIR"):
        return Path(os.environ["UNSNAP_CACHE_DIR"]) / "grasps"
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "unsnap" / "grasps"


def mesh_digest(mesh: trimesh.Trimesh) -> str:
    """sha256 of a mesh's vertices (float64) and faces (int64)."""
    h = hashlib.sha256()
    h.update(np.ascontiguousarray(mesh.vertices, dtype=np.float64).tobytes())
    h.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    return h.hexdigest()


def cache_key(
    part: trimesh.Trimesh,
    obstacles: Sequence[trimesh.Trimesh],
    gripper: Any,
    config: Any,
    extra: dict[str, Any] | None = None,
) -> str:
    h = hashlib.sha256()
    h.update(f"unsnap-grasps-{PLANNER_VERSION}".encode())
    h.update(mesh_digest(part).encode())
    for m in obstacles:
        h.update(b"|obstacle|" + mesh_digest(m).encode())
    h.update(json.dumps(dataclasses.asdict(gripper), sort_keys=True, default=str).encode())
    h.update(json.dumps(dataclasses.asdict(config), sort_keys=True, default=str).encode())
    h.update(json.dumps(extra or {}, sort_keys=True, default=str).encode())
    return h.hexdigest()[:32]


class GraspCache:
    """Memory LRU of `capacity` entries in front of an optional directory of npz files."""

    def __init__(self, directory: str | Path | None = None, *, capacity: int = 32) -> None:
        self.directory = None if directory is None else Path(directory)
        self.capacity = int(capacity)
        self._memory: OrderedDict[str, GraspSet] = OrderedDict()
        self.hits = {"memory": 0, "disk": 0, "miss": 0}

    def path(self, key: str) -> Path | None:
        return None if self.directory is None else self.directory / f"{key}.npz"

    def get(self, key: str) -> GraspSet | None:
        if key in self._memory:
            self._memory.move_to_end(key)
            self.hits["memory"] += 1
            return self._memory[key]
        p = self.path(key)
        if p is not None and p.is_file():
            try:
                gs = GraspSet.load(p)
            except ConfigError:
                p.unlink(missing_ok=True)  # a damaged entry is simply recomputed
            else:
                self.hits["disk"] += 1
                self._remember(key, gs)
                return gs
        self.hits["miss"] += 1
        return None

    def put(self, key: str, grasps: GraspSet) -> None:
        self._remember(key, grasps)
        p = self.path(key)
        if p is not None:
            p.parent.mkdir(parents=True, exist_ok=True)
            tmp = p.with_name(p.stem + f".{os.getpid()}.tmp.npz")
            grasps.save(tmp)
            tmp.replace(p)

    def clear_memory(self) -> None:
        self._memory.clear()

    def _remember(self, key: str, grasps: GraspSet) -> None:
        self._memory[key] = grasps
        self._memory.move_to_end(key)
        while len(self._memory) > self.capacity:
            self._memory.popitem(last=False)
