"""The headless viewer's scene tree after a tick: robots and parts where the simulation has
them, the cover see-through, hooks drawn, only moved bodies re-sent."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from tests.viz.conftest import box_cell
from tests.viz.helpers import make_hooks
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import make_transform, matrix_to_quat
from unsnap.robots.sim.sim import SimCell
from unsnap.viz import BodyPoses, Viewer, ViewerFrame, style
from unsnap.viz.memory import MemoryScene
from unsnap.viz.object import ObjectLayer, hook_mesh, shapes_from_assembly


def _viewer(cell: SimCell, **kw: object) -> Viewer:
    return Viewer(cell.model, headless=True, **kw)  # type: ignore[arg-type]


def _tick(v: Viewer, cell: SimCell, **kw: object) -> ViewerFrame:
    f = ViewerFrame(t=cell.t, bodies=BodyPoses.capture(cell.data), **kw)  # type: ignore[arg-type]
    v.update(f)
    return f


def test_expected_nodes_after_a_tick(cell: SimCell) -> None:
    v = _viewer(cell, hooks=make_hooks())
    _tick(v, cell, phase="fixation approach")
    s = v.scene
    assert isinstance(s, MemoryScene)
    for name in (
        "/cell/table",
        "/robots/left/link0/link0_col",
        "/robots/right/link7/link7_col",
        "/robots/left/gripper/body_col",
        "/robots/right/finger_left/finger_left_col",
        "/object/housing/housing_geom0",
        "/object/cover/cover_geom0",
        "/object/cover/hooks/top_hook",
        "/operator/hand",
        "/affordances/grasps",
        "/affordances/directions",
    ):
        assert name in s, name
    assert "/cell/floor" not in s  # planes are not drawn
    assert s.children("/robots") == ["/robots/left", "/robots/right"]
    assert v.arms == ("left", "right") and v.parts == ("housing", "cover")


def test_geoms_are_where_the_simulation_has_them(cell: SimCell) -> None:
    v = _viewer(cell)
    for arm in cell.arms.values():
        arm.send_joint_command(arm.read_state().q + 0.3)
    cell.step(300)
    _tick(v, cell)
    m, d = cell.model, cell.data
    for gname, node in (
        ("left/link5_col", "/robots/left/link5/link5_col"),
        ("right/finger_right_col", "/robots/right/finger_right/finger_right_col"),
        ("cover_geom0", "/object/cover/cover_geom0"),
    ):
        g = m.geom(gname).id
        T_want = make_transform(d.geom_xmat[g].reshape(3, 3), d.geom_xpos[g])
        T_got, _ = v.scene.world_pose(node)  # type: ignore[attr-defined]
        np.testing.assert_allclose(T_got, T_want, atol=1e-6)


def test_only_moved_bodies_are_resent() -> None:
    cell = box_cell()
    v = _viewer(cell)
    assert v.robots is not None
    n_bodies = len(v.robots.bodies.ids)
    assert v.robots.update(BodyPoses.capture(cell.data)) == n_bodies  # first: all
    assert v.robots.update(BodyPoses.capture(cell.data)) == 0  # nothing moved
    cell.arms["right"].send_joint_command(
        cell.arms["right"].read_state().q + [0, 0, 0, 0, 0, 0, 0.5]
    )
    cell.step(200)
    sent = v.robots.update(BodyPoses.capture(cell.data))
    assert 0 < sent <= 4  # link7, gripper and its two fingers


def test_cover_is_translucent_and_housing_opaque(cell: SimCell) -> None:
    s = _viewer(cell).scene
    assert s["/object/cover/cover_geom0"].props["opacity"] == style.TRANSLUCENT_OPACITY  # type: ignore[index]
    assert s["/object/housing/housing_geom0"].props["opacity"] is None  # type: ignore[index]
    s2 = _viewer(cell, translucent=()).scene
    # without the override the model's own alpha (0.6) is kept
    assert s2["/object/cover/cover_geom0"].props["opacity"] == pytest.approx(0.6)  # type: ignore[index]


def test_hooks_follow_their_part_and_fade_when_released(cell: SimCell) -> None:
    v = _viewer(cell, hooks=make_hooks())
    _tick(v, cell, hooks_engaged={"top_hook": True})
    s = v.scene
    node = "/object/cover/hooks/top_hook"
    assert s[node].props["color"] == style.HOOK_ENGAGED  # type: ignore[index]
    T_hook, local = s.world_pose(node)  # type: ignore[attr-defined]
    np.testing.assert_allclose(local, np.eye(4))  # vertices are in the part frame
    T_cover = cell.T_world_body("cover")
    np.testing.assert_allclose(T_hook, T_cover, atol=1e-9)
    _tick(v, cell, hooks_engaged={"top_hook": False})
    assert s[node].props["color"] == style.HOOK_RELEASED  # type: ignore[index]


def test_hook_mesh_beam_and_lip() -> None:
    (hk,) = make_hooks()
    v, f = hook_mesh(hk)
    assert v.shape == (16, 3) and f.shape == (24, 3)
    beam, lip = v[:8], v[8:]
    # beam: from the root along +y for L, h thick along z, b wide along x
    np.testing.assert_allclose(beam.min(0), hk.root + [-hk.width / 2, 0, -hk.thickness / 2])
    np.testing.assert_allclose(beam.max(0), hk.root + [hk.width / 2, hk.length, hk.thickness / 2])
    # the lip sits at the tip, on the +deflection side, undercut high
    assert lip[:, 1].max() == pytest.approx(hk.root[1] + hk.length)
    assert lip[:, 2].min() == pytest.approx(hk.root[2] + hk.thickness / 2)
    assert lip[:, 2].max() == pytest.approx(hk.root[2] + hk.thickness / 2 + hk.undercut)


def test_parts_from_an_assembly_are_static_at_their_pose() -> None:
    import trimesh

    def part(mesh: trimesh.Trimesh, T: np.ndarray) -> SimpleNamespace:
        return SimpleNamespace(mesh=mesh, T_world_part=T)

    assembly = SimpleNamespace(
        parts={
            "housing": part(
                trimesh.creation.box((0.8, 0.3, 0.55)), make_transform(p=[0, 0, 0.275])
            ),
            "cover": part(
                trimesh.creation.box((0.8, 0.02, 0.55)), make_transform(p=[0, -0.16, 0.275])
            ),
        }
    )
    s = MemoryScene()
    layer = ObjectLayer(s, shapes_from_assembly(assembly), hooks=make_hooks())
    T, _ = s.world_pose("/object/cover")
    np.testing.assert_allclose(T[:3, 3], [0, -0.16, 0.275])
    assert s["/object/cover/cover"].props["opacity"] == style.TRANSLUCENT_OPACITY
    pos, q = layer.part_pose("cover")  # type: ignore[misc]
    np.testing.assert_allclose(pos, [0, -0.16, 0.275])
    np.testing.assert_allclose(q, matrix_to_quat(np.eye(3)))
    assert layer.update(None, {}) == 0


def test_bad_configuration_names_the_field(cell: SimCell) -> None:
    with pytest.raises(ConfigError, match="arms"):
        Viewer(cell.model, headless=True, arms=("middle",))
    with pytest.raises(ConfigError, match="parts"):
        Viewer(cell.model, headless=True, parts=("lid",))
    with pytest.raises(ConfigError, match="rate_hz"):
        Viewer(cell.model, headless=True, rate_hz=0.0)
