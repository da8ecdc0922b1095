"""A variation of the simulated cell's physics: what a real cell differs in from the model.

`PhysicsVariation` holds concrete values (scales and offsets), not ranges; drawing them from
documented ranges is the experiment's job (`unsnap.experiments.perturb`). Applied to the
cell (`apply_to_bodies`, `apply_to_model`) and to the snap-fits (`vary_assembly`), it changes
the physics only: the session, the operator and the affordance still see the nominal
assembly, as they would see a real unit of the same model.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Any

import mujoco
import numpy as np

from unsnap.assembly.model import Assembly
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import pose_to_transform, transform_to_pose
from unsnap.robots.sim.sim import SimCell
from unsnap.robots.sim.specs import BodySpec


@dataclass(frozen=True)
class PhysicsVariation:
    """table_friction: the table's sliding friction [-] (absolute; nominal 0.5).
    finger_friction_scale: factor on the finger pads' sliding friction.
    mass_scale: (part name, factor) on that part's mass and inertia; parts not named keep
        theirs.
    beam_stiffness_scale: factor on every snap-fit beam's Young's modulus (its stiffness).
    undercut_scale: factor on every snap-fit's undercut.
    grip_force_scale: the force the grippers deliver, as a factor on their force setting
        (a Hand-E's force is a motor-current limit; what the pads press with differs).
    housing_offset: (dx [m], dy [m], yaw [rad]) of the whole appliance on the table, about
        the world z axis through the table origin.
    ft_noise_scale: factor on the wrist F/T sensors' noise."""

    table_friction: float = 0.5
    finger_friction_scale: float = 1.0
    mass_scale: tuple[tuple[str, float], ...] = ()
    beam_stiffness_scale: float = 1.0
    undercut_scale: float = 1.0
    grip_force_scale: float = 1.0
    housing_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    ft_noise_scale: float = 1.0

    def __post_init__(self) -> None:
        check_range(self.table_friction, field="table_friction", low=0.0, high=5.0)
        for part, f in self.mass_scale:
            check_range(f, field=f"mass_scale.{part}", low=0.0, low_inclusive=False, high=10.0)
        for name in (
            "finger_friction_scale",
            "beam_stiffness_scale",
            "undercut_scale",
            "ft_noise_scale",
            "grip_force_scale",
        ):
            check_range(getattr(self, name), field=name, low=0.0, low_inclusive=False, high=10.0)
        if len(self.housing_offset) != 3 or not all(map(math.isfinite, self.housing_offset)):
            raise ConfigError(
                f"expected (dx, dy, yaw), got {self.housing_offset!r}", field="housing_offset"
            )

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def _offset_transform(offset: tuple[float, float, float]) -> np.ndarray:
    dx, dy, yaw = offset
    c, s = math.cos(yaw), math.sin(yaw)
    T = np.eye(4)
    T[:2, :2] = [[c, -s], [s, c]]
    T[:2, 3] = dx, dy
    return T


def apply_to_bodies(
    bodies: tuple[BodySpec, ...], variation: PhysicsVariation
) -> tuple[BodySpec, ...]:
    """The appliance's bodies with their masses scaled and the whole set moved rigidly by
    the housing offset (their relative poses, so the snap-fits' seats, are kept)."""
    T_off = _offset_transform(variation.housing_offset)
    scale = dict(variation.mass_scale)
    out = []
    for b in bodies:
        p, q = transform_to_pose(T_off @ pose_to_transform(b.pos, b.quat))
        out.append(
            replace(
                b,
                mass=b.mass * scale.get(b.name, 1.0),
                pos=(float(p[0]), float(p[1]), float(p[2])),
                quat=(float(q[0]), float(q[1]), float(q[2]), float(q[3])),
            )
        )
    return tuple(out)


def finger_geom_ids(model: mujoco.MjModel) -> list[int]:
    """The finger-pad geoms of every gripper in the cell."""
    ids = []
    for g in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or ""
        if "finger_" in name and name.endswith("_col"):
            ids.append(g)
    return ids


def apply_to_cell(cell: SimCell, variation: PhysicsVariation) -> None:
    """Scale the finger pads' friction (sliding and torsional: both are the pad rubber's
    coefficient) and the grippers' delivered force in a built cell, in place."""
    ids = finger_geom_ids(cell.model)
    if not ids:
        raise ConfigError("the cell has no finger pads to vary", field="finger_friction_scale")
    cell.model.geom_friction[ids, :2] *= variation.finger_friction_scale
    for g in cell.grippers.values():
        g.force_scale = variation.grip_force_scale


def vary_assembly(assembly: Assembly, variation: PhysicsVariation) -> Assembly:
    """`assembly` as the varied cell holds it, for the force law of the simulated hooks:
    every snap-fit's beam stiffness and undercut scaled, every part moved by the housing
    offset (as `apply_to_bodies` moves the bodies). Meshes and mate frames are kept."""
    T_off = _offset_transform(variation.housing_offset)
    parts = {n: replace(p, T_world_part=T_off @ p.T_world_part) for n, p in assembly.parts.items()}
    mates = tuple(
        replace(
            m,
            undercut=m.undercut * variation.undercut_scale,
            material=replace(
                m.material,
                youngs_modulus=m.material.youngs_modulus * variation.beam_stiffness_scale,
            ),
        )
        for m in assembly.mates
    )
    return replace(assembly, parts=parts, mates=mates)
