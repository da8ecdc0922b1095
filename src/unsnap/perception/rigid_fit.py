"""Least-squares rigid (or similarity) transform between corresponding 3D points: Kabsch,
with Umeyama's scale when asked, and the residuals that say how good the fit is."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.errors import UnsnapError

F64 = NDArray[np.float64]


class CalibrationError(UnsnapError, ValueError):
    """Calibration data cannot determine a transform (too few, collinear or non-finite
    points, no board seen)."""


@dataclass(frozen=True)
class RigidFit:
    """T_a_b: (4, 4) maps b coordinates to a (rotation and translation; scale not included).
    scale: the similarity scale s in a = s R b + t (1 for a rigid fit).
    residuals_m: (n,) distances |a_i - (s R b_i + t)| [m].
    """

    T_a_b: F64
    scale: float
    residuals_m: F64

    @property
    def rms_m(self) -> float:
        """Root-mean-square residual [m]."""
        return float(np.sqrt(np.mean(self.residuals_m**2)))

    @property
    def max_m(self) -> float:
        """Largest residual [m]."""
        return float(np.max(self.residuals_m))


def fit_rigid_transform(
    points_a: ArrayLike,
    points_b: ArrayLike,
    *,
    with_scale: bool = False,
    min_spread_m: float = 1e-3,
) -> RigidFit:
    """Best `T_a_b` with points_a ~ T_a_b(points_b), both (n, 3) [m], n >= 3.

    Args:
        with_scale: also fit a uniform scale (Umeyama 1991).
        min_spread_m: the points of b must span at least this much in two directions
            (not all on one line) [m].

    Raises:
        CalibrationError: shape mismatch, fewer than 3 points, non-finite or collinear points.
    """
    A = np.asarray(points_a, dtype=float)
    B = np.asarray(points_b, dtype=float)
    if A.ndim != 2 or A.shape[1] != 3 or A.shape != B.shape:
        raise CalibrationError(
            f"need two (n, 3) arrays of the same shape, got {A.shape} and {B.shape}"
        )
    n = A.shape[0]
    if n < 3:
        raise CalibrationError(f"need at least 3 correspondences, got {n}")
    if not (np.isfinite(A).all() and np.isfinite(B).all()):
        raise CalibrationError("correspondences must be finite")
    mu_a, mu_b = A.mean(axis=0), B.mean(axis=0)
    Ac, Bc = A - mu_a, B - mu_b
    spread = np.linalg.svd(Bc, compute_uv=False) / np.sqrt(n)
    if (
        spread[1] < min_spread_m
        or np.linalg.svd(Ac, compute_uv=False)[1] / np.sqrt(n) < min_spread_m
    ):
        raise CalibrationError(
            f"points are (nearly) collinear: second spread {spread[1] * 1e3:.2f} mm < {min_spread_m * 1e3:.2f} mm"
        )
    cov = Ac.T @ Bc / n
    U, S, Vt = np.linalg.svd(cov)
    D = np.eye(3)
    if np.linalg.det(U) * np.linalg.det(Vt) < 0:
        D[2, 2] = -1.0  # a reflection would fit better; take the best proper rotation
    R = U @ D @ Vt
    scale = float(np.trace(np.diag(S) @ D) / np.mean(np.sum(Bc**2, axis=1))) if with_scale else 1.0
    t = mu_a - scale * R @ mu_b
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = t
    residuals = np.linalg.norm(A - (scale * B @ R.T + t), axis=1)
    return RigidFit(T_a_b=T, scale=scale, residuals_m=residuals)
