"""A quality term that predicts holding: a logistic model of the physics check's outcome
(lift and shake, `robots.sim.grasp_physics`) from a contact pair's squeeze stability,
calibrated on generated curved parts.

Why this feature: two flat pads squeezing a curved part push it to turn toward a narrower
orientation between them (the pads do work as they close), so the part rolls until its
width across the pads is at a local minimum; MuJoCo's soft friction, like a rubber pad,
lets it creep there under that couple. A pair holds when it already sits at (or within a few degrees of) such a minimum: when
turning the closing axis by `HOLD_ANGLE_DEG` barely closes the pads, or opens them
(`grasp_stability.width_drop`). An ellipsoid held across its short axis holds; across its
middle or long axis it turns 20-70 deg, with or without the shake (the couple does it, not
the shake's accelerations), however well its normals are aligned.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

HOLD_ANGLE_DEG = 15.0
"""[deg] the turn of the closing axis at which the pads' separation drop is measured."""

# Fitted (Newton's method, L2 0.01) on the best pose of every distinct pair the planner
# finds (up to 100) on 11 generated parts: ellipsoids 40x32x26, 36x30x24 and 44x34x30 mm,
# tori 40x14 and 40x16 mm, blobs 0-5 of `grasp_shapes`; 706 shaken grasps, 28 % held.
# AUC 0.89 in-sample, 0.88 leave-one-shape-out; the drop at 10 deg 0.86, the normals' tilt
# 0.64 (the previous model, tilt and the pads' roll arm: 0.87 on its own, fewer grasps).
HOLD_INTERCEPT = 1.885
HOLD_DROP = -2.354e3  # per m of separation drop


def hold_term(drop: F64) -> F64:
    """(n,) predicted probability of holding through the shake, from the drop of the pads'
    separation [m] when the closing axis turns by `HOLD_ANGLE_DEG` (`width_drop`)."""
    z = HOLD_INTERCEPT + HOLD_DROP * np.asarray(drop, dtype=float)
    return 1.0 / (1.0 + np.exp(-z))
