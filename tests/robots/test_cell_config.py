"""The hardware cell file: the example parses, errors name the file, field and rule."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from unsnap.errors import ConfigError
from unsnap.robots.cell_config import (
    EXAMPLE_CELL_YAML,
    build_arm,
    build_backends,
    build_gripper,
    example_cell,
    load_cell_file,
    parse_cell,
    sim_mounts,
)
from unsnap.robots.kuka import IiwaFRI
from unsnap.robots.robotiq import HandE


def example() -> dict:
    return yaml.safe_load(EXAMPLE_CELL_YAML)


def test_example_parses_and_builds_adapters_without_connecting():
    cell = example_cell()
    assert set(cell.arms) == {"left", "right"}
    left = cell.arm("left")
    assert left.iiwa is not None and left.iiwa.sample_time == 0.005 and left.iiwa.port == 30200
    assert left.hande is not None and left.hande.slave_id == 9 and left.hande.baudrate == 115200
    assert cell.arm("right").hande.transport == "tcp"
    arm, grip = build_arm(cell, "left"), build_gripper(cell, "right")
    assert isinstance(arm, IiwaFRI) and not arm.is_connected
    assert isinstance(grip, HandE) and not grip.is_connected


def test_base_pose_and_sim_mounts():
    cell = example_cell()
    T = cell.arm("left").base.T_world_base()
    assert T[:3, 3] == pytest.approx([-0.55, -0.75, 0.0])
    assert T[:3, :3] @ [1, 0, 0] == pytest.approx([0, 1, 0], abs=1e-12)  # yaw 90 deg
    mounts = sim_mounts(cell)
    assert [m.name for m in mounts] == ["left", "right"]
    assert mounts[0].base_yaw == pytest.approx(math.pi / 2)


def test_quaternion_base():
    d = example()
    d["arms"]["left"]["base"] = {
        "position": [0, 0, 0],
        "quat_wxyz": [math.cos(0.5), 0, 0, math.sin(0.5)],
    }
    cell = parse_cell(d)
    assert cell.arm("left").base.yaw() == pytest.approx(1.0)


def test_file_round_trip_and_error_names_file_and_field(tmp_path):
    p = tmp_path / "cell.yaml"
    p.write_text(EXAMPLE_CELL_YAML)
    assert load_cell_file(p).name == "example-cell"
    d = example()
    d["arms"]["left"]["iiwa"]["sample_time"] = 0.003
    p.write_text(yaml.safe_dump(d))
    with pytest.raises(ConfigError) as e:
        load_cell_file(p)
    msg = str(e.value)
    assert (
        str(p) in msg and "arms.left.iiwa.sample_time" in msg and "0.001, 0.002, 0.005, 0.01" in msg
    )


@pytest.mark.parametrize(
    "path,value,needle",
    [
        (("left", "hande", "slave_id"), 300, "less than or equal to 247"),
        (("left", "hande", "baudrate"), 12345, "baudrate 12345"),
        (("left", "hande", "serial_device"), None, "needs serial_device"),
        (("right", "hande", "host"), None, "needs host"),
        (("left", "iiwa", "port"), 0, "greater than or equal to 1"),
        (("left", "iiwa", "velocity_scale"), 1.5, "less than or equal to 1"),
        (("left", "base", "position"), [0, 0, 99], "within 10 m"),
        (("left", "hande", "poll_rate_hz"), 500, "less than or equal to 200"),
        (("left", "iiwa", "hostname"), "x", "Extra inputs are not permitted"),
    ],
)
def test_invalid_fields_are_named(path, value, needle):
    d = example()
    d["arms"][path[0]][path[1]][path[2]] = value
    with pytest.raises(ConfigError, match=needle) as e:
        parse_cell(d, source="cell.yaml")
    assert e.value.field is not None and e.value.field.startswith(f"arms.{path[0]}.{path[1]}")
    assert str(e.value).startswith("cell.yaml: ")


def test_shared_endpoints_are_refused():
    d = example()
    d["arms"]["right"]["iiwa"]["port"] = 30200
    with pytest.raises(ConfigError, match="same FRI client port"):
        parse_cell(d)
    d = example()
    d["arms"]["right"]["hande"] = dict(d["arms"]["left"]["hande"])
    with pytest.raises(ConfigError, match="same Hand-E"):
        parse_cell(d)


def test_structure_errors():
    with pytest.raises(ConfigError, match="mapping"):
        parse_cell([1, 2])
    with pytest.raises(ConfigError, match="arms"):
        parse_cell({"name": "x"})
    with pytest.raises(ConfigError, match="at most 2"):
        parse_cell({"arms": {"a": {}, "b": {}, "c": {}}})
    with pytest.raises(ConfigError, match="no arm 'middle'"):
        example_cell().arm("middle")
    with pytest.raises(ConfigError, match="no 'iiwa' block"):
        build_arm(parse_cell({"arms": {"a": {}}}), "a")


def test_tilted_base_cannot_be_simulated():
    d = example()
    d["arms"]["left"]["base"]["rpy_deg"] = [0, 30, 0]
    cell = parse_cell(d)
    assert np.allclose(
        cell.arm("left").base.rotation() @ cell.arm("left").base.rotation().T, np.eye(3)
    )
    with pytest.raises(ConfigError, match="upright"):
        sim_mounts(cell)


def test_unreadable_and_malformed_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        load_cell_file(tmp_path / "missing.yaml")
    p = tmp_path / "bad.yaml"
    p.write_text("arms: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_cell_file(p)


def test_backends_for_each_combination():
    from unsnap.robots.sim.cell import CellConfig
    from unsnap.robots.sim.sim import SimCell

    cell = example_cell()
    sim = SimCell(CellConfig(arms=sim_mounts(cell)))
    robots, grippers = build_backends(cell, robot="sim", gripper="sim", sim=sim)
    assert robots["left"] is sim.arms["left"] and grippers["right"] is sim.grippers["right"]
    robots, grippers = build_backends(cell, robot="iiwa", gripper="hande")
    assert isinstance(robots["right"], IiwaFRI) and isinstance(grippers["left"], HandE)
    robots, grippers = build_backends(cell, robot="sim", gripper="hande", sim=sim)
    assert robots["left"] is sim.arms["left"] and isinstance(grippers["left"], HandE)
    with pytest.raises(ConfigError, match="needs simulated arms"):
        build_backends(cell, robot="iiwa", gripper="sim", sim=sim)
    with pytest.raises(ConfigError, match="need a SimCell"):
        build_backends(cell, robot="sim", gripper="sim")
    with pytest.raises(ConfigError, match="unknown robot"):
        build_backends(cell, robot="ur5", gripper="hande")  # type: ignore[arg-type]
