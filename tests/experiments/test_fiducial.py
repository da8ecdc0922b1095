"""The fiducial measurement: an ArUco marker on the housing rendered by the simulated
camera, its pose estimated with OpenCV, against the ground truth.

Stated accuracy (1280 x 960 px, 120 mm marker, 0.9 m away): position within 3 mm, angle
within 0.3 deg, the deviation ||dp|| + angle within 4e-3 (mm + mrad: 4 mm-equivalent)."""

import math

import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.experiments.fiducial import FiducialConfig, FiducialRig, marker_texture
from unsnap.experiments.metrics import deviation_series
from unsnap.geometry.se3 import (
    matrix_to_quat,
    quat_angle,
    quat_from_axis_angle,
    quat_mul,
    quat_to_matrix,
)
from unsnap.robots.sim.cell import CellConfig
from unsnap.robots.sim.sim import SimCell

POS_TOL = 0.003  # [m]
ANGLE_TOL = math.radians(0.3)
DEVIATION_TOL = 0.004  # [m + rad]


@pytest.fixture(scope="module")
def rig():
    cell = SimCell(CellConfig())
    with FiducialRig(cell) as r:
        yield r


def _housing_qpos(cell):
    m = cell.model
    adr = m.jnt_qposadr[m.body("housing").jntadr[0]]
    return slice(adr, adr + 7)


def test_marker_pose_matches_the_truth_on_moved_housings(rig):
    cell = rig.cell
    sl = _housing_qpos(cell)
    home = cell.data.qpos[sl].copy()
    rng = np.random.default_rng(1)
    try:
        for k in range(6):
            q = home.copy()
            if k:
                q[:3] += rng.normal(0.0, 0.02, 3)
                q[3:] = quat_mul(
                    quat_from_axis_angle(rng.normal(size=3), rng.normal(0, 0.06)), home[3:]
                )
            cell.data.qpos[sl] = q
            o = rig.observe(0.0)
            assert o.detected, k
            est, tru = o.T_world_marker_est, o.T_world_marker_true
            assert np.linalg.norm(est[:3, 3] - tru[:3, 3]) < POS_TOL
            # The estimated axes are the true ones (not a mirrored or turned code).
            assert quat_angle(matrix_to_quat(est[:3, :3]), matrix_to_quat(tru[:3, :3])) < ANGLE_TOL
            assert o.rms_px < rig.config.max_reprojection_px
    finally:
        cell.data.qpos[sl] = home


def test_marker_deviation_of_a_known_displacement(rig):
    cell = rig.cell
    sl = _housing_qpos(cell)
    home = cell.data.qpos[sl].copy()
    try:
        o0 = rig.observe(0.0)
        q = home.copy()
        q[:3] += [0.02, -0.01, 0.0]
        q[3:] = quat_mul(quat_from_axis_angle([0, 0, 1], math.radians(3.0)), home[3:])
        cell.data.qpos[sl] = q
        o1 = rig.observe(1.0)
    finally:
        cell.data.qpos[sl] = home
    e0, e1 = o0.T_world_marker_est, o1.T_world_marker_est
    measured = deviation_series(
        e0[:3, 3], matrix_to_quat(e0[:3, :3]), e1[:3, 3], matrix_to_quat(e1[:3, :3])
    )[0]
    t0, t1 = o0.T_world_marker_true, o1.T_world_marker_true
    truth = deviation_series(
        t0[:3, 3], matrix_to_quat(t0[:3, :3]), t1[:3, 3], matrix_to_quat(t1[:3, :3])
    )[0]
    # The truth itself: the marker sits off the body origin, so its displacement includes
    # the rotation's lever arm about the body origin.
    Rz = quat_to_matrix(quat_from_axis_angle([0, 0, 1], math.radians(3.0)))
    lever = t0[:3, 3] - home[:3]
    expected = np.linalg.norm([0.02, -0.01, 0.0] + (Rz - np.eye(3)) @ lever) + math.radians(3.0)
    assert truth == pytest.approx(expected, abs=1e-9)
    assert abs(measured - truth) < DEVIATION_TOL


def test_a_marker_out_of_view_is_not_detected(rig):
    cell = rig.cell
    sl = _housing_qpos(cell)
    home = cell.data.qpos[sl].copy()
    try:
        cell.data.qpos[sl.start : sl.start + 3] = [5.0, 5.0, 0.3]
        o = rig.observe(0.0)
    finally:
        cell.data.qpos[sl] = home
    assert not o.detected and o.T_world_marker_est is None


def test_texture_has_a_quiet_zone():
    img, ratio = marker_texture("DICT_4X4_50", 0, px_per_cell=8)
    assert img.shape == (64, 64, 3) and ratio == pytest.approx(8 / 6)
    assert (img[:8] == 255).all() and (img[8:16, 8:56] == 0).all()


def test_config_errors_name_the_field():
    with pytest.raises(ConfigError, match="dictionary"):
        FiducialConfig(dictionary="DICT_NOPE")
    with pytest.raises(ConfigError, match="marker_id"):
        FiducialConfig(marker_id=50)
    with pytest.raises(ConfigError, match="period"):
        FiducialConfig(period=0.0)
