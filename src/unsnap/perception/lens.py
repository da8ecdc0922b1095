"""Lens distortion models on normalised image coordinates (x/z, y/z of a camera-frame point):
`distort` maps an ideal pinhole ray to where the lens puts it in the image, `undistort` maps
an image ray back.

The RealSense models follow librealsense's own `rs2_project_point_to_pixel` (`distort`) and
`rs2_deproject_pixel_to_point` (`undistort`) in include/librealsense2/rsutil.h of
librealsense 2.59 (whose inverse Brown-Conrady deprojection iterates; releases before 2021
undid it in one direct step).
`rs.align` places depth in the colour image with the same projection, so a pixel of aligned
depth deprojects to the point the SDK put there. ``brown_conrady`` is also OpenCV's model,
with OpenCV's 8-coefficient rational form (Orbbec calibrations).
"""

from __future__ import annotations

from typing import Literal, get_args

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

LensModel = Literal[
    "none",
    "brown_conrady",
    "inverse_brown_conrady",
    "modified_brown_conrady",
    "ftheta",
    "kannala_brandt4",
]
"""Lens models and their coefficients (RealSense always reports 5; unused ones are 0).

- ``none``: ideal pinhole.
- ``brown_conrady`` (k1, k2, p1, p2[, k3[, k4, k5, k6]]): OpenCV's model; radial and
  tangential terms on the undistorted coordinates (Orbbec, OpenCV calibrations, RealSense
  ``brown_conrady``).
- ``inverse_brown_conrady``, ``modified_brown_conrady`` (k1, k2, p1, p2, k3): RealSense's
  variants (D455-class colour sensors): the radial factor scales the coordinates first and
  the tangential terms act on the scaled ones. librealsense projects both the same way; it
  inverts ``inverse_brown_conrady`` by iteration and refuses to deproject
  ``modified_brown_conrady`` (an assert); here both invert by that same iteration.
- ``ftheta`` (w[, ...]): the field-of-view fisheye model, r_d = atan(2 r tan(w/2)) / w.
- ``kannala_brandt4`` (k1, k2, k3, k4[, unused]): equidistant fisheye, r_d = theta (1 + k1
  theta^2 + ... + k4 theta^8) with theta = atan(r) (T265).
"""

MODELS: tuple[str, ...] = get_args(LensModel)
COEFF_COUNTS: dict[str, tuple[int, ...]] = {
    "none": (0,),
    "brown_conrady": (4, 5, 8),
    "inverse_brown_conrady": (5,),
    "modified_brown_conrady": (5,),
    "ftheta": (1, 5),
    "kannala_brandt4": (4, 5),
}
FISHEYE: frozenset[str] = frozenset({"ftheta", "kannala_brandt4"})
"""Models OpenCV's pinhole distortion cannot express."""

ZERO_IS_PINHOLE: frozenset[str] = frozenset(MODELS) - {"kannala_brandt4"}
"""Models that are the ideal pinhole when every coefficient is 0 (Kannala-Brandt with zero
coefficients is still an equidistant fisheye; F-theta tends to the pinhole as w -> 0)."""

_ITERATIONS = 20  # rsutil.h iterates 10 times; more costs nothing and converges further
_NEWTON_STEPS = 8  # rsutil.h takes at most 4 Newton steps for Kannala-Brandt
_CONVERGED = 1e-10  # [normalised units]: 1e-7 px at a focal length of 1000 px
_EPS = 1e-12  # rsutil.h clamps r to FLT_EPSILON the same way, to avoid 0 / 0


