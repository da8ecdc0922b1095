"""What the cell's objects are made of: free rigid bodies (`BodySpec`), their shapes
(`GeomSpec`) and the welds between them (`WeldSpec`). The appliance's bodies are written
as these (`appliance.py`), and the cell builds its model from them (`cell.py`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class GeomSpec:
    """A collision/visual shape of a body: a primitive (box half sizes, cylinder radius+half
    length, sphere radius) or a mesh (vertices (n, 3) [m], faces (m, 3)), in the body frame."""

    kind: str  # "box" | "cylinder" | "sphere" | "mesh"
    size: tuple[float, ...] = ()
    pos: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.7, 1.0)
    friction: tuple[float, float, float] = (0.6, 0.005, 0.0001)
    # Stiff contacts: thin parts squeezed by a gripper must not sink through the pads.
    solref: tuple[float, float] = (0.004, 1.0)
    solimp: tuple[float, ...] = (0.95, 0.99, 0.001, 0.5, 2.0)
    # MuJoCo takes a contact's solref, solimp, friction and condim from the geom of higher
    # priority (equal priorities mix them); a flexible wall outranks the stiff part geoms so
    # its compliance governs its contacts, and the finger pads outrank the walls.
    priority: int = 0


@dataclass(frozen=True)
class BodySpec:
    """A free rigid body in the cell (a part of the appliance or a test object)."""

    name: str
    mass: float  # [kg]
    pos: tuple[float, float, float]
    geoms: tuple[GeomSpec, ...]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    free: bool = True


@dataclass(frozen=True)
class WeldSpec:
    """A rigid connection between two bodies (held at their relative pose at build time)."""

    name: str
    body_a: str
    body_b: str
