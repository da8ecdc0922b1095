"""The physics robustness sweep: each trial's cell drawn from its seed within the documented
ranges, and the drawn values acting on the simulated cell (robots/sim/variation.py)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from unsnap.assembly.builtin import load_builtin
from unsnap.errors import ConfigError
from unsnap.experiments.methods import resolve_methods
from unsnap.experiments.perturb import PerturbationRanges, draw_variation
from unsnap.experiments.trial import TrialSpec, _error_record
from unsnap.robots.sim.appliance import appliance_for
from unsnap.robots.sim.cell import CellConfig
from unsnap.robots.sim.sim import SimCell
from unsnap.robots.sim.variation import (
    PhysicsVariation,
    apply_to_bodies,
    apply_to_cell,
    finger_geom_ids,
    vary_assembly,
)

PARTS = ["housing", "front_cover"]


def test_the_same_seed_draws_the_same_cell_and_other_seeds_differ():
    a, b = draw_variation(3, PARTS), draw_variation(3, PARTS)
    assert a == b
    others = {draw_variation(s, PARTS).table_friction for s in range(10)}
    assert len(others) == 10


def test_every_draw_lies_in_its_documented_range():
    r = PerturbationRanges()
    for seed in range(200):
        v = draw_variation(seed, PARTS)
        assert r.table_friction[0] <= v.table_friction <= r.table_friction[1]
        for name in (
            "finger_friction_scale",
            "beam_stiffness_scale",
            "undercut_scale",
            "grip_force_scale",
        ):
            lo, hi = getattr(r, name)
            assert lo <= getattr(v, name) <= hi, name
        assert [p for p, _ in v.mass_scale] == PARTS
        assert all(r.mass_scale[0] <= f <= r.mass_scale[1] for _, f in v.mass_scale)
        dx, dy, yaw = v.housing_offset
        assert max(abs(dx), abs(dy)) <= r.offset_xy
        assert abs(yaw) <= r.offset_yaw
    # the ranges are used, not a corner of them
    frictions = [draw_variation(s, PARTS).table_friction for s in range(200)]
    assert min(frictions) < 0.5 * 0.75 and max(frictions) > 0.5 * 1.25


def test_a_bad_value_is_refused_by_name():
    with pytest.raises(ConfigError, match=r"mass_scale\.housing"):
        PhysicsVariation(mass_scale=(("housing", -1.0),))
    with pytest.raises(ConfigError, match="housing_offset"):
        PhysicsVariation(housing_offset=(0.0, math.nan, 0.0))


def test_the_variation_moves_the_appliance_rigidly_and_scales_its_masses():
    asm = load_builtin()
    bodies, welds = appliance_for(asm)
    v = PhysicsVariation(
        mass_scale=(("housing", 1.2), ("front_cover", 0.8)),
        housing_offset=(0.01, -0.005, math.radians(5.0)),
        table_friction=0.4,
        finger_friction_scale=1.3,
        grip_force_scale=0.8,
    )
    moved = apply_to_bodies(bodies, v)
    cell0 = SimCell(CellConfig(bodies=bodies, welds=welds))
    cell = SimCell(CellConfig(bodies=moved, welds=welds, table_friction=0.4))
    apply_to_cell(cell, v)
    for b, scale in v.mass_scale:
        i = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_BODY, b)
        assert cell.model.body_mass[i] == pytest.approx(cell0.model.body_mass[i] * scale)
        np.testing.assert_allclose(
            cell.model.body_inertia[i], cell0.model.body_inertia[i] * scale, rtol=1e-9
        )
    # the cover sits on the housing as before (so every snap-fit starts engaged) ...
    T = {b.name: cell.T_world_body(b.name) for b in moved}
    T0 = {b.name: cell0.T_world_body(b.name) for b in bodies}
    rel = np.linalg.inv(T["housing"]) @ T["front_cover"]
    rel0 = np.linalg.inv(T0["housing"]) @ T0["front_cover"]
    np.testing.assert_allclose(rel, rel0, atol=1e-9)
    # ... and both moved by the offset
    c, s = math.cos(math.radians(5.0)), math.sin(math.radians(5.0))
    expected = np.array([[c, -s, 0, 0.01], [s, c, 0, -0.005], [0, 0, 1, 0], [0, 0, 0, 1]])
    np.testing.assert_allclose(T["housing"] @ np.linalg.inv(T0["housing"]), expected, atol=1e-9)
    pads = finger_geom_ids(cell.model)
    assert len(pads) == 4  # two fingers on each of two grippers
    np.testing.assert_allclose(
        cell.model.geom_friction[pads, :2], cell0.model.geom_friction[pads, :2] * 1.3
    )
    # the grippers press with 0.8 x their setting, and report the setting
    g = cell.grippers["right"]
    g.move(0.0, 0.05, 100.0)
    act = [
        mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"right/finger_{side}")
        for side in ("left", "right")
    ]
    np.testing.assert_allclose(cell.model.actuator_forcerange[act], [[-80.0, 80.0]] * 2)
    assert g.read_state().force_limit == 100.0
    table = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_GEOM, "table")
    assert cell.model.geom_friction[table, 0] == pytest.approx(0.4)


def test_the_hooks_of_the_varied_assembly_are_stiffer_and_deeper():
    asm = load_builtin()
    v = PhysicsVariation(beam_stiffness_scale=1.2, undercut_scale=0.8, housing_offset=(0.01, 0, 0))
    varied = vary_assembly(asm, v)
    assert [m.name for m in varied.mates] == [m.name for m in asm.mates]
    for m0, m in zip(asm.mates, varied.mates, strict=True):
        assert m.undercut == pytest.approx(0.8 * m0.undercut)
        assert m.material.youngs_modulus == pytest.approx(1.2 * m0.material.youngs_modulus)
        assert m.length == m0.length and m.thickness == m0.thickness
    for name, p in varied.parts.items():
        assert p.T_world_part[0, 3] == pytest.approx(asm.parts[name].T_world_part[0, 3] + 0.01)
    # the nominal assembly is untouched
    assert asm.mates[0].undercut == load_builtin().mates[0].undercut


def test_the_trial_record_carries_the_drawn_values_in_its_row():
    v = draw_variation(0, PARTS)
    spec = TrialSpec(resolve_methods(["proposed"])[0], 0, perturb=True)
    r = _error_record(spec, RuntimeError("no run"))
    r.perturbation = v.as_dict()
    row = r.row()
    assert row["perturb.table_friction"] == v.table_friction
    assert row["perturb.grip_force_scale"] == v.grip_force_scale
    assert row["perturb.mass_scale.front_cover"] == dict(v.mass_scale)["front_cover"]
    assert row["perturb.housing_offset.yaw_rad"] == v.housing_offset[2]
    assert "perturbation" not in row  # the nested dict itself stays in results.json


@pytest.mark.slow
def test_a_perturbed_trial_records_its_draw_and_the_proposed_method_holds():
    # Seed 2 draws stiffer, deeper hooks (x1.16 x1.10), a heavier cover (x1.12), weaker
    # grip (x0.87) and pads (x0.91) and the unit turned 4 deg: before the pull guide and
    # the held orientation, the cover slipped in the fingers here.
    from unsnap.experiments.trial import run_trial

    rec = run_trial(TrialSpec(resolve_methods(["proposed"])[0], 2, fiducial=None, perturb=True))
    v = draw_variation(2, PARTS)
    assert rec.perturbation == v.as_dict()
    assert rec.success, (rec.failure, rec.failure_note)
    assert rec.peak_mount_force_disassembly_N < 0.8 * rec.mount_force_limit_N
