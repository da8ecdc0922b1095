"""The simulated Hand-E: grasp, lift, hold; the wrist F/T sensor weighs what it holds."""

import numpy as np
import pytest

from tests.robots.sim.helpers import solve_tcp
from unsnap.geometry.se3 import transform_inverse
from unsnap.models.hande import HANDE
from unsnap.robots.ft import ToolLoadCompensation
from unsnap.robots.sim.cell import CellConfig
from unsnap.robots.sim.sim import SimCell
from unsnap.robots.sim.specs import BodySpec, GeomSpec

BOX_MASS = 1.0  # [kg]
BOX_POS = np.array([-0.55, -0.30, 0.02])


def _cell():
    box = BodySpec(
        "box40",
        BOX_MASS,
        tuple(BOX_POS),
        (GeomSpec("box", (0.02, 0.02, 0.02), friction=(0.8, 0.005, 0.0001)),),
    )
    return SimCell(CellConfig(bodies=(box,), welds=()))


def _move(cell, arm, q, seconds):
    cell.arms[arm].send_joint_command(q)
    cell.run_for(seconds)


@pytest.mark.slow
def test_grasp_lift_hold_and_weigh_a_40mm_box():
    cell = _cell()
    arm, g = cell.arms["left"], cell.grippers["left"]
    down, x = [0, 0, -1], [1, 0, 0]
    q_above = solve_tcp(cell, "left", BOX_POS + [0, 0, 0.15], down, x)
    _move(cell, "left", q_above, 2.5)
    # Descend along a straight line (joint-space steps between nearby TCP poses).
    q = q_above
    for h in np.linspace(0.15, 0.005, 8)[1:]:
        q = solve_tcp(cell, "left", BOX_POS + [0, 0, h], down, x, q0=q)
        _move(cell, "left", q, 0.25)
    cell.run_for(0.5)
    assert np.linalg.norm(cell.body_pose("box40")[0] - BOX_POS) < 2e-3  # not bumped

    # Tare for the gripper alone, at rest, before it touches the box.
    comp = ToolLoadCompensation(HANDE.total_mass, HANDE.center_of_mass)
    R = cell.T_world_site(arm.ft_site)[:3, :3]
    tare_samples = [arm.read_state().wrench_mount for _ in range(1)]
    comp.tare(np.mean(tare_samples, axis=0), R)

    g.move(0.0, 0.05, 80.0)
    cell.run_for(1.0)
    st = g.read_state()
    # Stopped on the box; the pads are compliant (rubber-like), about 1.6 mm each at 80 N.
    assert st.object_detected and 0.035 < st.width < 0.040

    _move(cell, "left", q_above, 2.0)
    box_z = cell.body_pose("box40")[0][2]
    assert box_z > BOX_POS[2] + 0.12  # lifted with the gripper

    def box_in_tcp():
        T = transform_inverse(cell.T_world_site(arm.tcp_site)) @ cell.T_world_body("box40")
        return T[:3, 3]

    p0 = box_in_tcp()
    forces = []
    for _ in range(20):  # 2 s
        cell.run_for(0.1)
        s = arm.read_state()
        R = cell.T_world_site(arm.ft_site)[:3, :3]
        forces.append(comp.external_wrench_world(s.wrench_mount, R)[:3])
    slip = np.linalg.norm(box_in_tcp() - p0)
    assert slip < 0.002, f"box slipped {slip * 1000:.2f} mm in 2 s"
    f = np.mean(forces, axis=0)
    weight = BOX_MASS * 9.81
    # The box pulls the gripper down with its weight: -z in the world, within 5 %.
    assert f[2] == pytest.approx(-weight, rel=0.05)
    assert np.linalg.norm(f[:2]) < 0.05 * weight


def test_gripper_clips_out_of_range_commands_and_refuses_nan():
    cell = _cell()
    g = cell.grippers["right"]
    r = g.move(0.08, 1.0, 500.0)
    assert r.clipped and r.width == pytest.approx(0.05) and r.force == pytest.approx(130.0)
    r = g.move(float("nan"), 0.1, 50.0)
    assert "non-finite" in r.reason
    assert g.read_state().target_width == pytest.approx(0.05)


def test_gripper_closes_fully_on_nothing_and_reports_no_object():
    cell = _cell()
    g = cell.grippers["right"]
    g.move(0.0, 0.15, 50.0)
    cell.run_for(0.8)
    st = g.read_state()
    assert st.width < 1e-3 and not st.object_detected and not st.moving
