"""Hooks, candidate sets and arrows built from the assembly and affordance outputs."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from unsnap.geometry.se3 import make_transform
from unsnap.viz.object import hook_mesh
from unsnap.viz.sources import (
    ARROW_MAX_LENGTH,
    ARROW_MIN_LENGTH,
    directions_from_report,
    display_steps,
    hook_from_mate,
)


def _mate() -> SimpleNamespace:
    # s = -y (the cover comes off toward the operator), d = +z, root on the cover
    R = np.column_stack([[0, -1, 0], [0, 0, 1], np.cross([0, -1, 0], [0, 0, 1])])
    return SimpleNamespace(
        name="top_hook_left", hook_part="front_cover", T_part_root=make_transform(R, [-0.25, 0.05, 0.55]),
        length=0.02, thickness=0.002, width=0.012, undercut=0.0015,
    )  # fmt: skip


def test_hook_follows_the_assembly_convention() -> None:
    hk = hook_from_mate(_mate())
    assert hk.part == "front_cover"
    np.testing.assert_allclose(hk.beam_axis, [0, 1, 0])  # the beam runs along -s
    np.testing.assert_allclose(hk.deflection_axis, [0, 0, -1])  # the lip points along -d
    v, _ = hook_mesh(hk)
    tip_y = hk.root[1] + hk.length
    assert v[:, 1].max() == pytest.approx(tip_y)
    assert v[8:, 2].min() == pytest.approx(0.55 - 0.001 - 0.0015)  # lip below the beam


def test_display_steps_keep_directions_and_clip_lengths() -> None:
    steps = display_steps([np.array([0, -0.002, 0.002]), np.array([0, -2.0, 0]), np.zeros(3)])
    assert steps.shape == (2, 3)
    np.testing.assert_allclose(np.linalg.norm(steps, axis=1), [ARROW_MIN_LENGTH, ARROW_MAX_LENGTH])
    np.testing.assert_allclose(steps[0] / ARROW_MIN_LENGTH, [0, -(0.5**0.5), 0.5**0.5])


def _arrow(start: list[float], vector: list[float]) -> SimpleNamespace:
    return SimpleNamespace(start=np.array(start, float), vector=np.array(vector, float))


def test_report_becomes_chained_arrows_in_the_part_frame() -> None:
    a1 = _arrow([0.0, -0.118, 0.552], [0.0, -0.001, 0.002])
    a2 = _arrow([0.0, -0.119, 0.554], [0.0, -0.03, 0.0])
    side = _arrow([0.4, -0.113, 0.15], [0.0, -0.037, 0.0])
    report = SimpleNamespace(
        mates=(
            SimpleNamespace(mate="top", part="front_cover", classification="diagonal",
                            peak_force=12.3, arrows=(a1, a2)),
            SimpleNamespace(mate="side", part="front_cover", classification="horizontal",
                            peak_force=11.1, arrows=(side,)),
        ),
        direction=SimpleNamespace(part="front_cover", classification="horizontal",
                                  peak_force=53.0, arrows=(side,)),
    )  # fmt: skip
    T = make_transform(p=[0.0, -0.15, 0.0])
    dirs = directions_from_report(report, T_world_part=T)
    assert [d.mate for d in dirs] == ["top", "side", "front_cover pull"]
    top = dirs[0]
    assert top.kind == "diagonal" and top.part == "front_cover" and top.steps.shape == (2, 3)
    np.testing.assert_allclose(top.origin, [0.0, 0.032, 0.552])  # world -> part frame
    seg = top.segments()
    np.testing.assert_allclose(seg[1, 0], seg[0, 1])  # the second arrow starts at the first's tip
    np.testing.assert_allclose(seg[1, 1] - seg[1, 0], [0, -ARROW_MIN_LENGTH, 0])
    world = directions_from_report(report, include_part=False)
    assert len(world) == 2 and world[1].part == "world"
    np.testing.assert_allclose(world[1].origin, side.start)


def test_unsnap_view_and_the_session_viewer_draw_the_same_arrows() -> None:
    """One length rule for every view: the session's arrows (which the pull follows, at
    least 20 mm each) and the affordance's (a release travel of 2-3 mm) are drawn alike."""
    from unsnap.affordance.directions import estimate_directions
    from unsnap.assembly import load_builtin
    from unsnap.teleop.affordances import part_affordances
    from unsnap.teleop.view import Arrow
    from unsnap.viz.tick_frames import arrows_view

    asm = load_builtin()
    T = asm.part(asm.target).T_world_part
    R, p = T[:3, :3], T[:3, 3]
    report = estimate_directions(asm)
    static = next(
        d for d in directions_from_report(report, T_world_part=T) if d.mate.endswith(" pull")
    )
    aff = part_affordances(asm, parts=(asm.target,))[asm.target]
    world = tuple(Arrow(R @ a.start + p, R @ a.direction, a.length) for a in aff.arrows)
    assert len(world) == 2 and world[0].length < ARROW_MIN_LENGTH  # followed: 20 mm
    live = arrows_view(world, asm.target, aff.peak_force)
    np.testing.assert_allclose(R @ static.origin + p, live.origin, atol=1e-9)
    np.testing.assert_allclose(static.steps @ R.T, live.steps, atol=1e-9)
    assert np.linalg.norm(live.steps[0]) == pytest.approx(ARROW_MIN_LENGTH)
    assert static.kind == live.kind == "diagonal"
    assert static.peak_force == pytest.approx(live.peak_force)
