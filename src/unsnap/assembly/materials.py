"""Snap-fit materials: Young's modulus, permissible strain and friction, by name or by value.

The table holds typical handbook values for short-term snap-fit design (single joining
operation, room temperature); friction is for the hook sliding on the mating part. They are
starting points, not data sheets: give a material by value in the assembly file when you
have one.

The loss factor (tan delta) is the material's own damping at room temperature and low
frequency, the order of magnitude dynamic mechanical analysis gives for each family (M. P.
Sepe, Dynamic Mechanical Analysis for Plastics Engineering, Plastics Design Library, 1998:
glassy amorphous polymers such as ABS and PC about 0.01-0.02 well below their glass
transition; semicrystalline POM about 0.02-0.04; PP, whose glass transition lies near 0 C,
about 0.05-0.1; spring steel about 1e-3). The simulated hook damps its spring with it
(damping ratio = loss factor / 2): a hook is a polymer beam, not a dashpot.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from unsnap.errors import ConfigError

DEFAULT_LOSS_FACTOR = 0.02
"""A material given by value without a loss factor: a glassy engineering thermoplastic's."""


@dataclass(frozen=True)
class Material:
    """A hook material.

    name: label used in reports.
    youngs_modulus: E [Pa], > 0.
    permissible_strain: largest root strain the hook survives [-] (0.025 = 2.5 %), in (0, 1).
    friction: Coulomb friction coefficient mu between hook and catch [-], >= 0.
    loss_factor: tan delta of the material at room temperature [-], in [0, 1).
    """

    name: str
    youngs_modulus: float
    permissible_strain: float
    friction: float
    loss_factor: float = DEFAULT_LOSS_FACTOR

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
        if not (math.isfinite(self.loss_factor) and 0 <= self.loss_factor < 1):
            raise ConfigError(
                f"{self.loss_factor!r} is outside the allowed range [0, 1)",
                field="material.loss_factor",
            )


MATERIALS: dict[str, Material] = {
    m.name: m
    for m in (
        Material(
            "PP", youngs_modulus=1.3e9, permissible_strain=0.06, friction=0.3, loss_factor=0.07
        ),
        Material(
            "ABS", youngs_modulus=2.3e9, permissible_strain=0.025, friction=0.5, loss_factor=0.015
        ),
        Material(
            "PC/ABS",
            youngs_modulus=2.4e9,
            permissible_strain=0.025,
            friction=0.5,
            loss_factor=0.015,
        ),
        Material(
            "POM", youngs_modulus=2.9e9, permissible_strain=0.06, friction=0.25, loss_factor=0.03
        ),
        Material(
            "spring steel",
            youngs_modulus=2.0e11,
            permissible_strain=0.007,
            friction=0.3,
            loss_factor=0.001,
        ),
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
