"""The paper's hand frame from three 3D keypoints, in the camera frame.

Origin at the wrist; x the bisector of the angle between wrist->index-finger base and
wrist->thumb base (the sum of the two unit vectors: it points from the wrist into the
palm, between thumb and index); y the camera's depth direction (its optical axis),
orthogonalised against x; z = x cross y. The roll of the palm about x is therefore not
observed: y always lies in the plane of x and the optical axis, as the paper defines it.

Degenerate configurations are refused with `DegenerateHandFrameError`, never returned as a
wrong frame: a zero-length wrist->base vector, thumb and index bases on opposite sides
of the wrist on one line (no bisector), or an x axis within `min_view_angle_rad` of the
optical axis (y undefined).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.errors import UnsnapError

F64 = NDArray[np.float64]

OPTICAL_AXIS = np.array([0.0, 0.0, 1.0])
"""The camera's depth direction in its own frame (OpenCV axes)."""

MIN_BASE_LENGTH_M = 0.005
"""Shorter wrist->base vectors are treated as coincident points [m]."""

MIN_VIEW_ANGLE_RAD = math.radians(8.0)
"""Default smallest angle between the x axis and the optical axis [rad]."""


class DegenerateHandFrameError(UnsnapError, ValueError):
    """The keypoints do not define the hand frame (coincident or collinear points, or the x
    axis along the optical axis)."""


def hand_frame(
    wrist: ArrayLike,
    index_base: ArrayLike,
    thumb_base: ArrayLike,
    *,
    view_dir: ArrayLike = OPTICAL_AXIS,
    min_view_angle_rad: float = MIN_VIEW_ANGLE_RAD,
    min_base_length_m: float = MIN_BASE_LENGTH_M,
) -> F64:
    """`T_cam_hand` (4, 4) from wrist, index-finger base and thumb base positions (3,) [m].

    Args:
        view_dir: (3,) the camera's depth direction in the points' frame (default +z).
        min_view_angle_rad: refuse when x is closer than this to `view_dir` (or its opposite).
        min_base_length_m: refuse shorter wrist->base vectors [m].

    Raises:
        DegenerateHandFrameError: see the module docstring.
    """
    o = np.asarray(wrist, dtype=float)
    a = np.asarray(index_base, dtype=float) - o
    b = np.asarray(thumb_base, dtype=float) - o
    la = math.sqrt(float(a @ a))
    lb = math.sqrt(float(b @ b))
    if not (math.isfinite(la) and math.isfinite(lb)):
        raise DegenerateHandFrameError("keypoints must be finite")
    if la < min_base_length_m or lb < min_base_length_m:
        raise DegenerateHandFrameError(
            f"wrist->index ({la * 1e3:.1f} mm) and wrist->thumb ({lb * 1e3:.1f} mm) must both be at least "
            f"{min_base_length_m * 1e3:.1f} mm long"
        )
    s = a / la + b / lb
    ls = math.sqrt(float(s @ s))
    if ls < 1e-6:
        raise DegenerateHandFrameError(
            "thumb and index bases are opposite each other through the wrist: no bisector"
        )
    x = s / ls
    d = np.asarray(view_dir, dtype=float)
    d = d / math.sqrt(float(d @ d))
    y = d - float(d @ x) * x
    ly = math.sqrt(float(y @ y))
    if ly < math.sin(min_view_angle_rad):
        raise DegenerateHandFrameError(
            f"the hand's x axis is within {math.degrees(math.asin(min(ly, 1.0))):.1f} deg of the camera's "
            f"depth direction (at least {math.degrees(min_view_angle_rad):.1f} deg needed)"
        )
    y = y / ly
    T = np.eye(4)
    T[:3, 0] = x
    T[:3, 1] = y
    T[:3, 2] = (
        x[1] * y[2] - x[2] * y[1],
        x[2] * y[0] - x[0] * y[2],
        x[0] * y[1] - x[1] * y[0],
    )
    T[:3, 3] = o
    return T
