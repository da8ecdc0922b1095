"""Tool load compensation: the weight of a known tool comes out, whatever the orientation."""

import numpy as np
import pytest

from unsnap.geometry.se3 import quat_to_matrix, rotvec_to_matrix
from unsnap.robots.ft import GRAVITY, ToolLoadCompensation


@pytest.mark.parametrize("seed", range(5))
def test_weight_wrench_is_mass_times_gravity_about_the_com(seed):
    rng = np.random.default_rng(seed)
    R = quat_to_matrix(rng.normal(size=4))
    com = rng.normal(size=3) * 0.1
    comp = ToolLoadCompensation(1.3, com)
    w = comp.weight_wrench(R)
    f = R.T @ (1.3 * GRAVITY)
    np.testing.assert_allclose(w[:3], f)
    np.testing.assert_allclose(w[3:], np.cross(com, f), atol=1e-12)


def test_compensated_reading_is_the_external_wrench_in_the_world():
    comp = ToolLoadCompensation(1.0, np.array([0.0, 0.0, 0.08]))
    R = rotvec_to_matrix([0.3, -1.1, 0.4])
    external_world = np.array([2.0, -5.0, 7.0, 0.1, 0.2, -0.3])
    # What the sensor reads: the tool's weight plus the external load, in its own frame.
    reading = comp.weight_wrench(R) + np.concatenate(
        [R.T @ external_world[:3], R.T @ external_world[3:]]
    )
    np.testing.assert_allclose(comp.external_wrench_world(reading, R), external_world, atol=1e-12)
    comp.tare(reading, R)  # now the same reading counts as zero
    np.testing.assert_allclose(comp.external_wrench_world(reading, R), 0.0, atol=1e-12)
