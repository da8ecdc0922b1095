"""The lens models against librealsense's own formulas.

`_rs_project` and `_rs_deproject` below are transcriptions, in float32 as the SDK computes,
of `rs2_project_point_to_pixel` and `rs2_deproject_pixel_to_point` in librealsense 2.59's
include/librealsense2/rsutil.h, written independently of `unsnap.perception.lens`."""

import math

import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.perception.intrinsics import CameraIntrinsics

f32 = np.float32

# A D455 colour stream at 1280x720: the distortion coefficients a D455 reported in
# librealsense issue #9551 (firmware 5.12.6, "Inverse Brown Conrady"), with a D455's usual
# focal length and principal point at that size.
D455 = dict(
    width=1280,
    height=720,
    fx=640.9,
    fy=640.2,
    cx=641.5,
    cy=363.8,
    model="inverse_brown_conrady",
    coeffs=(
        -0.0565362684428692,
        0.068201869726181,
        0.0003659751964733,
        0.000692575704306364,
        -0.0218431670218706,
    ),
)
CORNERS_AND_EDGES = [
    (0, 0),
    (1279, 0),
    (0, 719),
    (1279, 719),
    (0, 360),
    (1279, 360),
    (640, 0),
    (640, 719),
]


T265 = dict(width=848, height=800, fx=286.0, fy=286.5, cx=421.7, cy=399.2)
KB4 = (-0.0063, 0.0412, -0.0382, 0.0068, 0.0)  # a T265 fisheye's


def _rs_project(K, point):
    c = [f32(v) for v in (list(K.coeffs) + [0.0] * 5)[:5]]
    x, y = f32(point[0]) / f32(point[2]), f32(point[1]) / f32(point[2])
    if K.model in ("modified_brown_conrady", "inverse_brown_conrady"):
        r2 = x * x + y * y
        f = f32(1) + c[0] * r2 + c[1] * r2 * r2 + c[4] * r2 * r2 * r2
        x, y = x * f, y * f
        dx = x + f32(2) * c[2] * x * y + c[3] * (r2 + f32(2) * x * x)
        dy = y + f32(2) * c[3] * x * y + c[2] * (r2 + f32(2) * y * y)
        x, y = dx, dy
    if K.model == "brown_conrady":
        r2 = x * x + y * y
        f = f32(1) + c[0] * r2 + c[1] * r2 * r2 + c[4] * r2 * r2 * r2
        dx = x * f + f32(2) * c[2] * x * y + c[3] * (r2 + f32(2) * x * x)
        dy = y * f + f32(2) * c[3] * x * y + c[2] * (r2 + f32(2) * y * y)
        x, y = dx, dy
    if K.model == "ftheta":
        r = max(f32(math.sqrt(x * x + y * y)), np.finfo(f32).eps)
        rd = f32(1.0 / c[0] * math.atan(2 * r * math.tan(c[0] / f32(2))))
        x, y = x * rd / r, y * rd / r
    if K.model == "kannala_brandt4":
        r = max(f32(math.sqrt(x * x + y * y)), np.finfo(f32).eps)
        theta = f32(math.atan(r))
        t2 = theta * theta
        rd = theta * (f32(1) + t2 * (c[0] + t2 * (c[1] + t2 * (c[2] + t2 * c[3]))))
        x, y = x * rd / r, y * rd / r
    return np.array([x * f32(K.fx) + f32(K.cx), y * f32(K.fy) + f32(K.cy)], dtype=float)


def _rs_deproject(K, pixel, depth):
    c = [f32(v) for v in (list(K.coeffs) + [0.0] * 5)[:5]]
    x = (f32(pixel[0]) - f32(K.cx)) / f32(K.fx)
    y = (f32(pixel[1]) - f32(K.cy)) / f32(K.fy)
    if K.model in ("inverse_brown_conrady", "brown_conrady"):
        x0, y0 = x, y
        for _ in range(10):
            r2 = x * x + y * y
            icdist = f32(1) / (f32(1) + ((c[4] * r2 + c[1]) * r2 + c[0]) * r2)
            xq, yq = (x / icdist, y / icdist) if K.model == "inverse_brown_conrady" else (x, y)
            delta_x = f32(2) * c[2] * xq * yq + c[3] * (r2 + f32(2) * xq * xq)
            delta_y = f32(2) * c[3] * xq * yq + c[2] * (r2 + f32(2) * yq * yq)
            x, y = (x0 - delta_x) * icdist, (y0 - delta_y) * icdist
    if K.model == "kannala_brandt4":
        rd = max(f32(math.sqrt(x * x + y * y)), np.finfo(f32).eps)
        theta, t2 = rd, rd * rd
        for _ in range(4):
            f = theta * (f32(1) + t2 * (c[0] + t2 * (c[1] + t2 * (c[2] + t2 * c[3])))) - rd
            if abs(f) < np.finfo(f32).eps:
                break
            df = f32(1) + t2 * (
                f32(3) * c[0] + t2 * (f32(5) * c[1] + t2 * (f32(7) * c[2] + f32(9) * t2 * c[3]))
            )
            theta = theta - f / df
            t2 = theta * theta
        r = f32(math.tan(theta))
        x, y = x * r / rd, y * r / rd
    return np.array([depth * x, depth * y, depth], dtype=float)


