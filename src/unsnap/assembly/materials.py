"""Snap-fit materials: Young's modulus, permissible strain and friction, by name or by value.

The table holds typical handbook values for short-term snap-fit design (single joining
operation, room temperature); friction is for the hook sliding on the mating part. They are
starting points, not data sheets: give a material by value in the assembly file when you
have one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from unsnap.errors import ConfigError


@dataclass(frozen=True)
class Material:
    """A hook material.

    name: label used in reports.
    youngs_modulus: E [Pa], > 0.
    permissible_strain: largest root strain the hook survives [-] (0.025 = 2.5 %), in (0, 1).
    friction: Coulomb friction coefficient mu between hook and catch [-], >= 0.
    """

    name: str
    youngs_modulus: float
    permissible_strain: float
    friction: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.youngs_modulus) and self.youngs_modulus > 0):
            raise ConfigError(
                f"{self.youngs_modulus!r} Pa is outside the allowed range (0, inf) Pa",
                field="material.E",
            )
        if not (0 < self.permissible_strain < 1):
            raise ConfigError(
                f"{self.permissible_strain!r} is outside the allowed range (0, 1)",
                field="material.permissible_strain",
            )
        if not (math.isfinite(self.friction) and self.friction >= 0):
            raise ConfigError(
                f"{self.friction!r} is outside the allowed range [0, inf)",
                field="material.friction",
            )


MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material("PP", youngs_modulus=1.3e9, permissible_strain=0.06, friction=0.3),
        Material("ABS", youngs_modulus=2.3e9, permissible_strain=0.025, friction=0.5),
        Material("PC/ABS", youngs_modulus=2.4e9, permissible_strain=0.025, friction=0.5),
        Material("POM", youngs_modulus=2.9e9, permissible_strain=0.06, friction=0.25),
        Material("spring steel", youngs_modulus=2.0e11, permissible_strain=0.007, friction=0.3),
    )
}


def material_by_name(name: str, *, source: str | None = None, field: str | None = None) -> Material:
    """Look a material up in `MATERIALS`, case-insensitively; raise `ConfigError` naming
    the known ones otherwise."""
    for key, mat in MATERIALS.items():
        if key.lower() == name.strip().lower():
            return mat
    known = ", ".join(MATERIALS)
    raise ConfigError(
        f"unknown material {name!r}; known materials: {known}", source=source, field=field
    )
