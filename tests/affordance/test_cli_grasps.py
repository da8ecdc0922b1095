"""`unsnap affordance grasps`: it plans, prints and writes; bad input, a part it cannot
grasp and a part the physics check cannot shake each give a reason and a non-zero exit."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
import typer
from typer.testing import CliRunner

from unsnap.affordance.grasp_cli import grasps
from unsnap.affordance.grasps import GraspSet

app = typer.Typer()
app.command("grasps")(grasps)
app.callback()(lambda: None)
runner = CliRunner()


def _flat(text: str) -> str:
    return " ".join(text.split())


def _no_planning(*args, **kwargs):
    pytest.fail("the planner ran: the bad input should have been refused before it")


def _two_boxes(path):
    """A watertight L of two boxes: not convex (its hull is 17 % larger)."""
    a = trimesh.creation.box(extents=[0.03, 0.03, 0.06])
    b = trimesh.creation.box(extents=[0.03, 0.03, 0.03])
    b.apply_translation([0.03, 0.0, -0.015])
    trimesh.util.concatenate([a, b]).export(path)
    return path


def test_plans_prints_and_writes(tmp_path):
    out = tmp_path / "g.npz"
    r = runner.invoke(
        app, ["grasps", "box:0.04,0.035,0.1", "--out", str(out), "--no-cache", "--top", "3"]
    )
    assert r.exit_code == 0, r.output
    assert "grasps on primitive" in r.output and "planning" in r.output
    assert len(GraspSet.load(out)) > 0
    r = runner.invoke(app, ["grasps", "--help"])
    assert r.exit_code == 0 and "Example: unsnap affordance grasps" in r.output
    cfg = tmp_path / "c.yaml"
    cfg.write_text("grasps:\n  rotation_steps: 0\n")
    r = runner.invoke(app, ["grasps", "sphere:0.02", "--config", str(cfg), "--no-cache"])
    assert r.exit_code == 2 and "rotation_steps" in r.output


@pytest.mark.parametrize(
    "content",
    [
        b"",
        b"hello, not a mesh\n",
        b"solid x\n",
        bytes(np.random.default_rng(0).integers(0, 256, 500, dtype=np.uint8)),
    ],
    ids=["empty", "text", "stl-header-only", "garbage"],
)
@pytest.mark.parametrize("suffix", [".stl", ".obj", ".ply"])
def test_a_mesh_file_without_a_mesh_is_named(tmp_path, content, suffix):
    f = tmp_path / f"part{suffix}"
    f.write_bytes(content)
    r = runner.invoke(app, ["grasps", str(f), "--no-cache"])
    assert r.exit_code == 2, r.output
    flat = _flat(r.output)
    assert f"part{suffix}" in flat, flat
    assert "holds no triangle mesh" in flat or "cannot read mesh file" in flat, flat
    assert r.exception is None or isinstance(r.exception, SystemExit)


def test_a_missing_mesh_file_and_a_file_of_another_kind_are_named(tmp_path):
    r = runner.invoke(app, ["grasps", str(tmp_path / "nope.stl"), "--no-cache"])
    assert r.exit_code == 2 and "does not exist" in _flat(r.output)
    other = tmp_path / "cover.step"
    other.write_text("ISO-10303-21;")
    r = runner.invoke(app, ["grasps", str(other), "--no-cache"])
    assert r.exit_code == 2
    assert "cover.step" in _flat(r.output) and ".stl, .obj" in _flat(r.output)


def test_an_unknown_part_lists_the_parts():
    r = runner.invoke(app, ["grasps", "nope", "--no-cache"])
    assert r.exit_code == 2, r.output
    assert "no part 'nope'" in r.output and "front_cover" in r.output


@pytest.mark.parametrize(
    ("spec", "says"),
    [
        ("sphere:nan", "size 1: nan m is outside the allowed range (0, 10) m"),
        ("box:0.04,inf,0.1", "size 2: inf m is outside the allowed range (0, 10) m"),
        ("box:-1,2,3", "size 1: -1 m is outside the allowed range (0, 10) m"),
        ("box:0.04,0.05,abc", "size 3: expected a number, got 'abc'"),
        ("cylinder:0.02", "cylinder needs 2 sizes, got 1"),
    ],
)
def test_a_bad_primitive_size_is_named(spec, says, monkeypatch):
    monkeypatch.setattr("unsnap.affordance.grasps.GraspPlanner.plan", _no_planning)
    r = runner.invoke(app, ["grasps", spec, "--no-cache"])
    assert r.exit_code == 2, r.output
    assert says in _flat(r.output) and spec in _flat(r.output)


def test_out_under_a_file_or_of_another_kind_is_refused_before_planning(tmp_path, monkeypatch):
    monkeypatch.setattr("unsnap.affordance.grasps.GraspPlanner.plan", _no_planning)
    blocker = tmp_path / "notes"
    blocker.write_text("a file")
    r = runner.invoke(app, ["grasps", "box:0.04,0.035,0.1", "--out", str(blocker / "g.json")])
    assert r.exit_code == 2, r.output
    assert "--out" in r.output and "is a file, not a folder" in _flat(r.output)
    r = runner.invoke(app, ["grasps", "box:0.04,0.035,0.1", "--out", str(tmp_path / "g.csv")])
    assert r.exit_code == 2 and "must end in .json or .npz" in _flat(r.output)


@pytest.mark.parametrize(
    ("part", "says"),
    [
        ("box:0.06,0.07,0.08", "too wide for the Hand-E: 60.0 mm at its narrowest"),
        ("box:0.0001,0.0001,0.0001", "(0.1 x 0.1 x 0.1 mm) is smaller than the finger pads"),
        ("triangle", "not a closed surface"),
        ("box:0.06,0.06,0.01 --table", "collide with the table (try --no-table)"),
    ],
)
def test_no_grasps_says_why_and_exits_1(tmp_path, part, says):
    if part == "triangle":
        part = str(tmp_path / "tri.stl")
        trimesh.Trimesh([[0, 0, 0], [0.03, 0, 0], [0, 0.03, 0]], [[0, 1, 2]]).export(part)
    out = tmp_path / "g.json"
    r = runner.invoke(app, ["grasps", *part.split(), "--no-cache", "--out", str(out)])
    assert r.exit_code == 1, r.output
    assert "no grasps" in r.output and says in _flat(r.output), _flat(r.output)
    assert not out.exists()


def test_physics_on_an_open_mesh_is_refused_before_planning(tmp_path, monkeypatch):
    # a closed non-convex part is shaken as its convex decomposition (test_grasp_physics);
    # an open one has no inside to decompose
    monkeypatch.setattr("unsnap.affordance.grasps.GraspPlanner.plan", _no_planning)
    box = trimesh.creation.box(extents=[0.03, 0.03, 0.06])
    box.update_faces(np.arange(len(box.faces)) > 1)  # one side left open
    mesh = tmp_path / "open.stl"
    box.export(mesh)
    r = runner.invoke(app, ["grasps", str(mesh), "--physics", "2", "--no-cache"])
    assert r.exit_code == 2, r.output
    flat = _flat(r.output)
    assert "--physics" in flat and "open.stl is not a closed surface" in flat
    assert "--convex-hull" in flat and "Traceback" not in r.output


def test_out_is_written_before_the_shake(tmp_path, monkeypatch):
    out = tmp_path / "g.json"
    seen = {}

    def shake(mesh, gs, *, top, allow_convex_hull):
        seen["out_written"] = out.exists()
        seen["allow_convex_hull"] = allow_convex_hull
        raise KeyboardInterrupt  # the user gives up during the long shake

    monkeypatch.setattr("unsnap.robots.sim.grasp_physics.hold_fraction", shake)
    mesh = _two_boxes(tmp_path / "ell.stl")
    args = ["grasps", str(mesh), "--physics", "2", "--convex-hull", "--out", str(out)]
    runner.invoke(app, [*args, "--no-cache", "--top", "0"])
    assert seen == {"out_written": True, "allow_convex_hull": True}
    assert len(GraspSet.load(out)) > 0


def test_physics_with_convex_hull_shakes_a_non_convex_part(tmp_path):
    mesh = _two_boxes(tmp_path / "ell.stl")
    r = runner.invoke(
        app, ["grasps", str(mesh), "--physics", "1", "--convex-hull", "--no-cache", "--top", "0"]
    )
    assert r.exit_code == 0, r.output
    assert "physics: 1/1 held" in r.output or "physics: 0/1 held" in r.output


def test_no_grasps_names_the_pad_patch_or_the_hold_filter():
    from unsnap.affordance.grasp_cli import why_no_grasps
    from unsnap.affordance.grasp_shapes import ellipsoid
    from unsnap.affordance.grasps import GraspPlannerConfig, plan_grasps
    from unsnap.models.hande import HANDE

    part = ellipsoid()
    for cfg, says in (
        (GraspPlannerConfig(min_hold_probability=1.0), "none is predicted to hold"),
        (GraspPlannerConfig(min_patch_radius=0.02), "at none do both finger pads meet"),
    ):
        counts = plan_grasps(part, config=cfg).meta["counts"]
        assert counts["pairs"] == 0 < counts["antipodal_pairs"], counts
        why = why_no_grasps(part, counts, config=cfg, gripper=HANDE, table=False, others=0)
        assert says in why, why
