"""Kinematics of ONE arm with its gripper, on a MuJoCo model of its own.

The model is built from the same `add_iiwa` / `add_hande` code as the simulated cell, into
a fresh MjSpec with the finger joints removed (nq = nv = 7), so the IK never reads or writes
the simulator's state (DESIGN §1) and works the same against hardware. Frames: the base
stands at `T_world_base`; sites "tcp" (grasp centre) and "ft" (gripper mount / wrist
sensor) are those of the cell.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from unsnap.geometry.se3 import F64, make_transform, matrix_to_quat
from unsnap.models.hande_spec import add_hande
from unsnap.models.iiwa import IIWA14, IiwaParams, add_iiwa, yaw_quat
from unsnap.robots.base import ArmLimits


def T_world_base_from_mount(base_pos: tuple[float, float, float], base_yaw: float) -> F64:
    """(4, 4) base pose of an arm standing at `base_pos` [m] turned `base_yaw` [rad] about z
    (the fields of `robots.cell.ArmMount`)."""
    c, s = math.cos(base_yaw), math.sin(base_yaw)
    return make_transform(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), base_pos)


def build_arm_model(T_world_base: ArrayLike, params: IiwaParams = IIWA14) -> mujoco.MjModel:
    """Compile the kinematic model: one iiwa at `T_world_base` (4, 4) with a Hand-E."""
    T = np.asarray(T_world_base, dtype=float)
    spec = mujoco.MjSpec()
    spec.modelname = "unsnap_arm_kinematics"
    spec.compiler.degree = False
    yaw = math.atan2(T[1, 0], T[0, 0])
    upright = np.allclose(T[:3, :3], T_world_base_from_mount((0, 0, 0), yaw)[:3, :3], atol=1e-9)
    quat = yaw_quat(yaw) if upright else tuple(matrix_to_quat(T[:3, :3]))
    flange = add_iiwa(
        spec.worldbody,
        prefix="",
        pos=(float(T[0, 3]), float(T[1, 3]), float(T[2, 3])),
        quat=quat,
        arm_index=0,
        n_arms=1,
        params=params,
    )
    add_hande(flange, prefix="", arm_index=0, n_arms=1)
    for j in list(spec.joints):
        if j.name.startswith("finger"):
            spec.delete(j)
    return spec.compile()


class ArmKinematics:
    """Forward kinematics and the TCP Jacobian of one arm.

    `update(q)` sets the joints (7,) [rad] and recomputes; then `T_world_tcp()`,
    `T_world_ft()` and `jacobian_into(J)` read the result. The Jacobian is (6, 7): rows
    (linear [m/rad], angular [rad/rad]) of the TCP in the world frame.
    """

    def __init__(self, T_world_base: ArrayLike, params: IiwaParams = IIWA14):
        self.T_world_base = np.array(T_world_base, dtype=float)
        self.params = params
        self.model = build_arm_model(self.T_world_base, params)
        self.data = mujoco.MjData(self.model)
        self.limits: ArmLimits = params.limits()
        self.n = int(self.model.nv)
        self._tcp = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "tcp")
        self._ft = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, "ft")
        self._jp = np.zeros((3, self.n))
        self._jr = np.zeros((3, self.n))
        self._bind()
        self._q_last: list[float] | None = None

    def _bind(self) -> None:
        # Views into the MjData buffers (fixed for the data's life): reading them per tick
        # costs less than `data.site_xpos[i]` each time.
        self._qpos = self.data.qpos
        self._tcp_pos = self.data.site_xpos[self._tcp]
        self._tcp_rot = self.data.site_xmat[self._tcp].reshape(3, 3)

    def __setstate__(self, state: dict) -> None:
        # A copy (deepcopy, pickle) copies the views as arrays of their own: view the
        # copy's own data again.
        self.__dict__.update(state)
        self._bind()

    def update(self, q: ArrayLike) -> None:
        """Set the joints (7,) [rad] and recompute; nothing is recomputed when q equals the
        joints of the last update (the controller's shortfall check and the next tick's IK
        step both ask for the same q)."""
        ql = q.tolist() if type(q) is np.ndarray else np.asarray(q, dtype=float).tolist()
        if ql == self._q_last:
            return
        self._qpos[:] = q
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)
        self._q_last = ql

    @property
    def tcp_position_view(self) -> F64:
        """(3,) the TCP position [m] at the last `update`, a view (no copy): do not write."""
        return self._tcp_pos

    @property
    def tcp_rotation_view(self) -> F64:
        """(3, 3) the TCP rotation at the last `update`, a view (no copy): do not write."""
        return self._tcp_rot

    def tcp_position(self) -> F64:
        return self.data.site_xpos[self._tcp].copy()

    def tcp_rotation(self) -> F64:
        return self.data.site_xmat[self._tcp].reshape(3, 3).copy()

    def T_world_tcp(self) -> F64:
        return make_transform(self.tcp_rotation(), self.tcp_position())

    def T_world_ft(self) -> F64:
        return make_transform(
            self.data.site_xmat[self._ft].reshape(3, 3), self.data.site_xpos[self._ft]
        )

    def jacobian_into(self, J: F64) -> None:
        """Fill J (6, 7) with the TCP Jacobian at the last `update`."""
        if J.flags.c_contiguous:  # row blocks of a C-ordered (6, n) array are contiguous
            mujoco.mj_jacSite(self.model, self.data, J[:3], J[3:], self._tcp)
        else:
            mujoco.mj_jacSite(self.model, self.data, self._jp, self._jr, self._tcp)
            J[:3] = self._jp
            J[3:] = self._jr

    def jacobian_rows_into(self, jp: F64, jr: F64) -> None:
        """Fill jp (3, 7) [m/rad] and jr (3, 7) [rad/rad], C-contiguous, with the linear
        and angular rows of the TCP Jacobian at the last `update`."""
        mujoco.mj_jacSite(self.model, self.data, jp, jr, self._tcp)

    def fk(self, q: ArrayLike) -> F64:
        """(4, 4) T_world_tcp at joints q (7,) [rad]."""
        self.update(q)
        return self.T_world_tcp()
