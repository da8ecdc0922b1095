"""Test-only helpers: a joint-space solve for a TCP pose by least squares on MuJoCo's
forward kinematics (the control module has the real IK; these tests must not depend on it)."""

from __future__ import annotations

import mujoco
import numpy as np
from scipy.optimize import least_squares

from unsnap.robots.sim.sim import SimCell


def solve_tcp(cell: SimCell, arm: str, pos, z_axis, x_axis=None, q0=None) -> np.ndarray:
    m = cell.model
    d = mujoco.MjData(m)
    d.qpos[:] = cell.data.qpos
    a = cell.arms[arm]
    adr = a._qadr
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, a.tcp_site)
    z = np.asarray(z_axis, float) / np.linalg.norm(z_axis)

    def res(q):
        d.qpos[adr] = q
        mujoco.mj_kinematics(m, d)
        R = d.site_xmat[sid].reshape(3, 3)
        r = [d.site_xpos[sid] - pos, 0.3 * (R[:, 2] - z)]
        if x_axis is not None:
            r.append(0.3 * (R[:, 0] - np.asarray(x_axis, float)))
        return np.concatenate(r)

    lim = a.limits
    start = a.joint_positions() if q0 is None else np.asarray(q0, float)
    sol = least_squares(res, start, bounds=(lim.lower + 0.05, lim.upper - 0.05))
    if np.abs(sol.fun).max() > 1e-4:
        raise RuntimeError(f"no TCP solution for {pos}: residual {np.abs(sol.fun).max()}")
    return sol.x
