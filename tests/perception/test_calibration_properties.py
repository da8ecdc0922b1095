"""Property tests of the calibration input: any file bytes, any broken calibration document
and any correspondence arrays give a usable `CameraCalibration` (a finite rigid
`T_world_cam`) or unsnap's own error naming what is wrong, never another exception."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from tests.fuzz import ANY_VALUE, PROPERTY_SETTINGS, broken
from unsnap.errors import ConfigError, UnsnapError
from unsnap.geometry.se3 import make_transform, rotvec_to_matrix
from unsnap.perception.calibration import (
    CalibrationError,
    CameraCalibration,
    calibrate_from_correspondences,
    load_calibration,
    save_calibration,
)

T_WORLD_CAM = make_transform(rotvec_to_matrix([2.2, -0.4, 0.3]), [0.9, -0.3, 1.1])


def _assert_rigid(c: CameraCalibration) -> None:
    T = c.T_world_cam
    assert T.shape == (4, 4) and np.isfinite(T).all()
    R = T[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-6)
    assert np.linalg.det(R) > 0
    np.testing.assert_array_equal(T[3], [0.0, 0.0, 0.0, 1.0])


def _valid_doc(tmp: Path) -> dict:
    path = tmp / "valid.yaml"
    save_calibration(path, CameraCalibration(T_world_cam=T_WORLD_CAM, camera="cam"))
    return yaml.safe_load(path.read_text())


def _load(path: Path) -> None:
    try:
        calib = load_calibration(path)
    except UnsnapError as e:
        assert str(path) in str(e), e  # the message names the file
        return
    _assert_rigid(calib)


@PROPERTY_SETTINGS
@given(data=st.binary(max_size=300))
def test_any_bytes_give_a_calibration_or_a_config_error(tmp_path_factory, data):
    path = tmp_path_factory.mktemp("calib") / "camera.yaml"
    path.write_bytes(data)
    _load(path)


@PROPERTY_SETTINGS
@given(data=st.data())
def test_a_broken_calibration_document_gives_a_calibration_or_a_config_error(
    tmp_path_factory, data
):
    tmp = tmp_path_factory.mktemp("calib")
    doc = data.draw(broken(_valid_doc(tmp)))
    path = tmp / "camera.yaml"
    # YAML writes NaN, infinities and integers of any size, as a user's editor might.
    path.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8")
    _load(path)


def test_a_file_that_is_not_utf8_names_the_file(tmp_path):
    path = tmp_path / "camera.yaml"
    path.write_bytes(b"format: unsnap-camera-calibration\ncamera: \xff\xfe\n")
    try:
        load_calibration(path)
    except ConfigError as e:
        assert str(path) in str(e) and "UTF-8" in str(e)
    else:
        raise AssertionError("a file that is not UTF-8 was read")


_POINTS = st.one_of(
    hnp.arrays(
        np.float64,
        st.tuples(st.integers(0, 7), st.sampled_from([2, 3, 4])),
        elements=st.floats(allow_nan=True, allow_infinity=True, width=64),
    ),
    hnp.arrays(
        np.float64,
        st.tuples(st.integers(3, 7), st.just(3)),
        elements=st.floats(-10.0, 10.0),
    ),
    hnp.arrays(  # numbers a float holds but a least-squares fit cannot square
        np.float64, st.just((4, 3)), elements=st.sampled_from([1e300, -1e300, 1e-300, 2.0])
    ),
    ANY_VALUE,
)


@PROPERTY_SETTINGS
@given(
    world=_POINTS,
    cam=_POINTS,
    max_rms=st.one_of(st.none(), st.floats(0.0, 1.0)),
    labels=st.one_of(st.none(), st.lists(st.text(max_size=4), max_size=8)),
)
def test_any_correspondences_give_a_calibration_or_a_calibration_error(world, cam, max_rms, labels):
    try:
        calib = calibrate_from_correspondences(world, cam, max_rms_m=max_rms, labels=labels)
    except CalibrationError:
        return
    _assert_rigid(calib)
    assert calib.residual_rms_m is not None and np.isfinite(calib.residual_rms_m)
    if max_rms is not None:
        assert calib.residual_rms_m <= max_rms
