"""Camera-to-world calibration `T_world_cam`: from 3D point correspondences (Kabsch) or
from ChArUco board views, and its YAML file (validated when loaded).

File format (version 1)::

    format: unsnap-camera-calibration
    version: 1
    T_world_cam:
      position_m: [x, y, z]              # camera origin in the world frame [m]
      quaternion_wxyz: [w, x, y, z]      # camera orientation (OpenCV axes), unit norm
    method: correspondences | charuco | manual
    residual_rms_m: 0.0011               # fit residual (null if unknown)
    residual_max_m: 0.0024
    reprojection_rms_px: null            # ChArUco only
    observations: 24                     # correspondences or board views used
    camera: "Orbbec Femto Mega"          # free text
    created: "2025-01-01T12:00:00+00:00"
"""

from __future__ import annotations

import datetime as _dt
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray
from pydantic import BaseModel, ConfigDict, Field, field_validator

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import (
    matrix_to_quat,
    pose_to_transform,
    quat_normalize,
    transform_inverse,
)
from unsnap.perception.charuco import BoardObservation
from unsnap.perception.rigid_fit import CalibrationError, RigidFit, fit_rigid_transform
from unsnap.perception.validation import read_yaml_mapping, validate_model

F64 = NDArray[np.float64]

FORMAT_NAME = "unsnap-camera-calibration"
FORMAT_VERSION = 1
MAX_CAMERA_DISTANCE_M = 20.0
"""A camera farther than this from the world origin is a unit mistake (mm for m) [m]."""
QUATERNION_NORM_TOL = 1e-3
MAX_POINT_DISTANCE_M = 1000.0
"""A correspondence farther than this from its frame's origin is a unit mistake or garbage [m]."""

Method = Literal["correspondences", "charuco", "manual"]

__all__ = [
    "CalibrationError",
    "CameraCalibration",
    "InconsistentCorrespondencesError",
    "board_view_T_world_cam",
    "calibrate_from_board",
    "calibrate_from_correspondences",
    "load_calibration",
    "save_calibration",
]


@dataclass(frozen=True)
class CameraCalibration:
    """T_world_cam: (4, 4) maps camera coordinates (OpenCV axes) to world coordinates."""

    T_world_cam: F64
    method: Method = "manual"
    residual_rms_m: float | None = None
    residual_max_m: float | None = None
    reprojection_rms_px: float | None = None
    observations: int = 0
    camera: str = ""
    created: str = ""


class InconsistentCorrespondencesError(CalibrationError):
    """A fit was found but its residual is above the allowed: the points disagree (a wrong
    point, a flipped axis, mixed units). The message names the worst points."""


def calibrate_from_correspondences(
    points_world: ArrayLike,
    points_cam: ArrayLike,
    *,
    camera: str = "",
    max_rms_m: float | None = None,
    labels: Sequence[str] | None = None,
) -> CameraCalibration:
    """T_world_cam from the same physical points measured in the world frame (e.g. the
    robot's tool tip from forward kinematics) and in the camera frame, both (n, 3) [m].

    max_rms_m: refuse a fit whose residual rms is above this [m] (None: accept any);
    labels: (n,) names of the points for that message (default: "point 1", ...).

    Raises:
        InconsistentCorrespondencesError: rms above `max_rms_m`, naming the worst points.
        CalibrationError: too few, non-finite or collinear points.
    """
    points_world = _points(points_world, "points_world")
    points_cam = _points(points_cam, "points_cam")
    if labels is not None and len(labels) != len(points_world):
        raise CalibrationError(
            f"labels: {len(labels)} names for {len(points_world)} correspondences"
        )
    fit = fit_rigid_transform(points_world, points_cam)
    if max_rms_m is not None and fit.rms_m > max_rms_m:
        raise InconsistentCorrespondencesError(
            _disagreement(fit, points_world, points_cam, max_rms_m=max_rms_m, labels=labels)
        )
    return CameraCalibration(
        T_world_cam=fit.T_a_b,
        method="correspondences",
        residual_rms_m=fit.rms_m,
        residual_max_m=fit.max_m,
        observations=len(fit.residuals_m),
        camera=camera,
        created=_now(),
    )


