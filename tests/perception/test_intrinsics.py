import math

import cv2
import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.perception.intrinsics import CameraIntrinsics

RNG = np.random.default_rng(3)


def _points(n=200):
    xy = RNG.uniform(-0.45, 0.45, size=(n, 2))
    z = RNG.uniform(0.3, 2.0, size=n)
    return np.c_[xy * z[:, None], z]


@pytest.mark.parametrize(
    ("model", "coeffs"),
    [
        ("none", ()),
        ("brown_conrady", (0.08, -0.11, 0.001, -0.0005)),
        ("brown_conrady", (0.08, -0.11, 0.001, -0.0005, 0.02)),
        (
            "brown_conrady",
            (0.31, -2.4, 0.0004, -0.0002, 1.4, 0.19, -2.2, 1.33),
        ),  # Femto-like rational
        ("inverse_brown_conrady", (0.05, -0.07, 0.001, 0.0008, 0.01)),
        ("modified_brown_conrady", (0.05, -0.07, 0.001, 0.0008, 0.01)),
    ],
)
def test_deproject_inverts_project(model, coeffs):
    K = CameraIntrinsics(
        width=640, height=480, fx=600, fy=598, cx=322, cy=241, model=model, coeffs=coeffs
    )
    P = _points()
    uv = K.project(P)
    back = K.deproject(uv, P[:, 2])
    np.testing.assert_allclose(back, P, atol=1e-7)


@pytest.mark.parametrize(
    "coeffs",
    [(0.08, -0.11, 0.001, -0.0005, 0.02), (0.31, -2.4, 0.0004, -0.0002, 1.4, 0.19, -2.2, 1.33)],
)
def test_brown_conrady_matches_opencv(coeffs):
    K = CameraIntrinsics(
        width=640, height=480, fx=600, fy=598, cx=322, cy=241, model="brown_conrady", coeffs=coeffs
    )
    P = _points()
    ours = K.project(P)
    theirs, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), K.K, K.opencv_distortion)
    np.testing.assert_allclose(ours, theirs.reshape(-1, 2), atol=1e-6)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)
    undist = cv2.undistortPointsIter(
        ours.reshape(-1, 1, 2), K.K, K.opencv_distortion, None, None, crit
    )
    np.testing.assert_allclose(K.normalized_rays(ours), undist.reshape(-1, 2), atol=1e-6)


def test_pinhole_projection_and_behind_camera():
    K = CameraIntrinsics(width=640, height=480, fx=500, fy=500, cx=319.5, cy=239.5)
    np.testing.assert_allclose(K.project([0.0, 0.0, 1.0]), [319.5, 239.5])
    np.testing.assert_allclose(K.project([0.1, -0.2, 1.0]), [369.5, 139.5])
    assert np.isnan(K.project([0.0, 0.0, -1.0])).all()
    assert K.deproject([319.5, 239.5], 2.0).tolist() == [0.0, 0.0, 2.0]


def test_from_fovy_gives_the_field_of_view():
    K = CameraIntrinsics.from_fovy(width=320, height=240, fovy_rad=math.radians(60))
    top = K.normalized_rays(np.array([[K.cx, -0.5]]))[0]
    assert math.degrees(2 * math.atan(abs(top[1]))) == pytest.approx(60.0)
    assert K.fx == K.fy and K.cx == 159.5 and K.cy == 119.5


def test_dict_round_trip_and_scaling():
    K = CameraIntrinsics(
        width=1280,
        height=720,
        fx=900,
        fy=901,
        cx=640.2,
        cy=360.1,
        model="brown_conrady",
        coeffs=(0.1, -0.2, 0.001, 0.002, 0.03),
    )
    assert CameraIntrinsics.from_dict(K.to_dict()) == K
    half = K.scaled(640, 360)
    # The same ray hits the same relative place at half resolution.
    p = np.array([0.1, 0.05, 1.0])
    np.testing.assert_allclose((half.project(p) + 0.5) * 2, K.project(p) + 0.5, atol=1e-9)


def test_all_zero_coefficients_mean_no_distortion():
    K = CameraIntrinsics(
        width=64,
        height=48,
        fx=50,
        fy=50,
        cx=31.5,
        cy=23.5,
        model="inverse_brown_conrady",
        coeffs=(0, 0, 0, 0, 0),
    )
    assert K.model == "none" and K.coeffs == ()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"fx": -1.0}, "fx"),
        ({"width": 0}, "width"),
        ({"cx": float("nan")}, "cx"),
        ({"model": "fisheye"}, "model"),
        ({"model": "brown_conrady", "coeffs": (0.1, 0.2)}, "coeffs"),
    ],
)
def test_invalid_intrinsics_name_the_field(kwargs, field):
    base = {"width": 640, "height": 480, "fx": 600.0, "fy": 600.0, "cx": 320.0, "cy": 240.0}
    base.update(kwargs)
    with pytest.raises(ConfigError) as e:
        CameraIntrinsics(**base)
    assert e.value.field == field


def test_from_dict_errors_name_source_and_field():
    with pytest.raises(ConfigError) as e:
        CameraIntrinsics.from_dict(
            {"width": 640, "height": 480, "fx": 0, "fy": 1, "cx": 1, "cy": 1}, source="cam.yaml"
        )
    assert e.value.source == "cam.yaml" and e.value.field == "intrinsics.fx"
    assert "(0, inf]" in str(e.value)
    with pytest.raises(ConfigError, match="missing fy"):
        CameraIntrinsics.from_dict({"width": 640, "height": 480, "fx": 1, "cx": 1, "cy": 1})
