"""Disassembly directions: lateral modes from geometry, per-mate classes, the part's
direction from a quasi-static pull, and collision along the path."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tests.assembly.factories import one_mate, one_mate_doc
from unsnap.affordance.directions import (
    DirectionError,
    Resolved,
    estimate_directions,
    quasi_static_pull,
    resolve_lateral_modes,
)
from unsnap.affordance.snapfit import SnapFitMechanics
from unsnap.assembly import load_builtin, parse_assembly

DEG = math.pi / 180


@pytest.fixture(scope="module")
def builtin():
    return load_builtin()


@pytest.fixture(scope="module")
def report(builtin):
    return estimate_directions(builtin)


def test_lateral_modes_come_from_the_geometry(builtin) -> None:
    modes = resolve_lateral_modes(builtin)
    for m in builtin.mates:
        # the flanges hold the cover sideways at the side tabs; nothing stops its top lifting
        assert modes[m.name] == ("guided" if m.kind == "side_tab" else "free"), m.name


def test_auto_mode_on_two_boxes() -> None:
    # deflecting upward (+z) away from the block: free; downward into the block: guided
    up = one_mate(lateral="auto")
    down = one_mate(
        lateral="auto",
        root={"position": [0, 0, 0], "separation_axis": [0, -1, 0], "deflection_axis": [0, 0, -1]},
    )
    assert resolve_lateral_modes(up) == {"hook": "free"}
    assert resolve_lateral_modes(down) == {"hook": "guided"}


def test_mate_classes_and_angles(builtin, report) -> None:
    for md in report.mates:
        mech = SnapFitMechanics.from_mate(builtin.mate(md.mate))
        if md.kind == "side_tab":
            assert md.classification == "horizontal" and md.angle == 0.0 and len(md.arrows) == 1
            assert md.peak_force == pytest.approx(mech.straight_pull_force)
            np.testing.assert_allclose(md.direction_world, [0, -1, 0], atol=1e-12)
        else:
            assert md.classification == "diagonal" and len(md.arrows) == 2
            assert md.angle == pytest.approx(mech.wedge_angle)  # alpha' + rho
            assert md.peak_force == pytest.approx(
                mech.deflection_force * math.sin(mech.wedge_angle)
            )
            np.testing.assert_allclose(
                md.direction_world, [0, -math.cos(md.angle), math.sin(md.angle)], atol=1e-12
            )
            first, second = md.arrows
            np.testing.assert_allclose(
                second.start, first.start + first.vector
            )  # the second from the first's tip
            np.testing.assert_allclose(
                second.vector / np.linalg.norm(second.vector), [0, -1, 0], atol=1e-12
            )
        assert not md.destructive and not md.self_locking


def test_cover_comes_off_diagonally_with_less_force_than_straight(report) -> None:
    d = report.direction
    assert d.part == "front_cover" and d.classification == "diagonal" and not d.blocked
    u = d.direction_world
    assert abs(u[0]) < 1e-9 and u[1] < 0 and u[2] > 0  # out of the front and upward
    assert 20 * DEG < d.tilt < 60 * DEG
    assert d.peak_force < 0.75 * d.straight_pull_force
    # the estimate is the lowest of every direction it tried
    assert all(f >= d.peak_force - 1e-6 for _, f, _ in d.candidates)
    assert {m for m, _ in d.release_order} == {m.mate for m in report.mates}
    first, second = d.arrows
    np.testing.assert_allclose(second.start, first.start + first.vector)
    assert 0.05 < np.linalg.norm(second.vector) < 0.2  # withdraw past the flanges
    assert -0.4 < d.pull_point_world[0] < 0.4 and 0.0 < d.pull_point_world[2] < 0.56
    json.dumps(report.to_dict())  # serialisable


@pytest.mark.parametrize("phi_deg", [0, 30, 60, 80])
def test_quasi_static_pull_of_one_free_hook_matches_f_of_phi(phi_deg: float) -> None:
    asm = one_mate(lateral="free")
    mech = SnapFitMechanics.from_mate(asm.mates[0])
    phi = phi_deg * DEG
    res = quasi_static_pull(
        asm, "plate", np.array([0.0, -math.cos(phi), math.sin(phi)]), gravity=None
    )
    assert res.released and res.release_order[0][0] == "hook"
    assert res.peak_force == pytest.approx(mech.pull_force(phi, 1.0), rel=0.01)


@pytest.mark.parametrize("phi_deg", [0, 30, 60])
def test_quasi_static_pull_of_one_guided_hook_matches_w_over_cos(phi_deg: float) -> None:
    asm = one_mate(lateral="guided")
    mech = SnapFitMechanics.from_mate(asm.mates[0])
    phi = phi_deg * DEG
    res = quasi_static_pull(
        asm, "plate", np.array([0.0, -math.cos(phi), math.sin(phi)]), gravity=None
    )
    assert res.peak_force == pytest.approx(mech.straight_pull_force / math.cos(phi), rel=0.01)


def test_pulling_the_catch_part_is_the_mirror_image() -> None:
    asm = one_mate(lateral="free")
    mech = SnapFitMechanics.from_mate(asm.mates[0])
    phi = 40 * DEG
    res = quasi_static_pull(
        asm, "block", np.array([0.0, math.cos(phi), -math.sin(phi)]), gravity=None
    )
    assert res.peak_force == pytest.approx(mech.pull_force(phi, 1.0), rel=0.01)
    rep = estimate_directions(asm, "block", modes={"hook": "free"}, gravity=None)
    assert rep.mates[0].direction_world[1] > 0 and rep.mates[0].direction_world[2] < 0


def test_the_weight_adds_to_a_lifting_pull() -> None:
    asm = one_mate(lateral="free")
    mech = SnapFitMechanics.from_mate(asm.mates[0])
    up = np.array([0.0, 0.0, 1.0])
    weight = asm.part("plate").mass * 9.81
    assert quasi_static_pull(asm, "plate", up).peak_force == pytest.approx(
        mech.deflection_force + weight, rel=0.01
    )


def test_pushing_into_the_seat_never_releases() -> None:
    res = quasi_static_pull(one_mate(lateral="guided"), "plate", np.array([0.0, 1.0, 0.0]))
    assert not res.released and res.peak_force == math.inf


def test_a_self_locking_hook_releases_only_sideways() -> None:
    asm = one_mate(lateral="free", return_angle_deg=75.0)
    mech = SnapFitMechanics.from_mate(asm.mates[0])
    assert mech.self_locking
    assert not quasi_static_pull(asm, "plate", np.array([0.0, -1.0, 0.0]), gravity=None).released
    side = quasi_static_pull(asm, "plate", np.array([0.0, 0.0, 1.0]), gravity=None)
    assert side.peak_force == pytest.approx(mech.deflection_force, rel=0.01)
    rep = estimate_directions(asm, gravity=None)
    assert rep.mates[0].angle == pytest.approx(90 * DEG)
    assert rep.direction.tilt == pytest.approx(90 * DEG, abs=1 * DEG)


def _with_shelf(gap: float, lateral: str) -> dict:
    """The built-in file plus a shelf `gap` above the cover's top flange."""
    import yaml

    from unsnap.assembly import builtin_path

    doc = yaml.safe_load(builtin_path().read_text())
    top = 0.55 + 0.0005 + 0.003
    doc["parts"].append(
        {
            "name": "shelf",
            "mass": 5.0,
            "primitive": {"box": [1.0, 0.5, 0.02]},
            "pose": {"position": [0, -0.1, top + gap + 0.01]},
        }
    )
    for m in doc["mates"]:
        m["lateral"] = lateral
    return doc