def _points(value: ArrayLike, name: str) -> F64:
    """`value` as an (n, 3) array of finite points within `MAX_POINT_DISTANCE_M` [m], or
    CalibrationError naming the argument (fit_rigid_transform's SVD breaks down on
    numbers near the float limit)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise CalibrationError(f"{name}: expected an (n, 3) array of numbers [m]") from None
    if a.ndim != 2 or a.shape[1] != 3:
        raise CalibrationError(f"{name}: expected an (n, 3) array [m], got shape {a.shape}")
    if not np.isfinite(a).all():
        raise CalibrationError(f"{name}: correspondences must be finite")
    far = float(np.abs(a).max(initial=0.0))
    if far > MAX_POINT_DISTANCE_M:
        raise CalibrationError(
            f"{name}: a coordinate of {far:g} m is outside the allowed range "
            f"[-{MAX_POINT_DISTANCE_M:g}, {MAX_POINT_DISTANCE_M:g}] m (units are metres)"
        )
    return a


def _disagreement(
    fit: RigidFit,
    points_world: ArrayLike,
    points_cam: ArrayLike,
    *,
    max_rms_m: float,
    labels: Sequence[str] | None,
    worst: int = 3,
) -> str:
    """Why a fit is refused: its rms against the allowed, the worst points, and a scale
    mismatch when a similarity fit explains the points much better."""
    r = fit.residuals_m
    names = list(labels) if labels is not None else [f"point {i + 1}" for i in range(len(r))]
    order = np.argsort(-r, kind="stable")[:worst]
    text = (
        f"the correspondences disagree: residual rms {fit.rms_m * 1e3:.1f} mm is above the "
        f"allowed {max_rms_m * 1e3:g} mm; worst: "
        + ", ".join(f"{names[i]} ({r[i] * 1e3:.1f} mm)" for i in order)
    )
    scaled = fit_rigid_transform(points_world, points_cam, with_scale=True)
    mismatch = scaled.scale > 0 and abs(math.log(scaled.scale)) > math.log(1.05)
    if mismatch and scaled.rms_m < 0.1 * fit.rms_m:
        text += (
            f"; the world points are {scaled.scale:.3g}x the camera points in scale (mixed "
            f"units?): with that scale the rms would be {scaled.rms_m * 1e3:.1f} mm"
        )
    return text


def calibrate_from_board(
    observations: Sequence[BoardObservation], T_world_board: ArrayLike, *, camera: str = ""
) -> CameraCalibration:
    """T_world_cam from views of a board lying still at the known pose `T_world_board`.

    All views' corners are pooled into one Kabsch fit (world corners from `T_world_board`,
    camera corners from each view's board pose), so the residual reports how consistent
    the views are.
    """
    if not observations:
        raise CalibrationError("no board observations (the board was not detected)")
    Twb = np.asarray(T_world_board, dtype=float)
    world = np.concatenate([o.corners_board @ Twb[:3, :3].T + Twb[:3, 3] for o in observations])
    cam = np.concatenate([o.corners_cam for o in observations])
    fit = fit_rigid_transform(world, cam)
    rms_px = float(np.sqrt(np.mean([o.reprojection_rms_px**2 for o in observations])))
    return CameraCalibration(
        T_world_cam=fit.T_a_b,
        method="charuco",
        residual_rms_m=fit.rms_m,
        residual_max_m=fit.max_m,
        reprojection_rms_px=rms_px,
        observations=len(observations),
        camera=camera,
        created=_now(),
    )


def board_view_T_world_cam(observation: BoardObservation, T_world_board: ArrayLike) -> F64:
    """T_world_cam implied by one board view: T_world_board @ inv(T_cam_board)."""
    return np.asarray(T_world_board, dtype=float) @ transform_inverse(observation.T_cam_board)


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


# ---------------------------------------------------------------------- file


class _Pose(BaseModel):
    model_config = ConfigDict(extra="forbid")
    position_m: list[float] = Field(min_length=3, max_length=3)
    quaternion_wxyz: list[float] = Field(min_length=4, max_length=4)

    @field_validator("position_m")
    @classmethod
    def _position(cls, v: list[float]) -> list[float]:
        if not all(math.isfinite(x) for x in v):
            raise ValueError("must be finite")
        n = math.sqrt(sum(x * x for x in v))
        if n > MAX_CAMERA_DISTANCE_M:
            raise ValueError(
                f"camera is {n:g} m from the world origin; allowed [0, {MAX_CAMERA_DISTANCE_M:g}] m (units are metres)"
            )
        return v

    @field_validator("quaternion_wxyz")
    @classmethod
    def _quat(cls, v: list[float]) -> list[float]:
        n = math.sqrt(sum(x * x for x in v))
        if not math.isfinite(n) or abs(n - 1.0) > QUATERNION_NORM_TOL:
            raise ValueError(
                f"norm {n:g} is outside the allowed range [{1 - QUATERNION_NORM_TOL:g}, {1 + QUATERNION_NORM_TOL:g}]"
            )
        return v


class _CalibrationFile(BaseModel):
    model_config = ConfigDict(extra="forbid")
    format: Literal["unsnap-camera-calibration"]
    version: Literal[1]
    T_world_cam: _Pose
    method: Method = "manual"
    residual_rms_m: float | None = Field(default=None, ge=0.0)
    residual_max_m: float | None = Field(default=None, ge=0.0)
    reprojection_rms_px: float | None = Field(default=None, ge=0.0)
    observations: int = Field(default=0, ge=0)
    camera: str = ""
    created: str = ""


def save_calibration(path: str | Path, calibration: CameraCalibration) -> None:
    """Write `calibration` as YAML (see the module docstring)."""
    T = np.asarray(calibration.T_world_cam, dtype=float)
    _check_rigid(T, source=str(path))
    q = matrix_to_quat(T[:3, :3])
    data: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "T_world_cam": {
            "position_m": [float(x) for x in T[:3, 3]],
            "quaternion_wxyz": [float(x) for x in q],
        },
        "method": calibration.method,
        "residual_rms_m": calibration.residual_rms_m,
        "residual_max_m": calibration.residual_max_m,
        "reprojection_rms_px": calibration.reprojection_rms_px,
        "observations": int(calibration.observations),
        "camera": calibration.camera,
        "created": calibration.created,
    }
    Path(path).write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")


def load_calibration(path: str | Path) -> CameraCalibration:
    """Read and validate a calibration file; `ConfigError` names the file and field."""
    f = validate_model(_CalibrationFile, read_yaml_mapping(path), source=str(path))
    q = quat_normalize(f.T_world_cam.quaternion_wxyz)
    return CameraCalibration(
        T_world_cam=pose_to_transform(f.T_world_cam.position_m, q),
        method=f.method,
        residual_rms_m=f.residual_rms_m,
        residual_max_m=f.residual_max_m,
        reprojection_rms_px=f.reprojection_rms_px,
        observations=f.observations,
        camera=f.camera,
        created=f.created,
    )


def _check_rigid(T: F64, *, source: str) -> None:
    if T.shape != (4, 4) or not np.isfinite(T).all():
        raise ConfigError("must be a finite 4x4 transform", source=source, field="T_world_cam")
    R = T[:3, :3]
    if np.abs(R.T @ R - np.eye(3)).max() > 1e-6 or np.linalg.det(R) < 0:
        raise ConfigError(
            "rotation part is not a proper rotation", source=source, field="T_world_cam"
        )
