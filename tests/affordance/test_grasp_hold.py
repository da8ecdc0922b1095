"""The quality term that predicts holding: the squeeze-stability measure behind it (how far
the pads can close when the part turns between them) against the width function of shapes
whose width is known in closed form, the term's shape, and on generated parts it was not
fitted on, the planner's quality ranks grasps that hold in the shake above those that do
not. Grasps on planar facets keep their ranking by construction."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import trimesh

from unsnap.affordance.grasp_config import ScoreWeights
from unsnap.affordance.grasp_hold import hold_term
from unsnap.affordance.grasp_primitives import primitive
from unsnap.affordance.grasp_shapes import blob, ellipsoid
from unsnap.affordance.grasp_stability import width_drop
from unsnap.affordance.grasp_surface import SurfaceCloud
from unsnap.affordance.grasps import GraspPlannerConfig, plan_grasps
from unsnap.models.hande import HANDE
from unsnap.robots.sim.grasp_physics import hold_fraction

PAD = HANDE.finger_half[1]
REACH = 0.004


def auc(score, label) -> float:
    s, y = np.asarray(score, float), np.asarray(label, bool)
    diff = s[y][:, None] - s[~y][None, :]
    return float(((diff > 0).sum() + 0.5 * (diff == 0).sum()) / diff.size)


def drop_along(mesh: trimesh.Trimesh, axis: np.ndarray, angle_deg: float) -> float:
    """width_drop for the pads on the two ends of `axis` through the origin (a centrally
    symmetric part), contacts on the surface."""
    cloud = SurfaceCloud(mesh)
    d = np.asarray(axis, float) / np.linalg.norm(axis)
    hits, _, _ = mesh.ray.intersects_location([np.zeros(3), np.zeros(3)], [-d, d])
    p1 = hits[np.argmin(hits @ d)]
    p2 = hits[np.argmax(hits @ d)]
    out = width_drop(
        cloud, p1[None], p2[None], axis=d[None], radius=PAD, reach=REACH, angles_deg=(angle_deg,)
    )
    return float(out[0, 0])


@pytest.mark.parametrize("angle", [5.0, 10.0])
def test_width_drop_follows_the_ellipsoids_width_function(angle):
    # semi-axes a > b > c: the width across unit d is 2 sqrt(d^T diag(a, b, c)^2 d); turned
    # by t from an axis it falls fastest toward the shortest other axis
    a, b, c = 0.020, 0.016, 0.013
    mesh = ellipsoid((2 * a, 2 * b, 2 * c), subdivisions=6)
    t = math.radians(angle)

    def turned(s, other):
        return 2 * math.sqrt((s * math.cos(t)) ** 2 + (other * math.sin(t)) ** 2)

    long_axis = drop_along(mesh, np.array([1.0, 0, 0]), angle)
    middle = drop_along(mesh, np.array([0, 1.0, 0]), angle)
    short = drop_along(mesh, np.array([0, 0, 1.0]), angle)
    # the long axis is a maximum of the width, the middle a saddle: the part can turn and the
    # pads close; the short axis is the minimum: every turn opens them
    assert long_axis == pytest.approx(2 * a - turned(a, c), rel=0.2, abs=3e-5)
    assert middle == pytest.approx(2 * b - turned(b, c), rel=0.2, abs=3e-5)
    assert short == pytest.approx(2 * c - turned(c, b), rel=0.2, abs=3e-5)
    assert long_axis > middle > 0 > short


def test_width_drop_is_nil_on_a_sphere_and_negative_on_a_flat_face():
    sphere = trimesh.creation.icosphere(subdivisions=6, radius=0.02)
    assert abs(drop_along(sphere, np.array([0.3, -0.5, 0.8]), 10.0)) < 3e-5  # neutral
    box = trimesh.creation.box((0.04, 0.04, 0.04))
    # a turn of 10 deg lifts the pad onto its footprint's rim: the pads open by about
    # 2 * 11 mm * sin 10 deg - 40 mm * (1 - cos 10 deg) = 3.2 mm
    assert drop_along(box, np.array([0, 0, 1.0]), 10.0) < -0.002


def test_hold_is_less_likely_the_more_the_pads_can_close():
    drop = np.array([-0.003, 0.0, 0.0005, 0.001, 0.002])
    p = hold_term(drop)
    assert np.all(np.diff(p) < 0)
    assert p[0] > 0.99 and p[-1] < 0.1


def test_filter_keeps_flat_grasps_and_thins_curved_ones():
    box = primitive("box:0.04,0.035,0.1")
    strict = GraspPlannerConfig(min_hold_probability=0.6)
    assert plan_grasps(box, config=strict).n_grasps == plan_grasps(box).n_grasps
    part = ellipsoid((0.036, 0.030, 0.024))
    all_pairs = plan_grasps(part).meta["counts"]
    likely = plan_grasps(part, config=strict).meta["counts"]
    assert 0 < likely["distinct_pairs"] < all_pairs["distinct_pairs"]
    assert likely["rejected_unlikely_hold"] > 0 == all_pairs["rejected_unlikely_hold"]


def test_curved_weight_leaves_grasps_on_planar_facets_alone():
    # the built-in cover's grasps all lie on planar facets: the weight of the hold term on
    # curved surfaces does not move them (the session was verified on this ranking)
    from unsnap.affordance.grasp_assembly import part_and_obstacles
    from unsnap.assembly import load_builtin

    asm = load_builtin()
    mesh, obstacles, T = part_and_obstacles(asm, asm.target)
    kw = dict(obstacles=obstacles, R_world_part=T[:3, :3])
    default = plan_grasps(mesh, **kw)
    off = plan_grasps(mesh, config=GraspPlannerConfig(weights=ScoreWeights(curved_hold=0.0)), **kw)
    assert default.n_grasps > 0
    np.testing.assert_array_equal(default.T_part_gripper, off.T_part_gripper)
    np.testing.assert_array_equal(default.quality, off.quality)
    # on a curved part it does: the best grasp is the one least able to turn
    part = ellipsoid()
    cfg = GraspPlannerConfig()
    by_hold = plan_grasps(part, config=cfg)
    unweighted = plan_grasps(
        part, config=dataclasses.replace(cfg, weights=ScoreWeights(curved_hold=0.0))
    )
    assert not np.array_equal(by_hold.top(5).contacts, unweighted.top(5).contacts)
    # the ellipsoid's narrowest axis (26 mm) is the only one that holds
    assert np.all(by_hold.top(3).width < 0.028)


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, make",
    [("ellipsoid 38x34x28", lambda: ellipsoid((0.038, 0.034, 0.028))), ("blob 7", lambda: blob(7))],
)
def test_quality_predicts_hold_on_parts_it_was_not_fitted_on(tmp_path, name, make):
    part = make()
    gs = plan_grasps(part)
    _, trials = hold_fraction(part, gs, top=20, cache_dir=tmp_path)
    held = [t.held for t in trials]
    assert 0 < sum(held) < len(held), held  # a real mix to rank
    assert auc(gs.top(20).quality, held) >= 0.8
