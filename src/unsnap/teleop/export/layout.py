"""How unsnap's series keys map to a trainer's arrays: flat names (`obs/right/q` ->
`right_q`), and flat action / state vectors concatenated in a fixed, recorded order."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from unsnap.errors import ConfigError
from unsnap.teleop.export.inputs import Source

_UNITS_BY_LEAF = (
    # (test on the last path element, unit): for series the recorder gave no unit.
    (lambda leaf: leaf in ("q", "q_cmd"), "rad"),
    (lambda leaf: leaf == "dq", "rad/s"),
    (lambda leaf: "wrench" in leaf, "N, N m (force, torque)"),
    (lambda leaf: "width" in leaf or leaf == "gripper_target", "m"),
    (lambda leaf: leaf.startswith("T_"), "4x4 homogeneous transform, translation in m"),
    (lambda leaf: leaf == "pose", "position m (3), quaternion w, x, y, z (4)"),
    (lambda leaf: leaf == "grip_closed", "1 closed, 0 open"),
    (lambda leaf: leaf == "phase", "index into the episode metadata's phases"),
)


def infer_unit(key: str) -> str:
    """A unit for a series by the naming conventions of the session's recorder ("" if none
    applies); used where the episode's metadata has no unit for the key."""
    if key == "t":
        return "s"
    leaf = key.rsplit("/", 1)[-1]
    for test, unit in _UNITS_BY_LEAF:
        if test(leaf):
            return unit
    return ""


def flat_name(key: str) -> str:
    """`obs/right/q` -> `right_q`: the key without its group, '/' replaced by '_'."""
    return key.split("/", 1)[1].replace("/", "_")


def is_image(key: str, sample_shape: tuple[int, ...]) -> bool:
    """A camera frame: a key ending in `rgb` or `image` with samples (H, W, C), C in 1, 3, 4."""
    leaf = key.rsplit("/", 1)[-1]
    return (
        leaf.endswith(("rgb", "image")) and len(sample_shape) == 3 and sample_shape[2] in (1, 3, 4)
    )


def is_depth(key: str, sample_shape: tuple[int, ...]) -> bool:
    """A depth frame: a key ending in `depth` with samples (H, W, 1) [m]."""
    return key.rsplit("/", 1)[-1] == "depth" and len(sample_shape) == 3 and sample_shape[2] == 1


@dataclass(frozen=True)
class Slot:
    """Where one series lives in a flat vector: `[start, stop)`, its per-sample shape."""

    key: str
    start: int
    stop: int
    shape: tuple[int, ...]
    unit: str

    def as_dict(self) -> dict[str, Any]:
        return {
            "key": self.key,
            "start": self.start,
            "stop": self.stop,
            "shape": list(self.shape),
            "unit": self.unit,
        }


def slots(keys: list[str], shapes: dict[str, tuple[int, ...]], units: dict[str, str]) -> list[Slot]:
    out, at = [], 0
    for k in keys:
        size = math.prod(shapes[k])
        out.append(Slot(k, at, at + size, shapes[k], units.get(k, "")))
        at += size
    return out


def concat(series: dict[str, np.ndarray], layout: list[Slot], n: int) -> np.ndarray:
    """(n, sum of slot sizes) float64: each slot's series flattened per sample."""
    if not layout:
        return np.zeros((n, 0))
    return np.concatenate([series[s.key].reshape(n, -1).astype(np.float64) for s in layout], axis=1)


@dataclass(frozen=True)
class Layout:
    """The keys of each group, in sorted order, from the (already consistent) sources.

    action_keys: the action series to concatenate into `actions` (default: all).
    """

    obs_keys: list[str]
    action_keys: list[str]
    state_keys: list[str]
    shapes: dict[str, tuple[int, ...]]
    units: dict[str, str]

    @classmethod
    def of(cls, sources: list[Source], action_keys: list[str] | None = None) -> Layout:
        ep = sources[0].episode
        shapes = {k: tuple(v.shape[1:]) for k, v in ep.series.items()}
        given = {str(k): str(v) for k, v in dict(ep.meta.get("units", {})).items()}
        units = {k: given.get(k) or infer_unit(k) for k in shapes}
        keys = sorted(shapes)
        all_actions = [k for k in keys if k.startswith("action/")]
        if action_keys:
            unknown = [k for k in action_keys if k not in all_actions]
            if unknown:
                raise ConfigError(
                    f"unknown action series {unknown}; the episodes have {all_actions}",
                    field="actions",
                )
            chosen = list(action_keys)
        else:
            chosen = all_actions
        layout = cls(
            obs_keys=[k for k in keys if k.startswith("obs/")],
            action_keys=chosen,
            state_keys=[k for k in keys if k.startswith("truth/")],
            shapes=shapes,
            units=units,
        )
        names = [flat_name(k) for k in layout.obs_keys]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ConfigError(f"observation names collide after flattening: {dup}", field="obs")
        return layout

    def action_slots(self) -> list[Slot]:
        return slots(self.action_keys, self.shapes, self.units)

    def state_slots(self) -> list[Slot]:
        return slots(self.state_keys, self.shapes, self.units)
