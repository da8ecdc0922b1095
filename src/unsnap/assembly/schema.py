"""The assembly file's structure (pydantic): field names, types, defaults, no unknown keys.

Only the shape is checked here; ranges and cross-references are checked in `loader.py`
so that every message names the file, the field and the allowed range the same way.
Angles in the file are in degrees (fields end in `_deg`), everything else is SI.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

Vec3 = tuple[float, float, float]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class PoseSpec(_Strict):
    """T_world_part: position [m] and unit quaternion (w, x, y, z)."""

    position: Vec3 = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


class CylinderSpec(_Strict):
    radius: float
    height: float


class PrimitiveSpec(_Strict):
    """Exactly one of: box (full extents [m]) or cylinder (radius, height along z [m])."""

    box: Vec3 | None = None
    cylinder: CylinderSpec | None = None


class GeneratorSpec(_Strict):
    """A mesh made in code by a registered generator (see `unsnap.assembly.generators`)."""

    name: str
    params: dict[str, Any] = Field(default_factory=dict)


class PartSpec(_Strict):
    name: str
    mass: float
    mesh: str | None = None
    primitive: PrimitiveSpec | None = None
    generator: GeneratorSpec | None = None
    pose: PoseSpec = Field(default_factory=PoseSpec)
    watertight: bool = True
    """Require a closed surface (needed for volume, inertia and inside tests)."""


class MaterialSpec(_Strict):
    """A material by value, or a table material (`base`) with some values overridden."""

    name: str | None = None
    base: str | None = None
    E: float | None = None
    permissible_strain: float | None = None
    friction: float | None = None
    loss_factor: float | None = None


class RootSpec(_Strict):
    """The root frame in the hook part's frame."""

    position: Vec3
    separation_axis: Vec3
    deflection_axis: Vec3


class BeamSpec(_Strict):
    length: float
    thickness: float
    width: float


class ComplianceSpec(_Strict):
    """Root springs; omit one (or write .inf) for a rigid base in that direction."""

    k_t: float = float("inf")
    k_a: float = float("inf")
    k_r: float = float("inf")


class MateSpec(_Strict):
    name: str
    type: Literal["snap_fit"] = "snap_fit"
    kind: str = ""
    hook_part: str
    catch_part: str
    root: RootSpec
    beam: BeamSpec
    undercut: float
    entry_angle_deg: float
    return_angle_deg: float
    material: str | MaterialSpec
    root_compliance: ComplianceSpec = Field(default_factory=ComplianceSpec)
    lateral: Literal["auto", "guided", "free"] = "auto"


class AssemblySpec(_Strict):
    name: str
    target: str
    parts: list[PartSpec]
    mates: list[MateSpec] = Field(default_factory=list)
