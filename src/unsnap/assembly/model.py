"""The assembly model: rigid parts with poses, and the snap-fit mates that hold them together.

Frames (DESIGN §3): `T_world_part` maps part coordinates to the world. A mate's root frame
`T_part_root` lives on the hook-carrying part; its x axis is the separation axis s (the way
the hook part moves, relative to the catch part, to come apart), its y axis the deflection
axis d (the way the hook tip moves to clear the undercut) and z = s x d. The beam runs from
the root along -s for the length L; the hook's lip protrudes from the tip toward -d by the
undercut y, behind the catch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import trimesh
from numpy.typing import NDArray

from unsnap.assembly.materials import Material

F64 = NDArray[np.float64]

LateralMode = Literal["auto", "guided", "free"]
"""How the hook part may move along a mate's deflection axis while engaged.

guided: the part is held laterally at the mate (by the mating geometry), so the beam alone
    deflects, cammed by the return face: the classic straight-pull case.
free: the part itself can move along the deflection axis at the mate, against the hook's
    compliance, so a pull tilted toward the release direction helps (the diagonal case).
auto: decided from the geometry (`unsnap.affordance.directions.resolve_lateral_modes`).
"""


@dataclass(frozen=True)
class RootCompliance:
    """Spring elements at the beam root standing for a flexible base (Suri et al. 2000).

    k_t: translational stiffness along the deflection axis [N/m], in (0, inf].
    k_a: axial stiffness along the beam [N/m], in (0, inf].
    k_r: rotational stiffness about the root's z axis [N m/rad], in (0, inf].
    inf means a rigid base.
    """

    k_t: float = math.inf
    k_a: float = math.inf
    k_r: float = math.inf


@dataclass(frozen=True, eq=False)
class SnapFitMate:
    """A cantilever hook on `hook_part` engaging a catch on `catch_part`.

    T_part_root: (4, 4) root frame in the hook part's frame (columns s, d, s x d, origin).
    length: beam length L from the root to the return face's contact [m].
    thickness: beam thickness h along the deflection axis [m].
    width: beam width b along s x d [m].
    undercut: y, how far the tip must deflect to clear the catch [m].
    entry_angle: alpha, the lead-in face's angle to the separation axis [rad], in (0, pi/2).
    return_angle: alpha', the return face's angle to the separation axis [rad], in (0, pi/2);
        pi/2 would be a face square to the pull.
    """

    name: str
    hook_part: str
    catch_part: str
    T_part_root: F64
    length: float
    thickness: float
    width: float
    undercut: float
    entry_angle: float
    return_angle: float
    material: Material
    root: RootCompliance = field(default_factory=RootCompliance)
    lateral: LateralMode = "auto"
    kind: str = ""

    @property
    def separation_axis(self) -> F64:
        """(3,) unit separation axis s in the hook part's frame."""
        return np.array(self.T_part_root[:3, 0], dtype=float)

    @property
    def deflection_axis(self) -> F64:
        """(3,) unit deflection axis d in the hook part's frame."""
        return np.array(self.T_part_root[:3, 1], dtype=float)

    @property
    def root_position(self) -> F64:
        """(3,) root position in the hook part's frame [m]."""
        return np.array(self.T_part_root[:3, 3], dtype=float)

    @property
    def tip_position(self) -> F64:
        """(3,) where the load acts: root - L s, in the hook part's frame [m]."""
        return self.root_position - self.length * self.separation_axis


@dataclass(frozen=True, eq=False)
class Part:
    """A rigid part.

    mesh: surface in the part's own frame [m].
    mass: [kg], > 0.
    T_world_part: (4, 4) pose in the assembled state.
    source: where the mesh came from (file path, primitive or generator), for messages.
    """

    name: str
    mesh: trimesh.Trimesh
    mass: float
    T_world_part: F64
    source: str = ""

    def mesh_world(self) -> trimesh.Trimesh:
        """A copy of the mesh in world coordinates at the assembled pose."""
        m = self.mesh.copy()
        m.apply_transform(self.T_world_part)
        return m


@dataclass(frozen=True, eq=False)
class Assembly:
    """Parts (in file order), mates, and the part to take off (`target`)."""

    name: str
    parts: Mapping[str, Part]
    mates: tuple[SnapFitMate, ...]
    target: str
    source: str | None = None

    def part(self, name: str) -> Part:
        try:
            return self.parts[name]
        except KeyError:
            raise KeyError(
                f"assembly {self.name!r} has no part {name!r}; parts: {list(self.parts)}"
            ) from None

    def mates_of(self, part: str) -> tuple[SnapFitMate, ...]:
        """The mates that `part` takes part in, as hook or catch carrier."""
        return tuple(m for m in self.mates if part in (m.hook_part, m.catch_part))

    def mate(self, name: str) -> SnapFitMate:
        for m in self.mates:
            if m.name == name:
                return m
        raise KeyError(f"assembly {self.name!r} has no mate {name!r}")

    def T_world_root(self, mate: SnapFitMate) -> F64:
        """(4, 4) the mate's root frame in the world, at the assembled pose."""
        return self.part(mate.hook_part).T_world_part @ mate.T_part_root

    def tip_world(self, mate: SnapFitMate) -> F64:
        """(3,) the mate's load point in the world at the assembled pose [m]."""
        T = self.part(mate.hook_part).T_world_part
        return T[:3, :3] @ mate.tip_position + T[:3, 3]
