"""A quality term that predicts holding: a logistic model of the physics check's outcome
(lift and shake, `robots.sim.grasp_physics`) from two features of a contact pair,
calibrated on generated curved parts.

Why these two: flat parallel pads on a curved part touch where the surface stands out most
toward each pad, not necessarily on the squeeze axis; the squeeze then makes a couple that
rolls the part between the pads until the two touch points line up (an ellipsoid turns
toward its narrowest width), and MuJoCo's pads resist that rolling only through the size
of the contact patch. So: the tilt [rad] between the squeeze axis and the less aligned of
the two contact normals, and the roll arm: the sideways offset between the two pads'
touch centroids (`grasp_surface.PatchResult.centroid`) over the smaller contact patch's
radius.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

# Fitted (Newton's method, L2 0.01) on 180 shaken grasps: the 30 best distinct grasps on
# each of the ellipsoid, torus and blobs 0-3 of `grasp_shapes`, 51 % of them held.
# In-sample AUC 0.875, leave-one-shape-out 0.867; tilt alone 0.79, roll arm alone 0.78; the
# quality terms before it (alignment, centre of mass, facet area, approach) 0.46.
HOLD_INTERCEPT = 4.552
HOLD_TILT = -13.342  # per rad
HOLD_ROLL = -1.342  # per unit of roll arm


def roll_arm(centroid1: F64, centroid2: F64, axis: F64, patch_radius: F64) -> F64:
    """(n,) sideways offset between the pads' touch centroids (n, 3) [m] across unit
    squeeze axes (n, 3), over the smaller patch radius (n,) [m]."""
    d = centroid2 - centroid1
    side = d - (d * axis).sum(axis=1, keepdims=True) * axis
    return np.linalg.norm(side, axis=1) / np.maximum(patch_radius, 1e-6)


def hold_term(cos1: F64, cos2: F64, roll: F64) -> F64:
    """(n,) predicted probability of holding through the shake, from the cosines of each
    finger's squeeze against its inward normal (`grasp_antipodal.cone_cosines`) and the
    roll arm (`roll_arm`)."""
    tilt = np.arccos(np.clip(np.minimum(cos1, cos2), -1.0, 1.0))
    z = HOLD_INTERCEPT + HOLD_TILT * tilt + HOLD_ROLL * roll
    return 1.0 / (1.0 + np.exp(-z))
