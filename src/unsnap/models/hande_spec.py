"""The Robotiq Hand-E as a bare MjSpec body, from `HandEGeometry`: housing, mount, two
sliding fingers with their pads, and the sites of the wrist F/T sensor (`{prefix}ft`, at the
flange: the "gripper mount") and of the grasp centre (`{prefix}tcp`). The simulator adds the
finger servos and the sensor (`robots/sim/hande.py`); control's kinematics uses the body
alone.
"""

from __future__ import annotations

import mujoco

from unsnap.models.hande import HANDE, HandEGeometry
from unsnap.models.iiwa import collision_bits

PAD_FRICTION = (1.0, 0.01, 0.0001)  # slide, torsional [m], rolling [m]: rubber-like pads
# A pad outranks every part geom (flexible walls included, `robots/sim/appliance.WALL_PRIORITY`): a pinch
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
