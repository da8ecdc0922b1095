"""The iiwa 14 model against its published kinematics and limits."""

import mujoco
import numpy as np
import pytest

from unsnap.models.iiwa import IIWA14
from unsnap.robots.sim.cell import CellConfig, build_model
from unsnap.robots.sim.sim import SimCell


@pytest.fixture(scope="module")
def model():
    return build_model(CellConfig())


@pytest.mark.parametrize("arm", ["left", "right"])
def test_flange_at_zero_configuration_is_1306_mm_along_base_z(model, arm):
    d = mujoco.MjData(model)  # qpos0 is the zero configuration
    mujoco.mj_kinematics(model, d)
    base = d.body(f"{arm}/link0")
    flange = d.site(f"{arm}/flange")
    R_world_base = base.xmat.reshape(3, 3)
    p_base_flange = R_world_base.T @ (flange.xpos - base.xpos)
    np.testing.assert_allclose(p_base_flange, [0.0, 0.0, 1.306], atol=1e-9)
    # The flange frame is the base frame shifted up: no rotation at q = 0.
    np.testing.assert_allclose(flange.xmat.reshape(3, 3), R_world_base, atol=1e-9)


def test_link_offsets_are_the_published_ones(model):
    d = mujoco.MjData(model)
    mujoco.mj_kinematics(model, d)
    z = {name: d.body(f"left/{name}").xpos[2] for name in ("link2", "link4", "link6")}
    assert z["link2"] == pytest.approx(0.36)
    assert z["link4"] - z["link2"] == pytest.approx(0.42)
    assert z["link6"] - z["link4"] == pytest.approx(0.40)


@pytest.mark.parametrize("arm", ["left", "right"])
def test_joint_and_speed_limits_are_published(model, arm):
    deg = [170, 120, 170, 120, 170, 120, 175]
    speed = [85, 85, 100, 75, 130, 135, 135]
    torque = [320, 320, 176, 176, 110, 40, 40]
    for k in range(7):
        jid = model.joint(f"{arm}/A{k + 1}").id
        np.testing.assert_allclose(np.degrees(model.jnt_range[jid]), [-deg[k], deg[k]])
        aid = model.actuator(f"{arm}/A{k + 1}").id
        np.testing.assert_allclose(model.actuator_forcerange[aid], [-torque[k], torque[k]])
    lim = SimCell().arms[arm].limits
    np.testing.assert_allclose(np.degrees(lim.velocity), speed)
    np.testing.assert_allclose(np.degrees(lim.upper), deg)
    assert IIWA14.flange_height == pytest.approx(1.306)


def test_no_self_collision_at_home_and_zero():
    cell = SimCell()
    cell.run_for(0.05)
    names = lambda c: {  # noqa: E731
        mujoco.mj_id2name(cell.model, mujoco.mjtObj.mjOBJ_GEOM, c.geom1),
        mujoco.mj_id2name(cell.model, mujoco.mjtObj.mjOBJ_GEOM, c.geom2),
    }
    arm_contacts = [
        names(c)
        for c in cell.data.contact[: cell.data.ncon]
        if any(n.startswith(("left/", "right/")) for n in names(c))
    ]
    assert arm_contacts == []
    d = mujoco.MjData(cell.model)
    mujoco.mj_forward(cell.model, d)  # all joints at zero: arms straight up
    assert all(
        not any(n.startswith(("left/", "right/")) for n in names(c)) for c in d.contact[: d.ncon]
    )
