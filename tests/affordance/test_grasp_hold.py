"""The quality term that predicts holding: its shape (less likely with more tilt and a
longer roll arm), the roll arm's geometry, and on a generated part it was not fitted on,
the planner's quality ranks grasps that hold in the shake above those that do not."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.affordance.grasp_config import ScoreWeights
from unsnap.affordance.grasp_hold import hold_term, roll_arm
from unsnap.affordance.grasp_primitives import primitive
from unsnap.affordance.grasp_shapes import ellipsoid
from unsnap.affordance.grasps import GraspPlannerConfig, plan_grasps
from unsnap.robots.sim.grasp_physics import hold_fraction


def auc(score, label) -> float:
    s, y = np.asarray(score, float), np.asarray(label, bool)
    diff = s[y][:, None] - s[~y][None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


def test_hold_is_less_likely_with_tilt_and_roll_arm():
    tilt = np.radians([0.0, 5.0, 10.0, 20.0])
    c = np.cos(tilt)
    p = hold_term(c, np.ones(4), np.zeros(4))
    assert p[0] > 0.98 and np.all(np.diff(p) < 0) and p[-1] < 0.5
    roll = np.array([0.0, 0.5, 1.0, 3.0])
    q = hold_term(np.ones(4), np.ones(4), roll)
    assert np.all(np.diff(q) < 0)
    # the less aligned finger decides
    assert hold_term(c[3:], np.ones(1), np.zeros(1)) == hold_term(np.ones(1), c[3:], np.zeros(1))


def test_roll_arm_is_the_sideways_offset_over_the_patch():
    axis = np.array([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    a = np.zeros((2, 3))
    b = np.array([[0.03, 0.002, 0.0], [0.03, 0.0, 0.0]])  # 2 mm sideways / on the axis
    r = roll_arm(a, b, axis, np.array([0.004, 0.004]))
    np.testing.assert_allclose(r, [0.5, 0.0], atol=1e-12)


def test_filter_keeps_flat_grasps_and_thins_curved_ones():
    box = primitive("box:0.04,0.035,0.1")
    strict = GraspPlannerConfig(min_hold_probability=0.8)
    assert plan_grasps(box, config=strict).n_grasps == plan_grasps(box).n_grasps
    part = ellipsoid((0.036, 0.030, 0.024))
    all_pairs = plan_grasps(part).meta["counts"]
    likely = plan_grasps(part, config=strict).meta["counts"]
    assert 0 < likely["distinct_pairs"] < all_pairs["distinct_pairs"]
    assert likely["rejected_unlikely_hold"] > 0 == all_pairs["rejected_unlikely_hold"]


@pytest.mark.slow
def test_quality_predicts_hold_on_a_part_it_was_not_fitted_on(tmp_path):
    # fitted on the 40 x 32 x 26 ellipsoid, the torus and blobs 0-3; this one is new
    part = ellipsoid((0.036, 0.030, 0.024))
    gs = plan_grasps(part, config=GraspPlannerConfig(weights=ScoreWeights(hold=8.0)))
    _, trials = hold_fraction(part, gs, top=20, cache_dir=tmp_path)
    held = [t.held for t in trials]
    assert 0 < sum(held) < len(held)  # a real mix to rank (35 % held when measured)
    assert auc(gs.top(20).quality, held) >= 0.7  # 0.79 when measured
