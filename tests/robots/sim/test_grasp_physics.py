"""Physics check of planned grasps in MuJoCo: the top 20 candidates on several parts hold
through a lift and the shake; the rig's gripper is the session's; a non-convex part is
shaken as its convex decomposition, on which a grasp in its hollow holds; the rig detects
grasps that cannot hold; the squeeze alone turns an ellipsoid held off its long axis (why
curved grasps fail), not one held off its short axis."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
import trimesh

from unsnap.affordance.grasp_decomposition import convex_pieces, is_convex_enough
from unsnap.affordance.grasp_primitives import primitive, rounded_box
from unsnap.affordance.grasps import plan_grasps
from unsnap.geometry.se3 import make_transform
from unsnap.robots.sim.grasp_physics import GraspRig, PhysicsCheckConfig, hold_fraction


def wedge(half_base: float = 0.02, height: float = 0.0168, length: float = 0.04) -> trimesh.Trimesh:
    """A prism along y with a triangular cross-section, 50 deg flanks: only its end faces
    are antipodal for the planner's friction."""
    pts = [(sx * half_base, y, 0.0) for sx in (-1, 1) for y in (-length / 2, length / 2)]
    pts += [(0.0, y, height) for y in (-length / 2, length / 2)]
    return trimesh.Trimesh(np.array(pts)).convex_hull


def u_block() -> trimesh.Trimesh:
    """A 60 x 40 x 40 mm block with a 30 mm slot through it from the top (10 mm floor): two
    15 mm walls; its hull fills the slot."""
    block = trimesh.creation.box((0.06, 0.04, 0.04))
    slot = trimesh.creation.box((0.03, 0.06, 0.04)).apply_translation((0, 0, 0.01))
    return trimesh.boolean.difference([block, slot], engine="manifold")


PARTS = {
    "box": lambda: primitive("box:0.04,0.035,0.1"),
    "cylinder": lambda: primitive("cylinder:0.02,0.1"),
    "sphere": lambda: primitive("sphere:0.021"),
    "plate": lambda: primitive("plate:0.12,0.08,0.004"),
    "rounded": lambda: rounded_box((0.045, 0.03, 0.07), faces=2000, roundness=0.5),
    "wedge": lambda: wedge(),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(PARTS))
def test_top_20_grasps_hold_through_lift_and_shake(name):
    mesh = PARTS[name]()
    grasps = plan_grasps(mesh)
    fraction, trials = hold_fraction(mesh, grasps, top=20)
    assert len(trials) == 20
    print(
        f"{name}: {fraction:.0%} held, worst slip {max(t.slip_position for t in trials) * 1e3:.1f} mm"
    )
    assert fraction >= 0.9, [t.reason for t in trials if not t.held]


def test_rig_gripper_is_the_sessions():
    # the cell the session drives, compiled as the session compiles it
    from unsnap.robots.sim.cell import CellConfig, build_model

    cell = build_model(CellConfig())
    rig = GraspRig(primitive("box:0.04,0.035,0.1")).model
    prefix = CellConfig().arms[0].prefix

    def get(m, kind, name, attr):
        i = mujoco.mj_name2id(m, kind, name)
        assert i >= 0, name
        return np.array(getattr(m, attr)[i], dtype=float)

    J, G, A = mujoco.mjtObj.mjOBJ_JOINT, mujoco.mjtObj.mjOBJ_GEOM, mujoco.mjtObj.mjOBJ_ACTUATOR
    for side in ("left", "right"):
        j, g = f"finger_{side}", f"finger_{side}_col"
        for attr in ("jnt_range", "jnt_solref", "jnt_solimp"):
            np.testing.assert_allclose(get(rig, J, j, attr), get(cell, J, prefix + j, attr))
        dof_r = rig.jnt_dofadr[mujoco.mj_name2id(rig, J, j)]
        dof_c = cell.jnt_dofadr[mujoco.mj_name2id(cell, J, prefix + j)]
        for attr in ("dof_damping", "dof_armature"):
            np.testing.assert_allclose(getattr(rig, attr)[dof_r], getattr(cell, attr)[dof_c])
        for attr in ("geom_size", "geom_friction", "geom_solref", "geom_solimp", "geom_priority"):
            np.testing.assert_allclose(get(rig, G, g, attr), get(cell, G, prefix + g, attr))
        for attr in ("actuator_gainprm", "actuator_biasprm"):
            np.testing.assert_allclose(get(rig, A, j, attr), get(cell, A, prefix + j, attr))
    # and it squeezes with the session's grip force
    from unsnap.teleop.session_config import SessionConfig

    cfg = PhysicsCheckConfig()
    assert (cfg.grip_force, cfg.grip_speed) == (
        SessionConfig().grip_force,
        SessionConfig().grip_speed,
    )
    f = get(rig, A, "finger_left", "actuator_forcerange")
    np.testing.assert_allclose(f, [-cfg.grip_force, cfg.grip_force])


