"""`GraspSet`: ranked parallel-jaw grasp candidates of one part, in the part frame, with
JSON and npz round trips."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from unsnap.errors import ConfigError

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

_ARRAYS = (
    "T_part_gripper",
    "width",
    "opening",
    "contacts",
    "normals",
    "quality",
    "grasp_id",
    "finger_order",
    "depth_offset",
)
FORMAT_VERSION = 1


@dataclass(frozen=True)
class GraspSet:
    """Candidates sorted by quality, best first; the two finger orders of one grasp are
    adjacent and share `grasp_id`.

    T_part_gripper: (n, 4, 4) gripper (flange) poses in the part frame.
    width: (n,) distance between the contacts [m].
    opening: (n,) jaw opening before closing, the one checked for collisions [m].
    contacts: (n, 2, 3) contact touched by the finger on the gripper's -x side, then +x [m].
    normals: (n, 2, 3) outward surface normals at those contacts.
    quality: (n,) score in [0, 1].
    grasp_id: (n,) the same id for the two finger orders of one grasp.
    finger_order: (n,) 0 or 1 (1 = the 0 pose turned 180 deg about its approach axis).
    depth_offset: (n,) shift of the TCP beyond the contacts' midpoint along the approach [m].
    part: name of the part; meta: planner settings, counts and stage timings.
    """

    T_part_gripper: F64
    width: F64
    opening: F64
    contacts: F64
    normals: F64
    quality: F64
    grasp_id: I64
    finger_order: I64
    depth_offset: F64
    part: str = "part"
    meta: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.quality)

    @classmethod
    def empty(cls, part: str = "part", meta: dict[str, Any] | None = None) -> GraspSet:
        z3 = np.zeros((0, 2, 3))
        zi = np.zeros(0, dtype=np.int64)
        return cls(
            np.zeros((0, 4, 4)),
            np.zeros(0),
            np.zeros(0),
            z3,
            z3.copy(),
            np.zeros(0),
            zi,
            zi.copy(),
            np.zeros(0),
            part,
            dict(meta or {}),
        )

    def take(self, idx: NDArray[np.int64] | NDArray[np.bool_]) -> GraspSet:
        kw = {k: getattr(self, k)[idx] for k in _ARRAYS}
        return GraspSet(**kw, part=self.part, meta=dict(self.meta))

    @property
    def n_grasps(self) -> int:
        """Number of distinct grasps (finger orders counted once)."""
        return int(np.unique(self.grasp_id).size)

    def unique(self) -> GraspSet:
        """One finger order per grasp (the first in rank order)."""
        _, first = np.unique(self.grasp_id, return_index=True)
        return self.take(np.sort(first))

    def top(self, k: int, *, both_orders: bool = False) -> GraspSet:
        """The k best grasps; with `both_orders`, each with its twin (up to 2k rows)."""
        if both_orders:
            ids = self.unique().grasp_id[:k]
            return self.take(np.flatnonzero(np.isin(self.grasp_id, ids)))
        return self.unique().take(np.arange(min(k, self.n_grasps)))

    def poses_in(self, T_world_part: F64) -> F64:
        """(n, 4, 4) T_world_gripper for the part at `T_world_part` (4, 4)."""
        return np.einsum("ij,njk->nik", np.asarray(T_world_part, float), self.T_part_gripper)

    def tcp_positions(self, tcp_offset: float) -> F64:
        """(n, 3) grasp centres in the part frame [m] for a TCP at `tcp_offset` [m] on z."""
        return self.T_part_gripper[:, :3, 3] + tcp_offset * self.T_part_gripper[:, :3, 2]

    # ---------------------------------------------------------------- files
    def save(self, path: str | Path) -> Path:
        """Write `.json` (readable) or `.npz` (compact), chosen by the suffix."""
        p = Path(path)
        p.parent.mkdir(parents=True, exist_ok=True)
        if p.suffix == ".json":
            doc = {
                "format": "unsnap.grasps",
                "version": FORMAT_VERSION,
                "part": self.part,
                "frame": "part",
                "units": "m",
                "meta": self.meta,
                "candidates": [
                    {
                        "grasp_id": int(self.grasp_id[i]),
                        "finger_order": int(self.finger_order[i]),
                        "quality": float(self.quality[i]),
                        "width": float(self.width[i]),
                        "opening": float(self.opening[i]),
                        "depth_offset": float(self.depth_offset[i]),
                        "T_part_gripper": self.T_part_gripper[i].tolist(),
                        "contacts": self.contacts[i].tolist(),
                        "normals": self.normals[i].tolist(),
                    }
                    for i in range(len(self))
                ],
            }
            p.write_text(json.dumps(doc, indent=1, default=_json_default))
        elif p.suffix == ".npz":
            np.savez_compressed(
                p,
                **{k: getattr(self, k) for k in _ARRAYS},
                part=np.array(self.part),
                meta=np.array(json.dumps(self.meta, default=_json_default)),
                version=np.array(FORMAT_VERSION),
            )
        else:
            raise ConfigError("grasp files end in .json or .npz", source=str(p))
        return p

    @classmethod
    def load(cls, path: str | Path) -> GraspSet:
        p = Path(path)
        try:
            if p.suffix == ".npz":
                with np.load(p, allow_pickle=False) as z:
                    kw = {k: z[k] for k in _ARRAYS}
                    return cls(**kw, part=str(z["part"]), meta=json.loads(str(z["meta"])))
            if p.suffix == ".json":
                doc = json.loads(p.read_text())
                c = doc["candidates"]
                if not c:
                    return cls.empty(doc.get("part", "part"), doc.get("meta"))
                kw = {k: np.array([row[k] for row in c]) for k in _ARRAYS}
                return cls(**kw, part=doc.get("part", "part"), meta=doc.get("meta", {}))
        except (OSError, KeyError, ValueError) as e:
            raise ConfigError(f"not a readable grasp file: {e}", source=str(p)) from None
        raise ConfigError("grasp files end in .json or .npz", source=str(p))


def _json_default(o: object) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")
