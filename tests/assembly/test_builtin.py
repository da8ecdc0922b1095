"""The built-in condenser unit: it loads and validates, its geometry is the one described
(housing size, cover on the -y face, a real fan opening, real hooks where the mates are)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from unsnap.assembly import builtin_path, export_assembly, load_assembly, load_builtin
from unsnap.assembly.hook_geometry import lip_profile


@pytest.fixture(scope="module")
def asm():
    return load_builtin()


def test_builtin_file_ships_and_loads(asm) -> None:
    assert builtin_path().is_file()
    assert asm.name == "condenser_unit" and asm.target == "front_cover"
    assert set(asm.parts) == {"housing", "front_cover"}
    assert all(p.mesh.is_watertight for p in asm.parts.values())
    assert 10.0 <= sum(p.mass for p in asm.parts.values()) <= 25.0


def test_at_least_six_snap_fits_of_two_kinds(asm) -> None:
    kinds = [m.kind for m in asm.mates]
    assert len(asm.mates) >= 6
    assert kinds.count("side_tab") >= 2 and kinds.count("top_hook") >= 2
    for m in asm.mates:
        assert (m.hook_part, m.catch_part) == ("front_cover", "housing")
        T = asm.T_world_root(m)
        np.testing.assert_allclose(
            T[:3, 0], [0, -1, 0], atol=1e-12
        )  # the cover comes off toward -y
        if m.kind == "side_tab":
            assert abs(T[0, 1]) == pytest.approx(1.0)  # side tabs deflect sideways (x)
        else:
            np.testing.assert_allclose(T[:3, 1], [0, 0, 1], atol=1e-12)  # top hooks lift (z)


def test_housing_and_cover_dimensions(asm) -> None:
    lo, hi = asm.part("housing").mesh_world().bounds
    # 0.8 m wide plus a 40 mm carrying tab on each side
    np.testing.assert_allclose(hi - lo, [0.88, 0.3, 0.55], atol=1e-9)
    np.testing.assert_allclose(lo, [-0.44, -0.15, 0.0], atol=1e-9)  # on the table, centred
    clo, chi = asm.part("front_cover").mesh_world().bounds
    assert chi[1] < 0.0 and clo[1] < -0.15  # on the front (-y) face
    assert clo[2] >= 0.0 and chi[2] > 0.55  # wraps over the roof


def test_cover_has_a_real_fan_opening(asm) -> None:
    cover = asm.part("front_cover").mesh_world()
    y_mid = -0.15 - 0.0005 - 0.0015  # mid-plane of the front plate
    # inside the opening (between grille bars) there is no material; outside it there is
    inside = cover.contains([[-0.1 + 0.05, y_mid, 0.29 + 0.05], [-0.1 - 0.12, y_mid, 0.29 - 0.05]])
    plate = cover.contains([[0.25, y_mid, 0.29], [-0.1, y_mid, 0.52]])
    assert not inside.any() and plate.all()
    bar = cover.contains([[-0.1 + 0.15, y_mid, 0.29]])  # the central grille bar
    assert bar.all()


def test_hooks_are_real_geometry_where_the_mates_say(asm) -> None:
    cover = asm.part("front_cover").mesh_world()
    housing = asm.part("housing").mesh_world()
    for m in asm.mates:
        T = asm.T_world_root(m)
        r, s, d, w = T[:3, 3], T[:3, 0], T[:3, 1], T[:3, 2]
        prof = lip_profile(m, 0.0005)
        crest = (
            r - 0.5 * (prof[1][0] + prof[2][0]) * s - (m.thickness / 2 + prof[1][1] - 0.0003) * d
        )
        tongue = r - 0.5 * m.length * s
        slot = tongue + (m.width / 2 + 0.0007) * w
        ahead = r - (m.length - 0.001) * s - (m.thickness / 2 + 0.0015) * d  # the catch's edge
        assert cover.contains([crest, tongue]).all(), m.name
        assert not cover.contains([slot]).any(), f"{m.name}: the tongue is freed by a slot"
        assert not housing.contains([crest]).any(), f"{m.name}: the lip sits in a window"
        assert housing.contains([ahead]).all(), f"{m.name}: catch material ahead of the lip"


def test_parts_do_not_touch_when_assembled(asm) -> None:
    cm = trimesh.collision.CollisionManager()
    cm.add_object("housing", asm.part("housing").mesh_world())
    assert not cm.in_collision_single(asm.part("front_cover").mesh_world())
    assert cm.min_distance_single(asm.part("front_cover").mesh_world()) < 0.001


def test_export_writes_meshes_and_a_loadable_file(asm, tmp_path: Path) -> None:
    path = export_assembly(asm, tmp_path)
    assert (tmp_path / "housing.stl").is_file() and (tmp_path / "front_cover.stl").is_file()
    again = load_assembly(path)
    assert [m.name for m in again.mates] == [m.name for m in asm.mates]
    for name, part in asm.parts.items():
        assert again.part(name).mesh.volume == pytest.approx(part.mesh.volume, rel=1e-6)
        np.testing.assert_allclose(again.part(name).T_world_part, part.T_world_part)


def test_housing_has_a_pinchable_carrying_tab_on_each_side(asm) -> None:
    housing = asm.part("housing").mesh_world()
    # 3 mm thick at y = -0.05, standing 40 mm out of each side wall around z = 0.42
    for x in (-0.42, 0.42):
        assert housing.contains([[x, -0.05, 0.42]]).all()
        assert not housing.contains([[x, -0.05 + 0.003, 0.42], [x, -0.05 - 0.003, 0.42]]).any()


def test_cover_has_a_pull_lip_along_its_top_edge(asm) -> None:
    cover = asm.part("front_cover").mesh_world()
    # 3 mm thick at the top, standing 25 mm out in front of the front plate
    y = -0.15 - 0.0005 - 0.003 - 0.0125
    assert cover.contains([[0.2, y, 0.552]]).all()
    assert not cover.contains([[0.2, y, 0.552 - 0.004], [0.2, y, 0.552 + 0.004]]).any()
