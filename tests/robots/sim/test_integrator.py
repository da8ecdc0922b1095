"""The cell's integrator: Euler, semi-implicit in the joint damping (cell.build_spec).

Every stiff velocity term of the cell is joint damping (the servos' and the fingers' kv are
moved into the joints), which MuJoCo's Euler integrates implicitly, as `implicit` does;
`implicit` adds only the derivative of the Coriolis and centripetal forces. So both must
follow the same fast joint motion to well within the servo's own tracking error."""

import mujoco
import numpy as np

from unsnap.robots.sim.sim import SimCell


def _far_move(integrator: mujoco.mjtIntegrator) -> np.ndarray:
    cell = SimCell()
    cell.model.opt.integrator = integrator
    arm = cell.arms["right"]
    q0 = arm.read_state().q
    arm.send_joint_command(q0 + np.radians([60, 40, -70, 50, 90, -60, 120]))
    cell.grippers["right"].move(0.0, 0.15, 100.0)  # the fingers close at full speed too
    qs = []
    for _ in range(150):  # 1.5 s: the joints run at their speed limits, then brake
        cell.run_for(0.01)
        qs.append(cell.data.qpos[: cell.model.nq].copy())
    return np.array(qs)


def test_the_cell_steps_with_euler():
    assert SimCell().model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert not SimCell().model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_EULERDAMP


def test_euler_follows_the_implicit_integrators_path_through_a_fast_move():
    euler = _far_move(mujoco.mjtIntegrator.mjINT_EULER)
    implicit = _far_move(mujoco.mjtIntegrator.mjINT_IMPLICIT)
    moved = np.abs(euler[-1] - euler[0]).max()
    assert moved > 1.0  # [rad] a far, fast move
    # 1e-4 rad is 0.1 mm at the 1 m reach, far inside the servo's tracking lag
    assert np.abs(euler - implicit).max() < 1e-4
