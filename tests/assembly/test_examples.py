"""The shipped example assemblies (examples/assemblies/*.yaml): each loads and validates,
has the mate mix its header claims (hooks, lateral modes, release class), releases within
the session's force budget, and one goes through a whole session with the proposed method."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from unsnap.affordance.directions import estimate_directions, resolve_lateral_modes
from unsnap.assembly import load_assembly
from unsnap.experiments.generate import release_force_budget

EXAMPLES = Path(__file__).resolve().parents[2] / "examples" / "assemblies"

# file stem -> (fixation part, target, {kind: count}, {lateral mode: count}, release class)
CLAIMS = {
    "ups_battery_door": ("body", "door", {"side_tab": 2}, {"guided": 2}, "horizontal"),
    "junction_box": (
        "box",
        "lid",
        {"side_tab": 2, "top_hook": 1, "bottom_hook": 1},
        {"guided": 4},
        "horizontal",
    ),
    "pc_tower_bezel": (
        "chassis",
        "bezel",
        {"side_tab": 4, "top_hook": 2},
        {"guided": 4, "free": 2},
        "diagonal",
    ),
}


def _files() -> list[Path]:
    return sorted(EXAMPLES.glob("*.yaml"))


def test_there_are_at_least_three_examples_and_each_is_described_here() -> None:
    stems = {p.stem for p in _files()}
    assert len(stems) >= 3
    assert stems == set(CLAIMS)


@pytest.mark.parametrize("path", _files(), ids=lambda p: p.stem)
def test_example_loads_with_the_mate_mix_it_claims(path: Path) -> None:
    fixation, target, kinds, modes, cls = CLAIMS[path.stem]
    asm = load_assembly(path)
    assert asm.name == path.stem and asm.target == target
    assert fixation in asm.parts and fixation != target
    assert all(p.mesh.is_watertight for p in asm.parts.values())
    got_kinds: dict[str, int] = {}
    for m in asm.mates:
        assert (m.hook_part, m.catch_part) == (target, fixation)
        got_kinds[m.kind] = got_kinds.get(m.kind, 0) + 1
    assert got_kinds == kinds
    got_modes: dict[str, int] = {}
    for mode in resolve_lateral_modes(asm).values():
        got_modes[mode] = got_modes.get(mode, 0) + 1
    assert got_modes == modes
    report = estimate_directions(asm)
    d = report.direction
    assert d.classification == cls and not d.blocked
    assert len(d.arrows) == (2 if cls == "diagonal" else 1)
    # the cover comes off toward the arms (-y); a diagonal pull tilts up, away from the table
    assert d.direction_world[1] < -0.9
    if cls == "diagonal":
        assert d.direction_world[2] > 0.1 and d.peak_force < d.straight_pull_force
    # within what the pulling gripper and its mount can apply, and no hook is damaged
    assert 10.0 < d.peak_force < release_force_budget()
    for md in report.mates:
        assert not md.destructive and not md.self_locking
        assert md.strain_at_release < md.permissible_strain


@pytest.mark.parametrize("path", _files(), ids=lambda p: p.stem)
def test_example_stands_on_the_table_and_nothing_is_below_it(path: Path) -> None:
    asm = load_assembly(path)
    lows = [p.mesh_world().bounds[0, 2] for p in asm.parts.values()]
    assert min(lows) == pytest.approx(0.0, abs=1e-6)
    for p in asm.parts.values():
        assert p.mass > 0 and math.isfinite(p.mass)


@pytest.mark.parametrize("path", _files(), ids=lambda p: p.stem)
def test_example_stays_assembled_on_its_hooks_when_nothing_touches_it(path: Path) -> None:
    """Half a second in the cell, no arm near: the session's snap-fit law holds every hook
    (a light cover on many stiff penalty springs rang and released them, a first junction
    box version; see its file) and no part moves more than a millimetre."""
    from unsnap.robots.sim.appliance import appliance_for, attach_snapfits
    from unsnap.robots.sim.cell import CellConfig
    from unsnap.robots.sim.sim import SimCell
    from unsnap.teleop.build import SNAPFIT_LAW

    asm = load_assembly(path)
    bodies, welds = appliance_for(asm)
    cell = SimCell(CellConfig(bodies=bodies, welds=welds))
    laws = attach_snapfits(cell, asm, **SNAPFIT_LAW)
    p0 = {name: cell.data.body(name).xpos.copy() for name in asm.parts}
    cell.step(500)
    assert all(state == "engaged" for law in laws for state in law.state_values)
    for name in asm.parts:
        assert np.abs(cell.data.body(name).xpos - p0[name]).max() < 1e-3


@pytest.mark.slow
def test_the_ups_door_comes_off_in_a_session_with_the_proposed_method() -> None:
    from unsnap.experiments.methods import resolve_methods
    from unsnap.teleop.build import build_session

    asm = load_assembly(EXAMPLES / "ups_battery_door.yaml")
    (spec,) = resolve_methods(["proposed"])
    cfg = replace(spec.session_config(timeout=20.0), fixation_part="body", target_part="door")
    session = build_session(cfg, seed=0, assembly=asm)
    predicted = session.affordances["door"].peak_force
    r = session.run()
    assert r.success, r.failure
    assert np.isfinite(r.disassembly_time) and r.disassembly_time < 20.0
    # the hooks carried load and released; neither mount came near its rating
    assert 0.3 * predicted / 2 < r.peak_hook_force < predicted
    # the simulation's release force is the one the affordance predicts (39.6 / 42.0 N)
    assert r.peak_release_force == pytest.approx(predicted, rel=0.1)
    limit = cfg.monitors.mount_force_limit
    assert max(r.peak_mount_force.values()) < 0.5 * limit
    door = session.backend.part_pose("door")[:3, 3]
    assert door[1] < asm.part("door").T_world_part[1, 3] - cfg.release_distance
