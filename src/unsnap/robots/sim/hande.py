"""The simulated cell's drive of the Hand-E body (`models/hande_spec.add_hande`): finger
servos, the wrist F/T sensor and the servo damping.

The gripper's base body hangs from the arm's flange and carries the wrist F/T sensor site
(`{prefix}ft`) at the flange: that joint is the "gripper mount" whose wrench the monitors
watch. Two fingers slide symmetrically, 0-25 mm each; each has a stiff position servo whose
force is capped at the grip-force setting, so closing on an object squeezes it with that
force, as the real Hand-E's force setting does.
"""

from __future__ import annotations

import mujoco
import numpy as np

from unsnap.models.hande import HANDE, HandEGeometry

FINGER_KP = 20000.0  # [N/m] stiff enough that 130 N saturates at 6.5 mm of squeeze


def add_gripper_actuators(
    spec: mujoco.MjSpec, *, prefix: str, geometry: HandEGeometry = HANDE
) -> None:
    for side in ("left", "right"):
        a = spec.add_actuator(name=f"{prefix}finger_{side}", target=f"{prefix}finger_{side}")
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=FINGER_KP, dampratio=1.0)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        fmax = geometry.grip_force_range[1]
        a.forcerange = [-fmax, fmax]


def add_ft_sensor(spec: mujoco.MjSpec, *, prefix: str) -> None:
    for kind, typ in (
        ("force", mujoco.mjtSensor.mjSENS_FORCE),
        ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
    ):
        s = spec.add_sensor(name=f"{prefix}ft_{kind}", type=typ)
        s.objtype = mujoco.mjtObj.mjOBJ_SITE
        s.objname = f"{prefix}ft"


def finger_servo_damping_into_joints(model: mujoco.MjModel, *, prefix: str) -> None:
    """Move the finger servos' damping into the finger joints, critically damped, as the
    cell does for every servo once compiled (`cell._servo_damping_as_joint_damping`, whose
    reasons hold here): joint damping 2 sqrt(kp m) with m the finger's own inertia along
    its slide (its mass plus armature; a slide's diagonal inertia does not depend on the
    pose), and no kv in the actuator. For a model other than the cell's, such as the grasp
    physics check, so that its fingers move as the session's do."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    for side in ("left", "right"):
        a = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"{prefix}finger_{side}")
        dof = model.jnt_dofadr[model.actuator_trnid[a, 0]]
        kp = model.actuator_gainprm[a, 0]
        model.dof_damping[dof] += 2.0 * np.sqrt(kp * M[dof, dof])
        model.actuator_biasprm[a, 2] = 0.0
