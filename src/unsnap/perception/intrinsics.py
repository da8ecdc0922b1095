"""Pinhole camera intrinsics with lens distortion: project camera-frame points to pixels and
deproject pixels with a depth back to camera-frame points.

Camera frame (OpenCV, as in viser and the RGB-D SDKs): x right, y down, z forward along the
optical axis [m]. Pixel coordinates (u, v): u to the right, v down, the centre of the top-left
pixel at (0, 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.errors import ConfigError, check_range
from unsnap.perception import lens
from unsnap.perception.validation import bare_message

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class CameraIntrinsics:
    """Intrinsics of one image stream.

    Attributes:
        width, height: image size [px].
        fx, fy: focal lengths [px].
        cx, cy: principal point [px], pixel-centre convention (top-left pixel centre at 0, 0).
        model: lens distortion model (see `unsnap.perception.lens.LensModel`).
        coeffs: distortion coefficients in the model's order (empty for ``none``).
    """

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    model: str = "none"
    coeffs: tuple[float, ...] = field(default_factory=tuple)

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            v = getattr(self, name)
            if not isinstance(v, int | np.integer) or int(v) < 1:
                raise ConfigError(f"expected a positive integer [px], got {v!r}", field=name)
            object.__setattr__(self, name, int(v))
        for name in ("fx", "fy"):
            object.__setattr__(
                self,
                name,
                check_range(
                    getattr(self, name), field=name, low=0.0, low_inclusive=False, unit="px"
                ),
            )
        for name in ("cx", "cy"):
            v = float(getattr(self, name))
            if not math.isfinite(v):
                raise ConfigError(f"expected a finite number [px], got {v!r}", field=name)
            object.__setattr__(self, name, v)
        if self.model not in lens.MODELS:
            raise ConfigError(
                f"unknown distortion model {self.model!r}; allowed: {', '.join(lens.MODELS)}",
                field="model",
            )
        coeffs = tuple(float(c) for c in self.coeffs)
        if not all(math.isfinite(c) for c in coeffs):
            raise ConfigError(
                f"distortion coefficients must be finite, got {coeffs}", field="coeffs"
            )
        if self.model in lens.ZERO_IS_PINHOLE and coeffs and not any(coeffs):
            # All-zero coefficients: the ideal pinhole, whatever the SDK called the model.
            object.__setattr__(self, "model", "none")
            coeffs = ()
        allowed = lens.COEFF_COUNTS[self.model]
        if len(coeffs) not in allowed:
            raise ConfigError(
                f"model {self.model!r} takes {' or '.join(map(str, allowed))} coefficients, "
                f"got {len(coeffs)}",
                field="coeffs",
            )
        object.__setattr__(self, "coeffs", coeffs)

    # ------------------------------------------------------------------ constructors

    @classmethod
    def from_fovy(cls, *, width: int, height: int, fovy_rad: float) -> CameraIntrinsics:
        """Ideal pinhole with square pixels and a centred principal point, from the vertical field
        of view [rad] (MuJoCo's camera model)."""
        check_range(
            fovy_rad,
            field="fovy_rad",
            low=0.0,
            high=math.pi,
            low_inclusive=False,
            high_inclusive=False,
            unit="rad",
        )
        f = 0.5 * height / math.tan(0.5 * fovy_rad)
        return cls(
            width=width, height=height, fx=f, fy=f, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0
        )

    @classmethod
    def from_hfov(cls, *, width: int, height: int, hfov_rad: float) -> CameraIntrinsics:
        """Nominal pinhole from a horizontal field of view [rad] (a webcam without calibration)."""
        check_range(
            hfov_rad,
            field="hfov_rad",
            low=0.0,
            high=math.pi,
            low_inclusive=False,
            high_inclusive=False,
            unit="rad",
        )
        f = 0.5 * width / math.tan(0.5 * hfov_rad)
        return cls(
            width=width, height=height, fx=f, fy=f, cx=(width - 1) / 2.0, cy=(height - 1) / 2.0
        )

    @classmethod
    def from_dict(cls, d: Any, *, source: str | None = None) -> CameraIntrinsics:
        """Inverse of `to_dict`; errors name `source` and the field."""
        if not isinstance(d, dict):
            raise ConfigError(
                "expected a mapping with width, height, fx, fy, cx, cy",
                source=source,
                field="intrinsics",
            )
        missing = [k for k in ("width", "height", "fx", "fy", "cx", "cy") if k not in d]
        if missing:
            raise ConfigError(f"missing {', '.join(missing)}", source=source, field="intrinsics")
        unknown = set(d) - {"width", "height", "fx", "fy", "cx", "cy", "model", "coeffs"}
        if unknown:
            raise ConfigError(f"unknown keys {sorted(unknown)}", source=source, field="intrinsics")
        try:
            return cls(
                width=d["width"],
                height=d["height"],
                fx=d["fx"],
                fy=d["fy"],
                cx=d["cx"],
                cy=d["cy"],
                model=d.get("model", "none"),
                coeffs=tuple(d.get("coeffs") or ()),
            )
        except ConfigError as e:
            raise ConfigError(
                bare_message(e), source=source, field=f"intrinsics.{e.field}"
            ) from None
        except (TypeError, ValueError) as e:
            raise ConfigError(str(e), source=source, field="intrinsics") from None

    def to_dict(self) -> dict[str, Any]:
        """Plain types for YAML/JSON (floats kept at full precision)."""
        return {
            "width": self.width,
            "height": self.height,
            "fx": self.fx,
            "fy": self.fy,
            "cx": self.cx,
            "cy": self.cy,
            "model": self.model,
            "coeffs": list(self.coeffs),
        }

    # ------------------------------------------------------------------ matrices

    @property
    def K(self) -> F64:
        """(3, 3) camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @property
    def opencv_distortion(self) -> F64:
        """Coefficients for OpenCV functions (solvePnP, projectPoints): (k,) float64.

        Only exact for ``none`` and ``brown_conrady``; the RealSense Brown-Conrady variants
        apply the tangential terms to the radially scaled coordinates, which differs from
        OpenCV's model by hundredths of a pixel at their usual small coefficients. Raises
        `ConfigError` for the fisheye models, which OpenCV's pinhole functions cannot take.
        """
        if self.model in lens.FISHEYE:
            raise ConfigError(
                f"OpenCV's pinhole functions cannot model a {self.model!r} lens; "
                "undistort with normalized_rays() first",
                field="model",
            )
        return np.asarray(self.coeffs, dtype=float) if self.coeffs else np.zeros(5)

    def scaled(self, width: int, height: int) -> CameraIntrinsics:
        """The same lens at another resolution (a resized image)."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(
            width=width,
            height=height,
            fx=self.fx * sx,
            fy=self.fy * sy,
            cx=(self.cx + 0.5) * sx - 0.5,
            cy=(self.cy + 0.5) * sy - 0.5,
            model=self.model,
            coeffs=self.coeffs,
        )

    def contains(self, uv: ArrayLike) -> NDArray[np.bool_]:
        """(n, 2) pixels -> (n,) True where inside the image."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        return (
            np.isfinite(uv).all(axis=1)
            & (uv[:, 0] >= -0.5)
            & (uv[:, 0] < self.width - 0.5)
            & (uv[:, 1] >= -0.5)
            & (uv[:, 1] < self.height - 0.5)
        )

    # ------------------------------------------------------------------ projection

    def project(self, points_cam: ArrayLike) -> F64:
        """(n, 3) or (3,) camera-frame points [m] -> (n, 2) or (2,) pixels; NaN for z <= 0."""
        P = np.asarray(points_cam, dtype=float)
        single = P.ndim == 1
        P = P.reshape(-1, 3)
        z = P[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            xy = P[:, :2] / z[:, None]
        xy[~(z > 0)] = np.nan
        xy = lens.distort(self.model, self.coeffs, xy)
        uv = np.stack([self.fx * xy[:, 0] + self.cx, self.fy * xy[:, 1] + self.cy], axis=1)
        return uv[0] if single else uv

    def normalized_rays(self, uv: ArrayLike) -> F64:
        """(n, 2) pixels -> (n, 2) undistorted normalised coordinates (x/z, y/z)."""
        uv = np.asarray(uv, dtype=float).reshape(-1, 2)
        xy = np.stack([(uv[:, 0] - self.cx) / self.fx, (uv[:, 1] - self.cy) / self.fy], axis=1)
        return lens.undistort(self.model, self.coeffs, xy)

    def deproject(self, uv: ArrayLike, depth_m: ArrayLike) -> F64:
        """(n, 2) pixels and (n,) depths along the optical axis [m] -> (n, 3) camera points [m].

        A (2,) pixel with a scalar depth gives a (3,) point.
        """
        uv_arr = np.asarray(uv, dtype=float)
        single = uv_arr.ndim == 1
        xy = self.normalized_rays(uv_arr)
        z = np.asarray(depth_m, dtype=float).reshape(-1)
        P = np.empty((xy.shape[0], 3))
        P[:, 0] = xy[:, 0] * z
        P[:, 1] = xy[:, 1] * z
        P[:, 2] = z
        return P[0] if single else P
