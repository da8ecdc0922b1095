"""Physics check of planned grasps in MuJoCo: the top 20 candidates on four different parts
hold through a lift and a shake; the rig itself detects grasps that cannot hold."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from unsnap.affordance.grasp_physics import GraspRig, PhysicsCheckConfig, hold_fraction
from unsnap.affordance.grasp_primitives import primitive, rounded_box
from unsnap.affordance.grasps import plan_grasps
from unsnap.geometry.se3 import make_transform


def wedge(half_base: float = 0.02, height: float = 0.0168, length: float = 0.04) -> trimesh.Trimesh:
    """A prism along y with a triangular cross-section, 50 deg flanks: only its end faces
    are antipodal for the planner's friction."""
    pts = [(sx * half_base, y, 0.0) for sx in (-1, 1) for y in (-length / 2, length / 2)]
    pts += [(0.0, y, height) for y in (-length / 2, length / 2)]
    return trimesh.Trimesh(np.array(pts)).convex_hull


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


def test_rig_drops_a_heavy_part_with_slippery_pads():
    mesh = primitive("box:0.04,0.035,0.1")
    grasps = plan_grasps(mesh)
    cfg = PhysicsCheckConfig(
        pad_friction=(0.05, 0.0, 0.0), density=8000.0, grip_force=20.0, shake_time=0.3
    )
    trial = GraspRig(mesh, config=cfg).trial(grasps.T_part_gripper[0], float(grasps.opening[0]))
    assert not trial.held
    assert trial.slip_position > cfg.max_slip


def test_rig_reports_a_grasp_that_misses_the_part():
    mesh = primitive("box:0.04,0.035,0.1")
    T = make_transform(p=(0.3, 0.0, 0.0))  # far beside the part
    trial = GraspRig(mesh, config=PhysicsCheckConfig(shake_time=0.2)).trial(T, 0.04)
    assert not trial.held and "pads" in trial.reason


def test_rig_holds_the_best_box_grasp_and_reports_small_slip():
    mesh = primitive("box:0.04,0.035,0.1")
    grasps = plan_grasps(mesh)
    rig = GraspRig(mesh, config=PhysicsCheckConfig(shake_time=0.5))
    trial = rig.trial(grasps.T_part_gripper[0], float(grasps.opening[0]))
    assert trial.held, trial.reason
    assert trial.slip_position < 0.005 and trial.slip_angle < np.radians(2)
    # the part really rose with the gripper
    assert rig.data.xpos[rig._part_body][2] > 0.5 + 0.5 * rig.config.lift_height
    assert isinstance(mesh, trimesh.Trimesh)


def test_rig_refuses_a_non_convex_part():
    from unsnap.errors import MeshError

    u = trimesh.boolean.difference(
        [
            primitive("box:0.06,0.04,0.04"),
            trimesh.creation.box((0.03, 0.05, 0.03)).apply_translation((0, 0, 0.01)),
        ],
        engine="manifold",
    )
    with pytest.raises(MeshError, match="convex hull"):
        GraspRig(u)
    GraspRig(u, allow_convex_hull=True)
