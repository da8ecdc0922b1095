"""Generated cover-on-housing assemblies: valid, releasable within budget, deterministic."""

from __future__ import annotations

import math
import random

import pytest
from typer.testing import CliRunner

from unsnap.affordance.snapfit import SnapFitMechanics
from unsnap.assembly import load_assembly
from unsnap.assembly.materials import MATERIALS
from unsnap.cli import _mount_subapps, app
from unsnap.errors import ConfigError
from unsnap.experiments.generate import (
    MATERIAL_CHOICES,
    RANGES,
    generate_assembly,
    release_force_budget,
    straight_pull_estimate,
    write_generated,
)
from unsnap.models.hande import HandEGeometry
from unsnap.teleop.session_config import SessionConfig

SEEDS = range(20)
runner = CliRunner()


def test_every_range_is_ordered_and_has_a_source():
    for name, r in RANGES.items():
        assert r.low <= r.high, name
        assert r.unit and len(r.source) > 10, name


def test_draw_int_covers_its_range_inclusively():
    rng = random.Random(0)
    r = RANGES["side_tabs_per_side"]
    got = {r.draw_int(rng) for _ in range(500)}
    assert got == set(range(int(r.low), int(r.high) + 1))


def test_materials_come_from_the_table():
    assert set(MATERIAL_CHOICES) <= set(MATERIALS)


def test_budget_is_the_grip_hold_or_the_mount_limit_whichever_is_less():
    cfg = SessionConfig()
    grip = min(cfg.grip_force, HandEGeometry().grip_force_range[1])
    b = release_force_budget()
    assert 0 < b <= min(cfg.monitors.mount_force_limit, 2 * grip)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_generated_file_loads_and_its_hooks_release_within_budget(seed, tmp_path):
    path = tmp_path / f"gen_{seed}.yaml"
    gen = write_generated(seed, path)
    asm = load_assembly(path)
    assert len(asm.mates) >= 2
    assert asm.target == "front_cover"
    for mate in asm.mates:
        mech = SnapFitMechanics.from_mate(mate)
        assert not mech.self_locking, mate.name
        assert not mech.damaged_at_release, mate.name
        assert 0 < mech.straight_pull_force < math.inf, mate.name
    # recomputed from the loaded file, not taken from the generator
    force = straight_pull_estimate(list(asm.mates), asm.part("front_cover").mass)
    assert 0 < force <= release_force_budget()
    assert force == pytest.approx(gen.release_force, rel=1e-9)
    assert all(p.mesh.is_watertight for p in asm.parts.values())


def test_the_same_seed_gives_the_same_bytes_and_seeds_differ(tmp_path):
    a, b = tmp_path / "a.yaml", tmp_path / "b.yaml"
    write_generated(7, a)
    write_generated(7, b)
    assert a.read_bytes() == b.read_bytes()
    texts = {generate_assembly(s).text for s in SEEDS}
    assert len(texts) == len(SEEDS)


def test_both_release_orders_occur():
    assert {generate_assembly(s).release_first for s in SEEDS} == {"top", "sides"}


@pytest.mark.parametrize("seed", [-1, 1.5, True])
def test_a_bad_seed_is_refused_naming_the_flag(seed):
    with pytest.raises(ConfigError, match="--seed"):
        generate_assembly(seed)


def test_cli_writes_the_file(tmp_path):
    _mount_subapps()
    out = tmp_path / "sub" / "cover.yaml"
    r = runner.invoke(app, ["assembly", "generate", "--seed", "3", "--out", str(out)])
    assert r.exit_code == 0, r.output
    assert out.read_text(encoding="utf-8") == generate_assembly(3).text


def test_cli_refuses_a_negative_seed_naming_the_flag(tmp_path):
    _mount_subapps()
    out = tmp_path / "cover.yaml"
    r = runner.invoke(app, ["assembly", "generate", "--seed", "-1", "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "--seed" in r.output
    assert not out.exists()


def test_cli_refuses_a_path_under_a_file_naming_the_flag(tmp_path):
    _mount_subapps()
    blocker = tmp_path / "notes.txt"
    blocker.write_text("x")
    r = runner.invoke(
        app, ["assembly", "generate", "--seed", "1", "--out", str(blocker / "cover.yaml")]
    )
    assert r.exit_code == 2, r.output
    assert "--out" in r.output and "Traceback" not in r.output


def test_cli_help_has_an_example():
    _mount_subapps()
    r = runner.invoke(app, ["assembly", "generate", "--help"])
    assert r.exit_code == 0 and "Example" in r.output


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_release_directions_of_a_generated_file_are_finite_and_within_budget(seed, tmp_path):
    from unsnap.affordance.directions import estimate_directions

    path = tmp_path / "gen.yaml"
    write_generated(seed, path)
    d = estimate_directions(load_assembly(path)).direction
    assert not d.blocked
    assert all(math.isfinite(x) for x in d.direction_world)
    assert 0 < d.peak_force <= release_force_budget()
    assert d.peak_force <= d.straight_pull_force < math.inf


@pytest.mark.slow
def test_affordance_directions_cli_runs_on_a_generated_file(tmp_path):
    import json

    _mount_subapps()
    path, out = tmp_path / "gen.yaml", tmp_path / "dirs.json"
    write_generated(4, path)
    r = runner.invoke(app, ["affordance", "directions", str(path), "--json", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(out.read_text())["direction"]
    assert d["peak_force_N"] is not None and 0 < d["peak_force_N"] <= release_force_budget()
    assert all(math.isfinite(x) for x in d["direction_world"])
    assert d["release_order"], "no mate released"
