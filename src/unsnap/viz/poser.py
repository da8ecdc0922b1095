"""Body poses of the drawn cell from joint angles and part poses, through the cell model's
kinematics on the viewer's own `MjData`: the viewer never reads the simulator's state, so
it draws a simulated session, the real cell and a remote one the same way (DESIGN §1).

The model is only a description (the simulated cell's model, or `scene_model.cell_model`
for a hardware cell file): arm joints `<arm>/A1..A7`, Hand-E fingers `<arm>/finger_left`
and `<arm>/finger_right` (each half the jaw opening), parts as free bodies named by the
part.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import mujoco
import numpy as np

from unsnap.geometry.se3 import F64, matrix_to_quat
from unsnap.models.iiwa import JOINT_NAMES
from unsnap.viz.frame import BodyPoses


def _qpos_address(model: Any, joint: str) -> int | None:
    j = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
    return None if j < 0 else int(model.jnt_qposadr[j])


class CellPoser:
    """Forward kinematics of `model` (a compiled `mujoco.MjModel`) for `arms`.

    `pose(joints, widths, part_poses)` -> `BodyPoses` of every body: joints: arm -> (7,)
    [rad]; widths: arm -> jaw opening [m]; part_poses: part -> (4, 4) world pose. What a
    call does not give stays where the previous call (or the model's home keyframe, else
    its rest pose) put it.
    """

    def __init__(self, model: Any, arms: tuple[str, ...]):
        self.model = model
        self.data = mujoco.MjData(model)
        if model.nkey > 0:  # the cell's "home": the arms as a session starts them
            self.data.qpos[:] = model.key_qpos[0]
        self._arm_q: dict[str, np.ndarray] = {}
        self._fingers: dict[str, tuple[int, int]] = {}
        for arm in arms:
            adr = [_qpos_address(model, f"{arm}/{j}") for j in JOINT_NAMES]
            if all(a is not None for a in adr):
                self._arm_q[arm] = np.array(adr, dtype=int)
            fl = _qpos_address(model, f"{arm}/finger_left")
            fr = _qpos_address(model, f"{arm}/finger_right")
            if fl is not None and fr is not None:
                self._fingers[arm] = (fl, fr)
        self._parts: dict[str, int] = {}
        for b in range(1, int(model.nbody)):
            jnt = int(model.body_jntadr[b])
            if jnt >= 0 and int(model.jnt_type[jnt]) == mujoco.mjtJoint.mjJNT_FREE:
                self._parts[str(model.body(b).name)] = int(model.jnt_qposadr[jnt])
        mujoco.mj_kinematics(model, self.data)

    @property
    def arms(self) -> tuple[str, ...]:
        return tuple(self._arm_q)

    @property
    def parts(self) -> tuple[str, ...]:
        return tuple(self._parts)

    def pose(
        self,
        joints: Mapping[str, F64],
        widths: Mapping[str, float | None] | None = None,
        part_poses: Mapping[str, F64] | None = None,
    ) -> BodyPoses:
        qpos = self.data.qpos
        for arm, q in joints.items():
            adr = self._arm_q.get(arm)
            if adr is not None:
                qpos[adr] = np.asarray(q, dtype=float)
        for arm, w in (widths or {}).items():
            f = self._fingers.get(arm)
            if f is not None and w is not None and np.isfinite(w):
                qpos[f[0]] = qpos[f[1]] = 0.5 * float(w)
        for part, T in (part_poses or {}).items():
            a = self._parts.get(part)
            if a is not None:
                T = np.asarray(T, dtype=float)
                qpos[a : a + 3] = T[:3, 3]
                qpos[a + 3 : a + 7] = matrix_to_quat(T[:3, :3])
        mujoco.mj_kinematics(self.model, self.data)
        return BodyPoses.capture(self.data)
