"""KUKA LBR iiwa 14 R820, written from the published kinematics and limits.

Kinematics (KUKA's data sheet): base->A2 0.36 m, A2->A4 0.42 m, A4->A6 0.40 m,
A6->flange 0.126 m, so the flange is 1.306 m above the base at q = 0 (arm straight up).
Axes alternate z, y, z, -y, z, y, z in the base frame at q = 0; with that sign of A4, a
negative A4 bends the elbow "up" as on the real robot. Link masses follow the 29.5 kg
total of the data sheet, split by link volume; inertias are those of solid cylinders of
the collision capsules' size. Collision geometry is one capsule per link.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from unsnap.geometry.se3 import F64
from unsnap.robots.base import ArmLimits

JOINT_NAMES = tuple(f"A{i}" for i in range(1, 8))


@dataclass(frozen=True)
class IiwaParams:
    """Published iiwa 14 R820 figures plus the modelling choices of this file."""

    d_base_a2: float = 0.360  # [m]
    d_a2_a4: float = 0.420  # [m]
    d_a4_a6: float = 0.400  # [m]
    d_a6_flange: float = 0.126  # [m]
    limits_deg: tuple[float, ...] = (170.0, 120.0, 170.0, 120.0, 170.0, 120.0, 175.0)
    speeds_deg: tuple[float, ...] = (85.0, 85.0, 100.0, 75.0, 130.0, 135.0, 135.0)
    torques: tuple[float, ...] = (320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0)  # [N m]
    link_masses: tuple[float, ...] = (5.0, 4.8, 6.4, 3.5, 3.5, 4.2, 1.8, 0.3)  # [kg] base + 7 links
    link_radii: tuple[float, ...] = (0.090, 0.075, 0.070, 0.068, 0.068, 0.062, 0.058, 0.045)  # [m]
    # Joint position servo: stiffness [N m/rad] and critically damped; reflected rotor inertia.
    kp: tuple[float, ...] = (6000.0, 6000.0, 3000.0, 3000.0, 1500.0, 600.0, 400.0)
    armature: tuple[float, ...] = (0.40, 0.40, 0.20, 0.20, 0.10, 0.05, 0.05)  # [kg m^2]
    damping: tuple[float, ...] = (
        2.0,
        2.0,
        1.0,
        1.0,
        0.5,
        0.2,
        0.2,
    )  # [N m s/rad] joint friction; the servo adds its own

    @property
    def flange_height(self) -> float:
        return self.d_base_a2 + self.d_a2_a4 + self.d_a4_a6 + self.d_a6_flange

    def limits(self) -> ArmLimits:
        lim = np.radians(np.array(self.limits_deg))
        return ArmLimits(
            lower=-lim,
            upper=lim.copy(),
            velocity=np.radians(np.array(self.speeds_deg)),
            torque=np.array(self.torques),
        )


IIWA14 = IiwaParams()

# Joint heights along the base z axis at q = 0 [m]. A2, A4, A6 and the flange are fixed by
# the data sheet; the z-axis joints sit between them (their height does not change the
# kinematics, only where the link masses are split).
_A1, _A3, _A5, _A7 = 0.1575, 0.5645, 0.9645, 1.261
_AXES = ((0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1))

# Collision groups: bit 0 = world and objects, bits 1.. = one per arm, so an arm's own links
# (and its gripper) never collide with each other, but do with the other arm and the world.
WORLD_BIT = 1


def arm_bit(index: int) -> int:
    return 1 << (index + 1)


def collision_bits(arm_index: int, n_arms: int) -> tuple[int, int]:
    """(contype, conaffinity) for geoms of arm `arm_index`."""
    others = sum(arm_bit(i) for i in range(n_arms) if i != arm_index)
    return arm_bit(arm_index), WORLD_BIT | others


def _cylinder_inertia(m: float, r: float, length: float) -> list[float]:
    ixx = m * (3 * r * r + length * length) / 12.0
    return [ixx, ixx, 0.5 * m * r * r]


def add_iiwa(
    parent: mujoco.MjsBody,
    *,
    prefix: str,
    pos: tuple[float, float, float],
    quat: tuple[float, float, float, float],
    arm_index: int,
    n_arms: int,
    params: IiwaParams = IIWA14,
    rgba: tuple[float, float, float, float] = (0.93, 0.45, 0.1, 1.0),
) -> mujoco.MjsBody:
    """Add one arm under `parent` and return its last link (link 7, frame at the flange).

    Joints are named `{prefix}A1..A7`, bodies `{prefix}link0..7`; links are gravity
    compensated like the real controller's, with the compensation counted against the
    actuators' torque limits. Position actuators `{prefix}A1..A7` are added by `add_servos`.
    The spec must use radians (`spec.compiler.degree = False`).
    """
    contype, conaffinity = collision_bits(arm_index, n_arms)
    heights = (
        0.0,
        _A1,
        params.d_base_a2,
        _A3,
        params.d_base_a2 + params.d_a2_a4,
        _A5,
        params.d_base_a2 + params.d_a2_a4 + params.d_a4_a6,
        _A7,
        params.flange_height,
    )
    lim = params.limits()
    base = parent.add_body(name=f"{prefix}link0", pos=list(pos), quat=list(quat))
    body = base
    for i in range(8):
        z0, z1 = heights[i], heights[i + 1]
        length = z1 - z0
        r = params.link_radii[i]
        m = params.link_masses[i]
        if i > 0:
            j = body.add_joint(
                name=f"{prefix}{JOINT_NAMES[i - 1]}",
                type=mujoco.mjtJoint.mjJNT_HINGE,
                axis=list(_AXES[i - 1]),
                range=[float(lim.lower[i - 1]), float(lim.upper[i - 1])],
                limited=mujoco.mjtLimited.mjLIMITED_TRUE,
                armature=params.armature[i - 1],
                damping=params.damping[i - 1],
                actgravcomp=True,
            )
            del j
        body.mass = m
        body.ipos = [0.0, 0.0, 0.5 * length]
        body.inertia = _cylinder_inertia(m, r, length)
        body.explicitinertial = True
        body.gravcomp = 1.0
        body.add_geom(
            name=f"{prefix}link{i}_col",
            type=mujoco.mjtGeom.mjGEOM_CAPSULE,
            fromto=[0, 0, 0.25 * r if i else 0.0, 0, 0, max(length - 0.9 * r, 0.3 * r)],
            size=[r, 0, 0],
            rgba=list(rgba) if i % 2 else [0.85, 0.85, 0.85, 1.0],
            contype=contype,
            conaffinity=conaffinity,
            density=0.0,
        )
        if i < 7:
            body = body.add_body(name=f"{prefix}link{i + 1}", pos=[0.0, 0.0, length])
    # link7's frame is at A7; move a child frame to the flange for tools.
    flange = body.add_body(name=f"{prefix}flange", pos=[0.0, 0.0, heights[8] - heights[7]])
    flange.add_site(name=f"{prefix}flange", size=[0.005, 0, 0])
    return flange


def add_servos(spec: mujoco.MjSpec, *, prefix: str, params: IiwaParams = IIWA14) -> None:
    """Joint position servos like the iiwa's position mode, torque-limited per joint."""
    for i, name in enumerate(JOINT_NAMES):
        a = spec.add_actuator(name=f"{prefix}{name}", target=f"{prefix}{name}")
        a.trntype = mujoco.mjtTrn.mjTRN_JOINT
        a.set_to_position(kp=params.kp[i], dampratio=1.0)
        a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        a.forcerange = [-params.torques[i], params.torques[i]]
        a.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE


def yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    """wxyz quaternion of a rotation by `yaw` [rad] about world z."""
    return (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))


def home_configuration() -> F64:
    """Ready pose: with the base 0.75 m in front of the appliance, the TCP is 0.5 m ahead of
    the base and 0.75 m above the table, pointing 30 deg down toward the work area, with
    the elbow at -88 deg (well inside its 120 deg limit both ways)."""
    return np.array([0.0, -0.2833, 0.0, -1.5421, 0.0, 0.8336, 0.0])