def test_d455_inverse_brown_conrady_deprojection_matches_rsutil_at_the_corners():
    K = CameraIntrinsics(**D455)
    for u, v in CORNERS_AND_EDGES:
        theirs = _rs_deproject(K, (u, v), 1.0)
        ours = K.deproject(np.array([u, v], float), 1.0)
        assert np.linalg.norm(ours - theirs) * 1000 < 0.1, (u, v)  # [mm] at 1 m
        # ...and projecting the point back, ours and the SDK's land on the pixel again.
        assert np.linalg.norm(K.project(ours) - [u, v]) < 0.1
        assert np.linalg.norm(_rs_project(K, ours) - [u, v]) < 0.1


def test_the_one_step_inverse_we_had_was_pixels_off_at_the_d455_edge():
    # What the lens model did before: undo the polynomial in one direct step (the formula
    # of librealsense releases before 2021). At the left edge that is ~15 px / ~24 mm at 1 m.
    K = CameraIntrinsics(**D455)
    k1, k2, p1, p2, k3 = K.coeffs
    x, y = (0 - K.cx) / K.fx, (360 - K.cy) / K.fy
    r2 = x * x + y * y
    f = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    old = np.array([x * f + 2 * p1 * x * y + p2 * (r2 + 2 * x * x), 0.0])
    new = K.deproject(np.array([0.0, 360.0]), 1.0)
    assert abs(old[0] - new[0]) * 1000 > 15.0  # [mm] at 1 m
    assert np.linalg.norm(K.project(np.r_[old[0], new[1], 1.0]) - [0, 360]) > 10.0  # [px]


@pytest.mark.parametrize(
    ("model", "coeffs"),
    [
        ("brown_conrady", (0.08, -0.11, 0.001, -0.0005, 0.02)),
        ("inverse_brown_conrady", D455["coeffs"]),
        ("modified_brown_conrady", (0.05, -0.07, 0.001, 0.0008, 0.01)),
        ("ftheta", (0.92, 0.0, 0.0, 0.0, 0.0)),
        ("kannala_brandt4", KB4),
    ],
)
def test_projection_matches_rsutil_for_every_model(model, coeffs):
    K = CameraIntrinsics(**T265, model=model, coeffs=coeffs)
    rng = np.random.default_rng(5)
    z = rng.uniform(0.3, 3.0, 50)
    P = np.c_[rng.uniform(-1.0, 1.0, (50, 2)) * z[:, None], z]
    ours = K.project(P)
    theirs = np.array([_rs_project(K, p) for p in P])
    np.testing.assert_allclose(ours, theirs, atol=2e-3)  # float32 in the SDK
    # Deprojection inverts the SDK's projection for every model.
    np.testing.assert_allclose(K.deproject(theirs, z), P, atol=2e-5 * z.max())


@pytest.mark.parametrize(
    "K",
    [
        CameraIntrinsics(**{**D455, "model": "brown_conrady"}),
        CameraIntrinsics(**D455),
        CameraIntrinsics(**T265, model="kannala_brandt4", coeffs=KB4),
    ],
    ids=["brown_conrady", "inverse_brown_conrady", "kannala_brandt4"],
)
def test_deprojection_matches_rsutil_where_it_inverts_its_projection(K):
    us = np.linspace(0, K.width - 1, 5)
    vs = np.linspace(0, K.height - 1, 3)
    uv = np.array([[u, v] for u in us for v in vs])
    ours = K.deproject(uv, np.ones(len(uv)))
    theirs = np.array([_rs_deproject(K, p, 1.0) for p in uv])
    np.testing.assert_allclose(ours, theirs, atol=1e-4)  # [m] at 1 m


def test_zero_coefficients_are_a_pinhole_except_for_kannala_brandt():
    common = dict(width=64, height=48, fx=50.0, fy=50.0, cx=31.5, cy=23.5)
    for model in ("brown_conrady", "inverse_brown_conrady", "ftheta"):
        assert CameraIntrinsics(**common, model=model, coeffs=(0.0,) * 5).model == "none"
    fisheye = CameraIntrinsics(**common, model="kannala_brandt4", coeffs=(0.0,) * 5)
    assert fisheye.model == "kannala_brandt4"  # still equidistant: r_d = atan(r)
    np.testing.assert_allclose(fisheye.project([1.0, 0.0, 1.0]), [31.5 + 50 * math.pi / 4, 23.5])
    with pytest.raises(ConfigError, match="cannot model"):
        fisheye.opencv_distortion  # noqa: B018 - the property raises


def test_a_nan_pixel_does_not_stop_the_others_converging():
    K = CameraIntrinsics(**D455)
    uv = np.array([[np.nan, np.nan], [0.0, 0.0]])
    P = K.deproject(uv, np.ones(2))
    assert np.isnan(P[0, :2]).all()
    np.testing.assert_allclose(P[1], K.deproject(uv[1], 1.0), atol=1e-12)
    np.testing.assert_allclose(K.project(P[1]), [0.0, 0.0], atol=1e-6)
