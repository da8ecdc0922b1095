"""A Hand-E-like parallel gripper for the simulated cell, from `HandEGeometry`.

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
from unsnap.models.iiwa import collision_bits

FINGER_KP = 20000.0  # [N/m] stiff enough that 130 N saturates at 6.5 mm of squeeze
PAD_FRICTION = (1.0, 0.01, 0.0001)  # slide, torsional [m], rolling [m]: rubber-like pads
# A pad outranks every part geom (flexible walls included, `appliance.WALL_PRIORITY`): a pinch
# squeezes a wall through its thickness, where the wall does not bend, and the rubber's
# friction holds whatever it touches.
PAD_PRIORITY = 2


def add_hande(
    flange: mujoco.MjsBody,
    *,
    prefix: str,
    arm_index: int,
    n_arms: int,
    geometry: HandEGeometry = HANDE,
) -> mujoco.MjsBody:
    """Add the gripper under `flange` (its frame = the gripper frame G) and return its base."""
    g = geometry
    contype, conaffinity = collision_bits(arm_index, n_arms)
    base = flange.add_body(name=f"{prefix}gripper")
    base.add_site(name=f"{prefix}ft", size=[0.01, 0, 0], rgba=[0.2, 0.2, 0.9, 1])
    base.add_site(
        name=f"{prefix}tcp", pos=[0, 0, g.tcp_offset], size=[0.006, 0, 0], rgba=[0.9, 0.1, 0.1, 0.6]
    )
    base.add_geom(
        name=f"{prefix}mount_col",
        type=mujoco.mjtGeom.mjGEOM_CYLINDER,
        pos=[0, 0, g.mount_length / 2],
        size=[g.mount_radius, g.mount_length / 2, 0],
        mass=g.mount_mass,
        rgba=[0.3, 0.3, 0.3, 1],
        contype=contype,
        conaffinity=conaffinity,
    )
    base.add_geom(
        name=f"{prefix}body_col",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        pos=[0, 0, g.body_center_z],
        size=list(g.body_half),
        mass=g.body_mass,
        rgba=[0.15, 0.15, 0.17, 1],
        contype=contype,
        conaffinity=conaffinity,
    )
    base.gravcomp = 1.0
    for side, sign in (("left", -1.0), ("right", 1.0)):
        finger = base.add_body(
            name=f"{prefix}finger_{side}",
            pos=[sign * g.finger_half[0], 0, g.finger_center_z],
        )
        finger.gravcomp = 1.0
        finger.add_joint(
            name=f"{prefix}finger_{side}",
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=[sign, 0, 0],
            range=[0.0, g.stroke / 2],
            limited=mujoco.mjtLimited.mjLIMITED_TRUE,
            damping=0.0,
            armature=0.05,
            # a stiff end stop: the squeezing servo must not push the fingers through it
            solref_limit=[0.002, 1.0],
            solimp_limit=[0.99, 0.999, 0.0005, 0.5, 2.0],
        )
        finger.add_geom(
            name=f"{prefix}finger_{side}_col",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=list(g.finger_half),
            mass=g.finger_mass,
            rgba=[0.6, 0.6, 0.62, 1],
            friction=list(PAD_FRICTION),
            priority=PAD_PRIORITY,
            condim=4,
            contype=contype,
            conaffinity=conaffinity,
            solref=[0.004, 1.0],
            solimp=[0.95, 0.99, 0.001, 0.5, 2.0],
        )
    return base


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
