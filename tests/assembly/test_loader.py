"""The assembly file format: a valid file builds the model; each malformed one names the
file, the field and what is allowed."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from tests.assembly.factories import one_mate_doc, with_changes
from unsnap.assembly import AssemblyMeshError, load_assembly, parse_assembly
from unsnap.assembly.materials import DEFAULT_LOSS_FACTOR
from unsnap.errors import ConfigError, MeshError, UnsnapError


def _write(tmp_path: Path, doc: dict, name: str = "asm.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(doc))
    return p


def _error(tmp_path: Path, doc: dict) -> ConfigError:
    path = _write(tmp_path, doc)
    with pytest.raises(ConfigError) as info:
        load_assembly(path)
    assert str(path) in str(info.value), "the message names the file"
    return info.value


def test_valid_file_builds_parts_mates_and_frames(tmp_path: Path) -> None:
    asm = load_assembly(_write(tmp_path, one_mate_doc()))
    assert list(asm.parts) == ["block", "plate"]
    assert asm.target == "plate"
    (m,) = asm.mates
    assert m.length == pytest.approx(0.02)
    assert m.return_angle == pytest.approx(math.radians(45))
    np.testing.assert_allclose(m.separation_axis, [0, -1, 0])
    np.testing.assert_allclose(m.deflection_axis, [0, 0, 1])
    np.testing.assert_allclose(m.T_part_root[:3, 2], np.cross([0, -1, 0], [0, 0, 1]))
    np.testing.assert_allclose(asm.tip_world(m), [0.0, 0.02, 0.106])  # root - L s, world
    assert m.root.k_t == math.inf and m.root.k_r == math.inf  # rigid root by default
    assert asm.mates_of("block") == (m,)


def test_rotated_part_pose_carries_the_mate_frame(tmp_path: Path) -> None:
    # plate turned 90 deg about z: its -y separation axis becomes +x in the world
    c = math.cos(math.pi / 4)
    doc = with_changes(one_mate_doc(), "parts.1.pose.quat", [c, 0.0, 0.0, c])
    asm = load_assembly(_write(tmp_path, doc))
    T = asm.T_world_root(asm.mates[0])
    np.testing.assert_allclose(T[:3, 0], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(T[:3, 1], [0, 0, 1], atol=1e-12)


def test_axes_are_normalised(tmp_path: Path) -> None:
    doc = one_mate_doc(
        root={"position": [0, 0, 0], "separation_axis": [0, -3, 0], "deflection_axis": [0, 0, 0.5]}
    )
    m = load_assembly(_write(tmp_path, doc)).mates[0]
    assert np.linalg.norm(m.separation_axis) == pytest.approx(1.0)
    assert np.linalg.norm(m.deflection_axis) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("path", "value", "field", "words"),
    [
        ("mates.0.beam.length", -0.01, "mates[0].beam.length", "(0, inf) m"),
        ("mates.0.beam.thickness", 0.0, "mates[0].beam.thickness", "(0, inf) m"),
        ("mates.0.undercut", -0.001, "mates[0].undercut", "(0, inf) m"),
        ("mates.0.undercut", 0.05, "mates[0].undercut", "smaller than the beam length"),
        ("mates.0.return_angle_deg", 90.0, "mates[0].return_angle_deg", "(0, 90) deg"),
        ("mates.0.return_angle_deg", 120.0, "mates[0].return_angle_deg", "(0, 90) deg"),
        ("mates.0.entry_angle_deg", 0.0, "mates[0].entry_angle_deg", "(0, 90) deg"),
        ("mates.0.catch_part", "lid", "mates[0].catch_part", "unknown part 'lid'"),
        ("mates.0.hook_part", "block", "mates[0].catch_part", "must be different"),
        ("mates.0.material", "unobtainium", "mates[0].material", "known materials: PP, ABS"),
        (
            "mates.0.material",
            {"E": 2e9, "friction": 0.3},
            "mates[0].material.permissible_strain",
            "needs E",
        ),
        (
            "mates.0.material",
            {"base": "ABS", "friction": -0.1},
            "mates[0].material.friction",
            "[0, 10]",
        ),
        (
            "mates.0.material",
            {"base": "ABS", "permissible_strain": 1.5},
            "mates[0].material.permissible_strain",
            "(0, 1)",
        ),
        ("mates.0.root_compliance", {"k_t": -5.0}, "mates[0].root_compliance.k_t", "(0, inf] N/m"),
        (
            "mates.0.root.deflection_axis",
            [0, -1, 1],
            "mates[0].root.deflection_axis",
            "perpendicular",
        ),
        ("mates.0.root.separation_axis", [0, 0, 0], "mates[0].root.separation_axis", "non-zero"),
        ("mates.0.lateral", "sideways", "mates[0].lateral", "'auto', 'guided' or 'free'"),
        ("mates.0.beam.width", None, "mates[0].beam.width", "required field is missing"),
        ("mates.0.colour", "red", "mates[0].colour", "unknown field"),
        ("parts.1.mass", 0.0, "parts[1].mass", "(0, inf) kg"),
        ("parts.1.pose.quat", [2.0, 0, 0, 0], "parts[1].pose.quat", "unit quaternion"),
        ("parts.1.primitive", {"box": [0.1, -0.1, 0.1]}, "parts[1].primitive.box", "(0, inf) m"),
        ("parts.1.name", "block", "parts[1].name", "duplicate part name"),
        ("target", "lid", "target", "unknown part 'lid'"),
        (
            "parts.1.generator",
            {"name": "teapot"},
            "parts[1]",
            "exactly one of mesh, primitive or generator",
        ),
    ],
)
def test_malformed_files_name_file_field_and_range(
    tmp_path: Path, path: str, value, field: str, words: str
) -> None:
    err = _error(tmp_path, with_changes(one_mate_doc(), path, value))
    assert err.field == field
    assert f"{field}: " in str(err)
    assert words in str(err)


def test_unknown_generator_names_the_known_ones(tmp_path: Path) -> None:
    doc = with_changes(one_mate_doc(), "parts.1.primitive", None)
    doc = with_changes(doc, "parts.1.generator", {"name": "teapot"})
    err = _error(tmp_path, doc)
    assert err.field == "parts[1].generator.name"
    assert "condenser_cover" in str(err)


def test_generator_parameter_errors_name_the_part(tmp_path: Path) -> None:
    doc = with_changes(one_mate_doc(), "parts.0.primitive", None)
    doc = with_changes(
        doc, "parts.0.generator", {"name": "condenser_housing", "params": {"wall": -1}}
    )
    err = _error(tmp_path, doc)
    assert err.field == "parts[0].generator.params.wall"
    doc = with_changes(
        doc, "parts.0.generator", {"name": "condenser_housing", "params": {"colour": 1}}
    )
    assert "unknown parameter" in str(_error(tmp_path, doc))


def test_missing_mesh_file(tmp_path: Path) -> None:
    doc = with_changes(one_mate_doc(), "parts.0.primitive", None)
    doc = with_changes(doc, "parts.0.mesh", "meshes/housing.stl")
    err = _error(tmp_path, doc)
    assert isinstance(err, AssemblyMeshError) and isinstance(err, MeshError)
    assert err.field == "parts[0].mesh"
    assert "housing.stl" in str(err) and "does not exist" in str(err)


def test_mesh_that_must_be_watertight_but_is_not(tmp_path: Path) -> None:
    box = trimesh.creation.box(extents=[0.3, 0.2, 0.1])
    open_box = trimesh.Trimesh(box.vertices, box.faces[:-2], process=False)
    open_box.export(tmp_path / "open.stl")
    doc = with_changes(one_mate_doc(), "parts.0.primitive", None)
    doc = with_changes(doc, "parts.0.mesh", "open.stl")
    err = _error(tmp_path, doc)
    assert isinstance(err, AssemblyMeshError)
    assert err.field == "parts[0].mesh" and "not watertight" in str(err)
    # allowed where the file says the mesh is for display only
    doc = with_changes(doc, "parts.0.watertight", False)
    asm = load_assembly(_write(tmp_path, doc))
    assert not asm.part("block").mesh.is_watertight


def test_mesh_file_relative_to_the_yaml_file(tmp_path: Path) -> None:
    (tmp_path / "meshes").mkdir()
    trimesh.creation.box(extents=[0.3, 0.2, 0.1]).export(tmp_path / "meshes" / "block.stl")
    doc = with_changes(one_mate_doc(), "parts.0.primitive", None)
    doc = with_changes(doc, "parts.0.mesh", "meshes/block.stl")
    asm = load_assembly(_write(tmp_path, doc))
    assert asm.part("block").mesh.volume == pytest.approx(0.3 * 0.2 * 0.1)


def test_material_by_name_or_by_value(tmp_path: Path) -> None:
    m = load_assembly(_write(tmp_path, one_mate_doc(material="pc/abs"))).mates[0]
    assert m.material.name == "PC/ABS"
    m = load_assembly(
        _write(tmp_path, one_mate_doc(material={"base": "POM", "friction": 0.1}))
    ).mates[0]
    assert m.material.friction == 0.1 and m.material.youngs_modulus == 2.9e9
    assert m.material.loss_factor == 0.03  # the base's
    by_value = {"E": 2e9, "permissible_strain": 0.04, "friction": 0.3}
    m = load_assembly(_write(tmp_path, one_mate_doc(material=by_value))).mates[0]
    assert m.material.loss_factor == DEFAULT_LOSS_FACTOR
    m = load_assembly(
        _write(tmp_path, one_mate_doc(material={**by_value, "loss_factor": 0.08}))
    ).mates[0]
    assert m.material.loss_factor == 0.08
    with pytest.raises(ConfigError, match=r"mates\[0\]\.material\.loss_factor.*\[0, 1\)"):
        load_assembly(_write(tmp_path, one_mate_doc(material={**by_value, "loss_factor": 1.5})))


def test_file_level_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="no such assembly file"):
        load_assembly(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("parts: [\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_assembly(bad)
    bad.write_text("- just\n- a list\n")
    with pytest.raises(ConfigError, match="expected a mapping"):
        load_assembly(bad)
    with pytest.raises(UnsnapError):
        parse_assembly({"name": "x", "target": "a", "parts": []})