def test_rig_drops_a_heavy_part_with_slippery_pads():
    mesh = primitive("box:0.04,0.035,0.1")
    grasps = plan_grasps(mesh)
    cfg = PhysicsCheckConfig(
        pad_friction=(0.05, 0.0, 0.0), density=8000.0, grip_force=20.0, shake_cycles=1
    )
    trial = GraspRig(mesh, config=cfg).trial(grasps.T_part_gripper[0], float(grasps.opening[0]))
    assert not trial.held
    assert trial.slip_position > cfg.max_slip


def test_rig_reports_a_grasp_that_misses_the_part():
    mesh = primitive("box:0.04,0.035,0.1")
    T = make_transform(p=(0.3, 0.0, 0.0))  # far beside the part
    trial = GraspRig(mesh, config=PhysicsCheckConfig(shake_cycles=0)).trial(T, 0.04)
    assert not trial.held and "pads" in trial.reason


def test_rig_holds_the_best_box_grasp_and_reports_small_slip():
    mesh = primitive("box:0.04,0.035,0.1")
    grasps = plan_grasps(mesh)
    rig = GraspRig(mesh, config=PhysicsCheckConfig(shake_cycles=1))
    trial = rig.trial(grasps.T_part_gripper[0], float(grasps.opening[0]))
    assert trial.held, trial.reason
    assert trial.slip_position < 0.002 and trial.slip_angle < np.radians(2)
    assert trial.finger_drift < 0.002
    # the part really rose with the gripper
    assert rig.part_position[2] > 0.5 + 0.5 * rig.config.lift_height


def test_the_squeeze_turns_an_ellipsoid_toward_its_narrowest_width_without_any_shake():
    # why curved grasps fail: two flat pads squeezing a curved part turn it until its width
    # across them is at a local minimum (the pads do work closing); the shake is not needed
    from unsnap.affordance.grasp_config import GraspPlannerConfig
    from unsnap.affordance.grasp_shapes import ellipsoid

    part = ellipsoid((0.040, 0.032, 0.026))
    gs = plan_grasps(part, config=GraspPlannerConfig(max_candidates=2000)).unique()
    x = gs.T_part_gripper[:, :3, 0]

    def off_axis(k: int, near: np.ndarray) -> int:
        """The grasp closing within 12 deg of part axis k, farthest from it."""
        off = np.degrees(np.arccos(np.clip(np.abs(x[:, k]), 0.0, 1.0)))
        cand = np.flatnonzero(near & (off < 12.0))
        return int(cand[np.argmax(off[cand])])

    long_axis = off_axis(0, gs.width > 0.038)  # 8.8 deg off when measured
    short_axis = off_axis(2, gs.width < 0.027)  # 6.1 deg off
    still = PhysicsCheckConfig(shake_acceleration=0.0, shake_angular_acceleration=0.0)
    rig = GraspRig(part, config=still)
    turned = rig.trial(gs.T_part_gripper[long_axis], float(gs.opening[long_axis]))
    stays = rig.trial(gs.T_part_gripper[short_axis], float(gs.opening[short_axis]))
    assert not turned.held and turned.slip_angle > np.radians(20), turned.reason
    assert stays.held and stays.slip_angle < np.radians(5), stays.reason
    assert turned.slip_position < 0.001  # it turns in place, it does not slide out


