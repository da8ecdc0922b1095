"""The parametric product parts (assembly/products.py): an open box with lugs and catch
windows, a lid with skirts, a grip rib or pull lip and hooks; both closed, both exactly
box-decomposable for the simulation, bad parameters refused naming the field."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.assembly import parse_assembly
from unsnap.assembly.generators import GeneratorContext, get_generator, known_generators
from unsnap.errors import ConfigError
from unsnap.robots.sim.boxes import box_decomposition

W, D, H = 0.19, 0.07, 0.14


def _doc(*, lid: dict | None = None, box: dict | None = None, mates: list | None = None) -> dict:
    lid_params = {"box_size": [W, D, H], "skirts": ["left", "right", "top"]}
    lid_params.update(lid or {})
    box_params = {"size": [W, D, H]}
    box_params.update(box or {})
    return {
        "name": "product",
        "target": "lid",
        "parts": [
            {"name": "box", "mass": 1.0, "generator": {"name": "open_box", "params": box_params}},
            {
                "name": "lid",
                "mass": 0.1,
                "pose": {"position": [0.0, -D / 2, 0.0]},
                "generator": {"name": "skirted_lid", "params": lid_params},
            },
        ],
        "mates": mates or [],
    }


def _tab(x: float, sign: int) -> dict:
    return {
        "name": f"tab_{'right' if sign > 0 else 'left'}",
        "kind": "side_tab",
        "hook_part": "lid",
        "catch_part": "box",
        "root": {
            "position": [x, 0.005, 0.07],
            "separation_axis": [0, -1, 0],
            "deflection_axis": [sign, 0, 0],
        },
        "beam": {"length": 0.012, "thickness": 0.002, "width": 0.008},
        "undercut": 0.001,
        "entry_angle_deg": 30,
        "return_angle_deg": 40,
        "material": "PP",
    }


X_TAB = W / 2 + 0.0005 + 0.001  # the skirt's mid-plane: half width + gap + h / 2


def test_generators_are_registered_beside_the_built_in_ones() -> None:
    assert {"open_box", "skirted_lid", "condenser_housing"} <= set(known_generators())
    assert get_generator("open_box") is not None


def test_open_box_is_an_open_shell_with_a_lug_on_each_side() -> None:
    box = get_generator("open_box")(
        {"size": [W, D, H], "wall": 0.0025, "lug_size": [0.004, 0.03, 0.03]},
        GeneratorContext("box"),
    )
    assert box.is_watertight
    lo, hi = box.bounds
    np.testing.assert_allclose(hi - lo, [W + 2 * 0.03, D, H], atol=1e-9)
    # open at the front (-y), closed at the back; the lugs stand out of the side walls
    inside = box.contains([[0.0, -D / 2 + 0.001, H / 2], [0.0, D / 2 - 0.001, H / 2]])
    assert list(inside) == [False, True]
    lugs = box.contains([[-W / 2 - 0.015, 0.02, 0.07], [W / 2 + 0.015, 0.02, 0.07]])
    assert lugs.all()


def test_open_box_on_a_mounting_board() -> None:
    box = get_generator("open_box")(
        {"size": [W, D, H], "board_size": [0.4, 0.45, 0.018], "board_bottom_z": -0.2},
        GeneratorContext("box"),
    )
    assert box.is_watertight
    lo, hi = box.bounds
    np.testing.assert_allclose(lo, [-0.2, -D / 2, -0.2], atol=1e-9)
    np.testing.assert_allclose(hi, [0.2, D / 2 + 0.018, 0.25], atol=1e-9)
    # the board is solid behind the box and beside it; no lugs unless asked for
    got = box.contains(
        [[0.0, D / 2 + 0.009, 0.0], [0.15, D / 2 + 0.009, 0.2], [-W / 2 - 0.01, 0.0, 0.07]]
    )
    assert list(got) == [True, True, False]


def test_lid_skirts_rib_and_lip_are_where_the_parameters_put_them() -> None:
    gen = get_generator("skirted_lid")
    ctx = GeneratorContext("lid")
    lid = gen(
        {
            "box_size": [W, D, H],
            "skirts": ["left", "top"],
            "skirt_depth": 0.025,
            "rib_size": [0.004, 0.03, 0.04],
            "rib_center_xz": [0.02, 0.07],
            "lip_depth": 0.02,
        },
        ctx,
    )
    assert lid.is_watertight
    y_skirt = 0.02  # behind the box's front face (y = 0), inside the skirt's depth
    x_skirt = W / 2 + 0.0005 + 0.00125
    got = lid.contains(
        [
            [-x_skirt, y_skirt, H / 2],  # left skirt
            [x_skirt, y_skirt, H / 2],  # no right skirt
            [0.0, y_skirt, H + 0.0005 + 0.00125],  # top skirt
            [0.02, -0.02, 0.07],  # the rib, 20 mm in front of the plate
            [0.0, -0.015, H + 0.0015],  # the pull lip over the plate's top edge
        ]
    )
    assert list(got) == [True, False, True, True, True]


def test_a_mate_cuts_a_tongue_in_the_skirt_and_a_window_in_the_box() -> None:
    plain = parse_assembly(_doc())
    hooked = parse_assembly(_doc(mates=[_tab(X_TAB, 1), _tab(-X_TAB, -1)]))
    m = hooked.mates[0]
    # the slot beside the tongue is open, the tongue and its lip are solid (lid frame)
    slot = m.tip_position + np.array([0.0, 0.0, m.width / 2 + 0.0007])
    lid0, lid1 = plain.part("lid").mesh, hooked.part("lid").mesh
    assert lid0.contains([slot])[0] and not lid1.contains([slot])[0]
    assert lid1.contains([m.root_position + np.array([0.0, 0.004, 0.0])])[0]
    # the window through the box's right wall behind the lip (box frame)
    p_box = np.array([W / 2 - 0.00125, -D / 2 + 0.005 + m.length + 0.002, 0.07])
    assert plain.part("box").mesh.contains([p_box])[0]
    assert not hooked.part("box").mesh.contains([p_box])[0]
    assert abs(lid1.volume - lid0.volume) > 1e-8


@pytest.mark.parametrize("part", ["box", "lid"])
def test_the_parts_decompose_into_boxes_exactly(part) -> None:
    asm = parse_assembly(_doc(lid={"lip_depth": 0.02}, mates=[_tab(X_TAB, 1), _tab(-X_TAB, -1)]))
    mesh = asm.part(part).mesh
    _, halves = box_decomposition(mesh)
    volume = float(np.prod(2.0 * halves, axis=1).sum())
    # axis-aligned plates: the boxes fill the part up to the lips' slanted faces
    assert volume == pytest.approx(mesh.volume, rel=0.02)


@pytest.mark.parametrize(
    ("lid", "box", "field"),
    [
        ({"skirts": ["front"]}, {}, "skirts"),
        ({"skirts": ["left", "left"]}, {}, "skirts"),
        ({"skirts": ["left", "right"], "lip_depth": 0.02}, {}, "lip_depth"),
        ({"rib_size": [0.004, 0.03, 0.5]}, {}, "rib_center_xz"),
        ({"thickness": -0.001}, {}, "thickness"),
        ({"colour": "red"}, {}, "params"),
        ({}, {"wall": 0.05}, "wall"),
        ({}, {"lug_size": [0.004, 0.03, 0.03], "lug_center_yz": [0.0, 0.5]}, "lug_center_yz"),
        ({}, {"board_size": [0.1, 0.3, 0.018]}, "board_size"),
    ],
)
def test_bad_parameters_are_refused_naming_the_field(lid, box, field) -> None:
    with pytest.raises(ConfigError) as e:
        parse_assembly(_doc(lid=lid, box=box), source="p.yaml")
    assert field in str(e.value) and "p.yaml" in str(e.value)
