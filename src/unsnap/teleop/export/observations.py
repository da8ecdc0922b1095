"""Observations as a trainer's encoders take them: every low-dimensional observation (N, k),
a 4x4 transform as position (N, 3) + 6D rotation (N, 6), camera frames (N, H, W, C) uint8,
depth frames (N, H, W, 1) float32 [m], and no NaN: a series that can be missing (the hand's target while the tracker has lost the
hand, or any series with a non-finite sample) gets a boolean `<name>_valid` (N, 1), and its
missing samples hold the last valid value (before the first valid one: the first valid one;
never valid: zeros), so a normaliser never meets a NaN and the signal never jumps."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unsnap.errors import ConfigError
from unsnap.teleop.export.inputs import Source
from unsnap.teleop.export.layout import Layout, flat_name, is_depth, is_image
from unsnap.teleop.export.rotations import rot6d_from_matrix

NULLABLE = ("obs/hand/T_world_target",)  # masked even in a demo where it was never lost


@dataclass(frozen=True)
class ObsField:
    """One exported observation: `name` under obs/, from series `key`, per-sample `shape`.
    part: 'all', 'pos' or 'rot_6d' (of a transform), 'valid' (the mask), 'image' or 'depth'."""

    name: str
    key: str
    shape: tuple[int, ...]
    part: str
    unit: str

    def as_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "key": self.key,
            "shape": list(self.shape),
            "part": self.part,
            "unit": self.unit,
        }


def _is_transform(key: str, shape: tuple[int, ...]) -> bool:
    return key.rsplit("/", 1)[-1].startswith("T_") and shape == (4, 4)


def obs_fields(sources: list[Source], layout: Layout) -> list[ObsField]:
    """The observations to write, in the layout's key order (each mask after its series)."""
    out: list[ObsField] = []
    for k in layout.obs_keys:
        shape, name, unit = layout.shapes[k], flat_name(k), layout.units.get(k, "")
        if is_image(k, shape):
            out.append(ObsField(name, k, shape, "image", unit))
            continue
        if is_depth(k, shape):
            out.append(ObsField(name, k, shape, "depth", unit or "m"))
            continue
        if _is_transform(k, shape):
            out.append(ObsField(f"{name}_pos", k, (3,), "pos", "m"))
            out.append(ObsField(f"{name}_rot_6d", k, (6,), "rot_6d", "first two columns of R"))
        else:
            out.append(ObsField(name, k, (max(1, math.prod(shape)),), "all", unit))
        nullable = k in NULLABLE or any(
            not np.all(np.isfinite(s.episode.series[k])) for s in sources
        )
        if nullable:
            out.append(ObsField(f"{name}_valid", k, (1,), "valid", "true: recorded, false: lost"))
    names = [f.name for f in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"observation names collide: {dup}", field="obs")
    return out


def valid_rows(a: np.ndarray) -> np.ndarray:
    """(n,) bool: samples with every element finite."""
    return np.all(np.isfinite(np.asarray(a, dtype=np.float64).reshape(len(a), -1)), axis=1)


def fill_missing(a: np.ndarray) -> np.ndarray:
    """`a` (n, ...) with each non-finite sample replaced by the last finite one (leading
    ones by the first finite one; all zeros when none is finite)."""
    ok = valid_rows(a)
    if ok.all():
        return a
    if not ok.any():
        return np.zeros_like(a, dtype=np.float64)
    idx = np.where(ok, np.arange(len(a)), -1)
    idx = np.maximum.accumulate(idx)
    idx[idx < 0] = int(np.flatnonzero(ok)[0])
    return a[idx]


def obs_array(series: dict[str, np.ndarray], f: ObsField) -> np.ndarray:
    """The field's array: (n, *shape); floats as float64, masks as bool, images as given."""
    a = series[f.key]
    n = len(a)
    if f.part == "image":
        return a
    if f.part == "depth":
        return np.asarray(a, dtype=np.float32)
    if f.part == "valid":
        return valid_rows(a)[:, None]
    a = fill_missing(np.asarray(a, dtype=np.float64))
    if f.part == "pos":
        return a[:, :3, 3].copy()
    if f.part == "rot_6d":
        return rot6d_from_matrix(a[:, :3, :3])
    return a.reshape(n, -1)