def test_non_convex_part_is_shaken_as_its_decomposition(tmp_path):
    u = u_block()
    assert not is_convex_enough(u)
    pieces = convex_pieces(u, cache_dir=tmp_path)
    assert len(pieces) >= 3  # floor and two walls at least
    assert all(is_convex_enough(p) for p in pieces)
    volume = sum(p.volume for p in pieces)
    assert abs(volume - u.volume) < 0.05 * u.volume  # the hull is 40 % larger
    assert len(list(tmp_path.glob("decomp-*.npz"))) == 1
    again = convex_pieces(u, cache_dir=tmp_path)
    assert [len(p.faces) for p in again] == [len(p.faces) for p in pieces]

    # a pinch of one wall with a finger inside the slot: holds on the real shape; on the
    # hull that finger starts inside the (filled) slot and closes through it
    gs = plan_grasps(u).unique()
    mid = gs.contacts.mean(axis=1)
    wall = np.flatnonzero(
        (np.abs(gs.width - 0.015) < 1e-3)
        & (np.abs(np.abs(mid[:, 0]) - 0.0225) < 1e-3)
        & (gs.T_part_gripper[:, 2, 2] < -0.9)  # from above, into the slot
    )
    assert len(wall) > 0
    i = int(wall[0])
    cfg = PhysicsCheckConfig(shake_cycles=1)
    real = GraspRig(u, config=cfg, cache_dir=tmp_path).trial(gs.T_part_gripper[i], gs.opening[i])
    assert real.held, real.reason
    hull = GraspRig(u, config=cfg, allow_convex_hull=True)
    assert len(hull.pieces) == 1
    on_hull = hull.trial(gs.T_part_gripper[i], float(gs.opening[i]))
    assert not on_hull.held and "pads" in on_hull.reason


def test_cli_shakes_a_non_convex_part_and_writes_the_results(tmp_path):
    import json

    import typer
    from typer.testing import CliRunner

    from unsnap.affordance.grasp_cli import grasps

    app = typer.Typer()
    app.command("grasps")(grasps)
    app.callback()(lambda: None)
    mesh = tmp_path / "u.stl"
    u_block().export(mesh)
    out = tmp_path / "g.json"
    args = ["grasps", str(mesh), "--physics", "2", "--out", str(out), "--top", "0"]
    r = CliRunner().invoke(app, [*args, "--cache-dir", str(tmp_path / "cache")])
    assert r.exit_code == 0, r.output
    flat = " ".join(r.output.split())
    assert "physics: 2/2 held" in flat and "convex decomposition" in flat, flat
    assert len(list((tmp_path / "cache").glob("decomp-*.npz"))) == 1  # beside the grasps
    doc = json.loads(out.read_text())
    physics = doc["meta"]["physics"]
    assert physics["shape"] == "convex decomposition" and physics["held_fraction"] == 1.0
    assert [t["held"] for t in physics["trials"]] == [True, True]


@pytest.mark.slow
def test_thin_walls_get_a_finer_decomposition():
    from unsnap.affordance.grasp_decomposition import MAX_VOLUME_EXCESS, volume_excess

    # a 120 x 80 x 40 mm tray with 3 mm walls: its hull is 5.3 times its volume; the coarse
    # rung fattens the walls by 11 %, so the finer one must be taken
    outer = trimesh.creation.box((0.12, 0.08, 0.04))
    inner = trimesh.creation.box((0.114, 0.074, 0.04)).apply_translation((0, 0, 0.003))
    tray = trimesh.boolean.difference([outer, inner], engine="manifold")
    pieces = convex_pieces(tray)
    assert volume_excess(tray, pieces) <= MAX_VOLUME_EXCESS
    assert len(pieces) > 16  # more than the coarse rung allows