def test_a_shelf_over_the_cover_makes_every_hook_a_straight_pull() -> None:
    from unsnap.assembly import builtin_path

    asm = parse_assembly(
        _with_shelf(0.001, "auto"), source="shelf.yaml", base_dir=builtin_path().parent
    )
    modes = resolve_lateral_modes(asm)
    assert set(modes.values()) == {"guided"}
    rep = estimate_directions(asm, modes=modes)
    assert rep.direction.classification == "horizontal"
    assert all(md.classification == "horizontal" for md in rep.mates)


def test_a_blocked_path_is_skipped() -> None:
    from unsnap.assembly import builtin_path

    # told the top hooks are free, but a shelf 1 mm up blocks every upward tilt
    asm = parse_assembly(
        _with_shelf(0.001, "auto"), source="shelf.yaml", base_dir=builtin_path().parent
    )
    modes: dict[str, Resolved] = {
        m.name: ("guided" if m.kind == "side_tab" else "free") for m in asm.mates
    }
    rep = estimate_directions(asm, modes=modes)
    d = rep.direction
    assert any(blocked for _, _, blocked in d.candidates)
    assert not d.blocked
    lower_blocked = [f for _, f, b in d.candidates if b]
    assert min(lower_blocked) < d.peak_force  # a cheaper direction existed but was blocked


def test_a_part_without_mates_has_no_direction() -> None:
    doc = one_mate_doc()
    doc["mates"] = []
    with pytest.raises(DirectionError, match="no mates"):
        estimate_directions(parse_assembly(doc))
