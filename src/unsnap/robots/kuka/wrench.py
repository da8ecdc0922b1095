"""Flange wrench of an iiwa from its measured external joint torques.

tau_ext = J(q)^T w for the wrench w [N, N m] that the tool side applies to the flange, with J
the (6, 7) geometric Jacobian of the flange (linear rows first) expressed in the flange frame,
about the flange origin. We invert it with a damped pseudo-inverse,
w = (J J^T + lambda^2 I)^-1 J tau_ext, low-pass it (first order, exact discretisation), zero
force/torque magnitudes under a deadband (2 N, 0.5 N m by default), and, when the robot
controller already removes the gripper's weight (its load data), add that weight back so the
result is untared like the simulator's F/T reading (`ArmState.wrench_mount`).

The Jacobian comes from a kinematics-only MuJoCo model of the iiwa 14 built from the same
published kinematics as the simulator (`models/iiwa.py`).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from unsnap.geometry.se3 import F64, make_transform
from unsnap.models.iiwa import IIWA14, IiwaParams, add_iiwa
from unsnap.robots.ft import GRAVITY, ToolLoadCompensation
from unsnap.robots.kuka.config import WrenchEstimateConfig

N_JOINTS = 7


class IiwaKinematics:
    """Forward kinematics and the flange Jacobian of one iiwa, base frame = model world."""

    def __init__(self, params: IiwaParams = IIWA14):
        spec = mujoco.MjSpec()
        spec.compiler.degree = False
        spec.option.gravity = [0.0, 0.0, 0.0]
        add_iiwa(
            spec.worldbody,
            prefix="",
            pos=(0.0, 0.0, 0.0),
            quat=(1.0, 0.0, 0.0, 0.0),
            arm_index=0,
            n_arms=1,
            params=params,
        )
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)
        self._site = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "flange")
        self._jacp = np.zeros((3, self.model.nv))
        self._jacr = np.zeros((3, self.model.nv))
        self._J = np.zeros((6, N_JOINTS))

    def _update(self, q: ArrayLike) -> None:
        self.data.qpos[:N_JOINTS] = np.asarray(q, dtype=float)
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def T_base_flange(self, q: ArrayLike) -> F64:
        """(4, 4) flange pose in the base frame at joint positions q (7,) [rad]."""
        self._update(q)
        s = self.data.site(self._site)
        return make_transform(s.xmat.reshape(3, 3), s.xpos)

    def flange_jacobian(self, q: ArrayLike) -> tuple[F64, F64]:
        """((6, 7) Jacobian in the flange frame, (3, 3) R_base_flange) at q (7,) [rad].
        Rows: linear velocity of the flange origin, then angular velocity."""
        self._update(q)
        mujoco.mj_jacSite(self.model, self.data, self._jacp, self._jacr, self._site)
        R = self.data.site_xmat[self._site].reshape(3, 3)
        self._J[:3] = R.T @ self._jacp[:, :N_JOINTS]
        self._J[3:] = R.T @ self._jacr[:, :N_JOINTS]
        return self._J.copy(), R.copy()


_EYE6 = np.eye(6)


def wrench_from_torques(J: F64, tau: F64, damping: float = 0.0) -> F64:
    """w (6,) with J^T w closest to tau (7,): the damped pseudo-inverse of J^T applied to tau,
    (J J^T + damping^2 I)^-1 J tau."""
    A = J @ J.T
    if damping > 0:
        A += (damping * damping) * _EYE6
    return np.linalg.solve(A, J @ tau)


class ExternalWrenchEstimator:
    """Stateful estimator run once per FRI cycle of `dt` [s].

    R_world_base: (3, 3) orientation of the robot base in the world (gravity is world -z);
    only used to add the tool's weight back when the controller compensates it.
    """

    def __init__(
        self,
        config: WrenchEstimateConfig | None = None,
        *,
        dt: float,
        kinematics: IiwaKinematics | None = None,
        R_world_base: ArrayLike | None = None,
    ):
        self.config = config or WrenchEstimateConfig()
        self.kin = kinematics or IiwaKinematics()
        self.R_world_base = np.eye(3) if R_world_base is None else np.asarray(R_world_base, float)
        self.set_dt(dt)
        self.tool = ToolLoadCompensation(
            mass=self.config.tool_mass, com=np.asarray(self.config.tool_com, dtype=float)
        )
        self._weight_world = self.config.tool_mass * GRAVITY
        self._com = tuple(float(x) for x in self.config.tool_com)
        self._filtered: F64 | None = None
        self.last_raw = np.zeros(6)
        self.last_external = np.zeros(6)

    def set_dt(self, dt: float) -> None:
        """Cycle time [s]; the low-pass coefficient follows (exact first-order discretisation)."""
        self.alpha = 1.0 - math.exp(-2.0 * math.pi * self.config.cutoff_hz * dt)

    def reset(self) -> None:
        self._filtered = None

    def raw(self, q: ArrayLike, tau_ext: ArrayLike) -> tuple[F64, F64]:
        """(unfiltered external wrench (6,) in the flange frame, R_base_flange (3, 3))."""
        J, R = self.kin.flange_jacobian(q)
        tau = float(self.config.torque_sign) * np.asarray(tau_ext, dtype=float)
        return wrench_from_torques(J, tau, self.config.damping), R

    def update(self, q: ArrayLike, tau_ext: ArrayLike) -> F64:
        """One cycle: (6,) wrench the tool side applies to the flange, flange frame [N, N m]."""
        w, R = self.raw(q, tau_ext)
        self.last_raw = w
        if self._filtered is None:
            self._filtered = w.copy()
        else:
            self._filtered += self.alpha * (w - self._filtered)
        ext = self._filtered.copy()
        c = self.config
        f, m = ext[:3], ext[3:]
        if f @ f < c.deadband_force * c.deadband_force:
            ext[:3] = 0.0
        if m @ m < c.deadband_torque * c.deadband_torque:
            ext[3:] = 0.0
        self.last_external = ext
        if not (c.controller_load_compensated and c.tool_mass > 0):
            return ext
        # the tool's weight on the flange, flange frame (ToolLoadCompensation.weight_wrench,
        # written out: this runs every FRI cycle)
        fw = (self.R_world_base @ R).T @ self._weight_world
        cx, cy, cz = self._com
        out = ext.copy()
        out[0] += fw[0]
        out[1] += fw[1]
        out[2] += fw[2]
        out[3] += cy * fw[2] - cz * fw[1]
        out[4] += cz * fw[0] - cx * fw[2]
        out[5] += cx * fw[1] - cy * fw[0]
        return out

    def tool_weight_wrench(self, R_base_flange: ArrayLike) -> F64:
        """(6,) the tool's weight on the flange in the flange frame (reference version)."""
        return self.tool.weight_wrench(self.R_world_base @ np.asarray(R_base_flange, float))
