"""Quality of grasp candidates: small terms in [0, 1], each checkable alone, and their
weighted mean."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from unsnap.affordance.grasp_config import ScoreWeights

F64 = NDArray[np.float64]

DEPTH_PENALTY = 0.1  # quality lost by a grasp at the pad's tip or root instead of its centre


def alignment_term(c1: F64, c2: F64, cos_cone: float) -> F64:
    """(n,) 1 when both squeeze directions are along their inward normals, 0 at the cone's
    edge. c1, c2: (n,) cosines from `cone_cosines`; cos_cone: cos(atan(mu))."""
    c = np.minimum(c1, c2)
    return np.clip((c - cos_cone) / max(1.0 - cos_cone, 1e-12), 0.0, 1.0)


def center_of_mass_term(p1: F64, p2: F64, com: F64, radius: float) -> F64:
    """(n,) 1 when the contact axis passes through the centre of mass `com` (3,), falling
    linearly to 0 at `radius` [m] (the part's bounding radius): gravity's torque about the
    contacts grows with that distance."""
    d = p2 - p1
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-15)
    r = com[None] - p1
    perp = r - (r * d).sum(axis=1, keepdims=True) * d
    return np.clip(1.0 - np.linalg.norm(perp, axis=1) / max(radius, 1e-9), 0.0, 1.0)


def facet_area_term(area1: F64, area2: F64, pad_area: float) -> F64:
    """(n,) smaller of the two contact facets' areas over a finger pad's area, capped at 1."""
    return np.clip(np.minimum(area1, area2) / max(pad_area, 1e-12), 0.0, 1.0)


def approach_term(approach: F64, preferred: F64) -> F64:
    """(n,) (1 + cos angle) / 2 between approach axes (n, 3) and the preferred one (3,)."""
    p = preferred / np.linalg.norm(preferred)
    return 0.5 * (1.0 + approach @ p)


def depth_factor(depth: F64, pad_half: float) -> F64:
    """(n,) multiplier that prefers the contact at the pad's centre."""
    return 1.0 - DEPTH_PENALTY * np.clip(np.abs(depth) / max(pad_half, 1e-9), 0.0, 1.0)


def combine(terms: dict[str, F64], weights: ScoreWeights) -> F64:
    """Weighted mean of the terms named like the `ScoreWeights` fields."""
    wsum = 0.0
    total: F64 | None = None
    for name, value in terms.items():
        w = float(getattr(weights, name))
        total = w * value if total is None else total + w * value
        wsum += w
    if total is None:
        raise ValueError("no score terms")
    return total / max(wsum, 1e-12)