def distort(model: str, coeffs: tuple[float, ...], xy: F64) -> F64:
    """(n, 2) undistorted -> (n, 2) distorted normalised coordinates (projection)."""
    if model == "none":
        return xy
    r2: F64 = np.einsum("ij,ij->i", xy, xy)
    if model == "brown_conrady":
        return _with_tangential(xy * _radial(coeffs, r2)[:, None], xy, r2, coeffs)
    if model in ("inverse_brown_conrady", "modified_brown_conrady"):
        scaled = xy * _radial(coeffs, r2)[:, None]
        return _with_tangential(scaled, scaled, r2, coeffs)
    r = np.maximum(np.sqrt(r2), _EPS)
    if model == "ftheta":
        w = coeffs[0]
        rd = np.arctan(2.0 * r * np.tan(w / 2.0)) / w
    elif model == "kannala_brandt4":
        theta = np.arctan(r)
        rd = theta * _kb_series(coeffs, theta * theta)
    else:
        raise ValueError(f"unknown lens model {model!r}")
    return xy * (rd / r)[:, None]


def undistort(model: str, coeffs: tuple[float, ...], xy_d: F64) -> F64:
    """(n, 2) distorted -> (n, 2) undistorted normalised coordinates (deprojection)."""
    if model == "none":
        return xy_d
    if model in ("brown_conrady", "inverse_brown_conrady", "modified_brown_conrady"):
        # Fixed point of xy_d = radial * xy + tangential(...): xy = (xy_d - tangential) /
        # radial, the tangential terms evaluated at the current estimate. For brown_conrady
        # they act on xy (OpenCV's undistortPoints); for the RealSense variants on the
        # radially scaled xy (rsutil.h: xq = x / icdist).
        xy = xy_d.copy()
        scaled_tangential = model != "brown_conrady"
        for _ in range(_ITERATIONS):
            r2: F64 = np.einsum("ij,ij->i", xy, xy)
            radial = _radial(coeffs, r2)[:, None]
            at = xy * radial if scaled_tangential else xy
            prev, xy = xy, (xy_d - _with_tangential(np.zeros_like(xy), at, r2, coeffs)) / radial
            if not (np.abs(xy - prev) > _CONVERGED).any():  # NaN rows (no pixel) never hold it
                break
        return xy
    rd = np.maximum(np.hypot(xy_d[:, 0], xy_d[:, 1]), _EPS)
    if model == "ftheta":
        # The exact inverse of the projection. rsutil.h divides by atan(2 tan(w/2)) here
        # instead of 2 tan(w/2), so its own deprojection does not invert its projection.
        w = coeffs[0]
        r = np.tan(w * rd) / (2.0 * np.tan(w / 2.0))
    elif model == "kannala_brandt4":
        theta = rd.copy()
        for _ in range(_NEWTON_STEPS):  # Newton on theta * series(theta^2) = rd
            t2 = theta * theta
            f = theta * _kb_series(coeffs, t2) - rd
            k1, k2, k3, k4 = coeffs[:4]
            df = 1.0 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + 9 * t2 * k4)))
            theta = theta - f / df
        r = np.tan(theta)
    else:
        raise ValueError(f"unknown lens model {model!r}")
    return xy_d * (r / rd)[:, None]


def _radial(c: tuple[float, ...], r2: F64) -> F64:
    """1 + k1 r^2 + k2 r^4 + k3 r^6, divided by 1 + k4 r^2 + k5 r^4 + k6 r^6 if given."""
    k3 = c[4] if len(c) > 4 else 0.0
    radial = 1.0 + r2 * (c[0] + r2 * (c[1] + r2 * k3))
    if len(c) == 8:
        radial = radial / (1.0 + r2 * (c[5] + r2 * (c[6] + r2 * c[7])))
    return radial


def _with_tangential(base: F64, at: F64, r2: F64, c: tuple[float, ...]) -> F64:
    """base + the tangential terms (p1 = c[2], p2 = c[3]) evaluated at `at`, with r^2 = r2."""
    p1, p2 = c[2], c[3]
    x, y = at[:, 0], at[:, 1]
    dx = 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    dy = 2 * p2 * x * y + p1 * (r2 + 2 * y * y)
    return base + np.stack([dx, dy], axis=1)


def _kb_series(c: tuple[float, ...], t2: F64) -> F64:
    k1, k2, k3, k4 = c[:4]
    return 1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))
