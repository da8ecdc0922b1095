"""Grasp ghosts and disassembly arrows match the affordance output they are drawn from."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.viz.helpers import make_candidates, make_directions
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import quat_to_matrix
from unsnap.models.hande import HANDE
from unsnap.robots.sim.sim import SimCell
from unsnap.viz import BodyPoses, DirectionView, GraspCandidates, Viewer, ViewerFrame, style
from unsnap.viz.affordances import ghost_boxes
from unsnap.viz.memory import MemoryScene

G = "/affordances/grasps/cover"
D = "/affordances/directions/cover"


def _draw(cell: SimCell, **kw: object) -> tuple[Viewer, MemoryScene]:
    v = Viewer(cell.model, headless=True, max_candidates_shown=4)
    v.update(ViewerFrame(bodies=BodyPoses.capture(cell.data), **kw))  # type: ignore[arg-type]
    assert isinstance(v.scene, MemoryScene)
    return v, v.scene


def test_ghost_boxes_are_the_hande_collision_boxes() -> None:
    c = make_candidates(3)
    pos, quat, scale = ghost_boxes(c.T_part_gripper, c.opening)
    assert pos.shape == (12, 3) and quat.shape == (12, 4) and scale.shape == (12, 3)
    for i in range(3):
        for k, (T_g_box, half) in enumerate(HANDE.collision_boxes(c.opening[i])):
            T = c.T_part_gripper[i] @ T_g_box
            np.testing.assert_allclose(pos[4 * i + k], T[:3, 3], atol=1e-12)
            np.testing.assert_allclose(quat_to_matrix(quat[4 * i + k]), T[:3, :3], atol=1e-9)
            np.testing.assert_allclose(scale[4 * i + k], 2 * half)
    # the two fingers are the jaw opening apart (inner faces)
    fingers = pos[2:4]
    gap = np.linalg.norm(fingers[1] - fingers[0]) - 2 * HANDE.finger_half[0]
    assert gap == pytest.approx(c.opening[0])


def test_ghosts_match_the_candidates_best_first(cell: SimCell) -> None:
    c = make_candidates(6)
    _, s = _draw(cell, grasps=(c,))
    ghosts = s[f"{G}/ghosts"]
    assert ghosts.kind == "batched_mesh"
    pos = ghosts.props["batched_positions"]
    assert pos.shape == (4 * 4, 3)  # max_candidates_shown = 4 of 6
    want, _, _ = ghost_boxes(c.T_part_gripper[:4], c.opening[:4])
    np.testing.assert_allclose(pos, want)
    colors = ghosts.props["batched_colors"]
    assert tuple(colors[0]) == style.GHOST  # quality 1.0
    assert ghosts.props["opacity"] == style.GHOST_OPACITY
    assert f"{G}/in_reach" not in s and f"{G}/chosen" not in s


def test_group_follows_the_part(cell: SimCell) -> None:
    c = make_candidates(2)
    _, s = _draw(cell, grasps=(c,), directions=make_directions())
    T_cover = cell.T_world_body("cover")
    for g in (G, D):
        T, _ = s.world_pose(g)
        np.testing.assert_allclose(T, T_cover, atol=1e-9)
    # a ghost box in the world is T_world_cover @ T_part_gripper @ T_gripper_box
    T_box = T_cover @ c.T_part_gripper[0] @ HANDE.collision_boxes(c.opening[0])[1][0]
    got = T_cover[:3, :3] @ s[f"{G}/ghosts"].props["batched_positions"][1] + T_cover[:3, 3]
    np.testing.assert_allclose(got, T_box[:3, 3], atol=1e-9)


def test_in_reach_highlighted_and_chosen_marked(cell: SimCell) -> None:
    c = make_candidates(6)
    v, s = _draw(cell, grasps=(dataclasses.replace(c, in_reach=5),))
    hl = s[f"{G}/in_reach"]
    want, _, _ = ghost_boxes(c.T_part_gripper[5:6], c.opening[5:6])
    np.testing.assert_allclose(hl.props["batched_positions"], want)  # shown though not top-4
    assert tuple(hl.props["batched_colors"][0]) == style.IN_REACH
    np.testing.assert_allclose(s[f"{G}/contacts"].props["points"], c.contacts[5])  # type: ignore[index]
    ghosts_before = s[f"{G}/ghosts"]

    v.update(ViewerFrame(grasps=(dataclasses.replace(c, chosen=2),)))
    assert f"{G}/in_reach" not in s
    assert tuple(s[f"{G}/chosen"].props["batched_colors"][0]) == style.CHOSEN
    T_tcp, _ = s.world_pose(f"{G}/chosen/tcp")
    T_want = cell.T_world_body("cover") @ c.T_part_gripper[2] @ HANDE.T_flange_tcp()
    np.testing.assert_allclose(T_tcp, T_want, atol=1e-9)
    np.testing.assert_allclose(s[f"{G}/contacts"].props["points"], c.contacts[2])  # type: ignore[index]
    assert s[f"{G}/ghosts"] is ghosts_before  # same arrays: the ghosts were not re-sent


def test_new_candidate_arrays_rebuild_and_gone_sets_are_removed(cell: SimCell) -> None:
    v, s = _draw(cell, grasps=(make_candidates(2),))
    before = s[f"{G}/ghosts"]
    v.update(ViewerFrame(grasps=(make_candidates(3, seed=1),)))
    assert s[f"{G}/ghosts"] is not before
    assert s[f"{G}/ghosts"].props["batched_positions"].shape == (12, 3)
    v.update(ViewerFrame(grasps=(make_candidates(2, part="housing"),)))
    assert G not in s and "/affordances/grasps/housing/ghosts" in s


def test_per_arm_sets_on_one_part_are_separate(cell: SimCell) -> None:
    a = dataclasses.replace(make_candidates(2), arm="left")
    b = dataclasses.replace(make_candidates(2, seed=3), arm="right")
    _, s = _draw(cell, grasps=(a, b))
    assert "/affordances/grasps/cover_left/ghosts" in s
    assert "/affordances/grasps/cover_right/ghosts" in s


def test_arrows_one_for_horizontal_two_chained_for_diagonal(cell: SimCell) -> None:
    dirs = make_directions()
    _, s = _draw(cell, directions=dirs)
    arrows = s[f"{D}/arrows"]
    pts = arrows.props["points"]
    assert pts.shape == (3, 2, 3)  # 1 + 2
    h, d = dirs
    np.testing.assert_allclose(pts[0], [h.origin, h.origin + h.steps[0]])
    np.testing.assert_allclose(pts[1, 0], d.origin)
    np.testing.assert_allclose(pts[2, 0], pts[1, 1])  # second starts at the first's tip
    np.testing.assert_allclose(pts[2, 1], d.origin + d.steps.sum(0))
    colors = [tuple(c) for c in arrows.props["colors"]]
    assert colors == [style.HORIZONTAL, style.DIAGONAL, style.DIAGONAL]
    label = s[f"{D}/top_hook"]
    assert label.props["text"] == "22 N"
    np.testing.assert_allclose(label.position, pts[2, 1])


def test_directions_in_an_unknown_frame_are_drawn_in_the_world(cell: SimCell) -> None:
    d = DirectionView(
        mate="m", part="world", origin=[0, 0, 1], steps=[[0.1, 0, 0]], kind="horizontal"
    )
    _, s = _draw(cell, directions=(d,))
    T, _ = s.world_pose("/affordances/directions/world")
    np.testing.assert_allclose(T, np.eye(4))
    assert s["/affordances/directions/world/m"].props["text"] == "?"


def test_affordance_values_are_checked() -> None:
    with pytest.raises(ConfigError, match="diagonal direction has 2"):
        DirectionView(mate="m", part="p", origin=[0, 0, 0], steps=[[1, 0, 0]], kind="diagonal")
    with pytest.raises(ConfigError, match="kind"):
        DirectionView(mate="m", part="p", origin=[0, 0, 0], steps=[[1, 0, 0]], kind="up")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="in_reach"):
        GraspCandidates("p", np.tile(np.eye(4), (2, 1, 1)), [0.01, 0.01], [1, 1], in_reach=2)
    with pytest.raises(ConfigError, match="opening"):
        GraspCandidates("p", np.tile(np.eye(4), (2, 1, 1)), [0.01], [1, 1])


def test_from_grasp_set_reads_the_planner_output() -> None:
    from unsnap.affordance.grasp_set import GraspSet

    c = make_candidates(4)
    gs = GraspSet(
        T_part_gripper=c.T_part_gripper,
        width=c.opening - 0.005,
        opening=c.opening,
        contacts=c.contacts,  # type: ignore[arg-type]
        normals=np.zeros((4, 2, 3)),
        quality=c.quality,
        grasp_id=np.arange(4),
        finger_order=np.zeros(4, dtype=np.int64),
        depth_offset=np.zeros(4),
        part="cover",
    )
    got = GraspCandidates.from_grasp_set(gs, arm="right")
    assert got.part == "cover" and got.arm == "right" and len(got) == 4
    np.testing.assert_allclose(got.T_part_gripper, c.T_part_gripper)
    np.testing.assert_allclose(got.opening, c.opening)
