"""Hand-to-grasp selection: the orientation distance mapping, q vs -q, the finger-order
symmetry, threshold edges, ranking and hysteresis."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from unsnap.affordance.grasp_poses import FLIP_Z
from unsnap.affordance.selection import (
    GraspSelector,
    SelectionConfig,
    candidate_distances,
    matrices_to_quats,
    orientation_distances,
    select_grasp,
)
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import make_transform, matrix_to_quat, quat_from_axis_angle, quat_to_matrix

TCP = 0.147


def pose(p=(0.0, 0.0, 0.0), axis=(0.0, 0.0, 1.0), angle=0.0) -> np.ndarray:
    return make_transform(quat_to_matrix(quat_from_axis_angle(axis, angle)), p)


@pytest.mark.parametrize(
    ("deg", "expected"), [(0.0, 0.0), (45.0, 0.25), (90.0, 0.5), (135.0, 0.75), (180.0, 1.0)]
)
def test_orientation_distance_is_linear_in_angle(deg, expected):
    q0 = quat_from_axis_angle([0.3, -0.5, 0.8], 0.4)
    q = quat_from_axis_angle([1.0, 2.0, -1.0], math.radians(deg))
    from unsnap.geometry.se3 import quat_mul

    d = orientation_distances(q0, [quat_mul(q0, q)])
    np.testing.assert_allclose(d, expected, atol=1e-9)


def test_q_and_minus_q_are_the_same_orientation():
    q = quat_from_axis_angle([0.2, 0.9, -0.1], 2.5)
    np.testing.assert_allclose(orientation_distances(q, [-q, q]), 0.0, atol=1e-7)
    np.testing.assert_allclose(orientation_distances(-q, [q]), 0.0, atol=1e-7)


def test_vectorised_quaternions_match_the_scalar_helper():
    R = Rotation.random(500, random_state=0).as_matrix()
    R[:4] = [np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1]), np.eye(3)]
    q = matrices_to_quats(R)
    ref = np.array([matrix_to_quat(r) for r in R])
    np.testing.assert_allclose(np.abs((q * ref).sum(axis=1)), 1.0, atol=1e-12)


def test_finger_swap_counts_as_the_same_grasp():
    cand = pose((0.1, 0.2, 0.3), (1, 1, 0), 0.7)
    cmd = cand @ FLIP_Z  # the hand holds the gripper turned 180 deg about the approach
    dpos, dori, flipped = candidate_distances(cmd, cand[None], tcp_offset=TCP)
    np.testing.assert_allclose([dpos[0], dori[0]], 0.0, atol=1e-7)
    assert flipped[0]
    sel = select_grasp(cmd, cand[None], tcp_offset=TCP)
    assert sel is not None and sel.flipped
    np.testing.assert_allclose(sel.T_world_gripper, cmd, atol=1e-12)


@pytest.mark.parametrize(("offset", "in_reach"), [(0.0599, True), (0.06, False), (0.0601, False)])
def test_position_threshold_edges(offset, in_reach):
    cfg = SelectionConfig(max_position_distance=0.06, max_orientation_distance=0.2)
    cand = pose((0.5, 0.0, 0.2))
    cmd = pose((0.5 + offset, 0.0, 0.2))
    assert (select_grasp(cmd, cand[None], config=cfg, tcp_offset=TCP) is not None) is in_reach


@pytest.mark.parametrize(("deg", "in_reach"), [(35.9, True), (36.0, False), (36.1, False)])
def test_orientation_threshold_edges(deg, in_reach):
    cfg = SelectionConfig(max_position_distance=0.06, max_orientation_distance=0.2)  # 36 deg
    cand = pose((0.5, 0.0, 0.2))
    # turn about the TCP so that the grasp centres stay together
    R = quat_to_matrix(quat_from_axis_angle([1.0, 0.0, 0.0], math.radians(deg)))
    cmd = cand.copy()
    cmd[:3, :3] = R
    cmd[:3, 3] = cand[:3, 3] + TCP * cand[:3, 2] - TCP * R[:, 2]
    d = candidate_distances(cmd, cand[None], tcp_offset=TCP)
    np.testing.assert_allclose(d[0], 0.0, atol=1e-12)
    np.testing.assert_allclose(d[1], deg / 180.0, atol=1e-9)
    assert (select_grasp(cmd, cand[None], config=cfg, tcp_offset=TCP) is not None) is in_reach


def test_tcp_or_flange_comparison():
    cand = pose((0.0, 0.0, 0.0))
    R = quat_to_matrix(quat_from_axis_angle([0.0, 1.0, 0.0], math.radians(20)))
    cmd = make_transform(R, TCP * np.array([0, 0, 1.0]) - TCP * R[:, 2])  # same TCP
    at_tcp = candidate_distances(cmd, cand[None], tcp_offset=TCP, compare_at_tcp=True)[0][0]
    at_flange = candidate_distances(cmd, cand[None], tcp_offset=TCP, compare_at_tcp=False)[0][0]
    assert at_tcp < 1e-12 and at_flange == pytest.approx(2 * TCP * math.sin(math.radians(10)))


def test_best_of_several_and_quality_weight():
    cands = np.stack([pose((0.03, 0, 0)), pose((0.01, 0, 0)), pose((0.5, 0, 0))])
    cmd = pose((0.0, 0, 0))
    sel = select_grasp(cmd, cands, tcp_offset=TCP)
    assert sel is not None and sel.index == 1
    cfg = SelectionConfig(quality_weight=2.0)
    sel = select_grasp(cmd, cands, config=cfg, tcp_offset=TCP, quality=[1.0, 0.0, 1.0])
    assert sel is not None and sel.index == 0
    with pytest.raises(ConfigError, match="quality"):
        select_grasp(cmd, cands, config=cfg, tcp_offset=TCP, quality=[1.0])
    assert select_grasp(cmd, np.zeros((0, 4, 4)), tcp_offset=TCP) is None
    assert select_grasp(pose((1.0, 1, 1)), cands, tcp_offset=TCP) is None


def test_selector_keeps_its_choice_unless_another_is_clearly_better():
    cands = np.stack([pose((0.0, 0, 0)), pose((0.02, 0, 0))])
    sel = GraspSelector(cands, tcp_offset=TCP, config=SelectionConfig(switch_margin=0.2))
    assert sel.update(pose((0.004, 0, 0))).index == 0
    assert sel.update(pose((0.011, 0, 0))).index == 0  # nearer to 1, but not by the margin
    assert sel.update(pose((0.02, 0, 0))).index == 1
    assert sel.update(pose((1.0, 0, 0))) is None
    sel.reset()
    assert sel.current is None


def test_selection_config_validation():
    with pytest.raises(ConfigError, match="max_orientation_distance"):
        SelectionConfig(max_orientation_distance=1.5)
    with pytest.raises(ConfigError, match="max_position_distance"):
        SelectionConfig(max_position_distance=0.0)
    with pytest.raises(ConfigError, match=r"sel\.yaml: nonsense: unknown field"):
        SelectionConfig.from_mapping({"nonsense": 1}, source="sel.yaml")
    with pytest.raises(ConfigError, match=r"sel\.yaml: switch_margin"):
        SelectionConfig.from_mapping({"switch_margin": -1}, source="sel.yaml")


def test_selector_over_a_planned_grasp_set():
    from unsnap.affordance.grasp_primitives import primitive
    from unsnap.affordance.grasps import plan_grasps

    gs = plan_grasps(primitive("box:0.04,0.035,0.1"))
    T_world_part = make_transform(p=(0.5, 0.1, 0.05))
    sel = GraspSelector.from_grasps(gs, T_world_part, tcp_offset=TCP)
    target = T_world_part @ gs.T_part_gripper[6]
    tiny = make_transform(quat_to_matrix(quat_from_axis_angle([0, 1, 0], 0.002)), (2e-4, -1e-4, 0))
    got = sel.update(target @ tiny @ FLIP_Z)  # the hand turned over: still this grasp
    assert got is not None
    assert gs.grasp_id[got.index] == gs.grasp_id[6]
    np.testing.assert_allclose(got.T_world_gripper @ FLIP_Z, target, atol=1e-9)
    # farther off, the choice is the nearest candidate by the ranking cost
    sel.reset()
    off = target @ make_transform(
        quat_to_matrix(quat_from_axis_angle([0, 1, 0], 0.1)), (0.01, 0, 0)
    )
    got = sel.update(off)
    dpos, dori, _ = candidate_distances(off, sel.candidates, tcp_offset=TCP)
    cost = dpos / sel.config.max_position_distance + dori / sel.config.max_orientation_distance
    assert got is not None and got.cost == pytest.approx(cost.min())
