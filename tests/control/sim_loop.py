"""Test-only wiring of ArmController to the simulated cell: the part of teleop/ that these
tests need (F/T compensation, one tick per physics step), kept small and explicit."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

from unsnap.control.arm_controller import ArmCommand, ArmController, ArmControllerConfig
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.geometry.se3 import F64, matrix_to_quat, transform_inverse
from unsnap.robots.ft import ToolLoadCompensation
from unsnap.robots.hande_geometry import HANDE
from unsnap.robots.sim.cell import BodySpec, CellConfig, GeomSpec
from unsnap.robots.sim.sim import SimCell

TargetFn = Callable[[float], F64 | None]


def home_tcp(arm: str = "left") -> F64:
    """T_world_tcp of `arm` at the cell's home pose."""
    cell = SimCell(CellConfig(bodies=(), welds=()))
    return cell.T_world_site(f"{arm}/tcp")


def controller_for(
    cell: SimCell, arm: str, config: ArmControllerConfig | None = None
) -> ArmController:
    mount = next(a for a in cell.config.arms if a.name == arm)
    kin = ArmKinematics(T_world_base_from_mount(mount.base_pos, mount.base_yaw))
    ctl = ArmController(kin, config, dt=cell.timestep, name=arm)
    ctl.reset(cell.arms[arm].read_state())
    return ctl


@dataclass
class Loop:
    """One arm under an ArmController in the cell, ticked once per physics step."""

    cell: SimCell
    arm: str
    ctl: ArmController
    comp: ToolLoadCompensation = field(
        default_factory=lambda: ToolLoadCompensation(HANDE.total_mass, HANDE.center_of_mass)
    )
    last: ArmCommand | None = None

    def wrench_world(self) -> F64:
        a = self.cell.arms[self.arm]
        R = self.cell.T_world_site(a.ft_site)[:3, :3]
        return self.comp.external_wrench_world(a.read_state().wrench_mount, R)

    def tare(self) -> None:
        a = self.cell.arms[self.arm]
        self.comp.tare(a.read_state().wrench_mount, self.cell.T_world_site(a.ft_site)[:3, :3])

    def tick(self, T_world_target: F64 | None) -> ArmCommand:
        a = self.cell.arms[self.arm]
        s = a.read_state()
        R = self.cell.T_world_site(a.ft_site)[:3, :3]
        w = self.comp.external_wrench_world(s.wrench_mount, R)
        out = self.ctl.tick(self.cell.t, T_world_target, s, w)
        a.send_joint_command(out.q)
        self.cell.step()
        self.last = out
        return out

    def tcp(self) -> F64:
        return self.cell.T_world_site(f"{self.arm}/tcp")


def make_loop(
    arm: str = "left",
    config: ArmControllerConfig | None = None,
    bodies: tuple[BodySpec, ...] = (),
    seed: int = 0,
) -> Loop:
    cell = SimCell(CellConfig(bodies=bodies, welds=(), seed=seed))
    return Loop(cell, arm, controller_for(cell, arm, config))


def part_in_hand(arm: str = "left", mass: float = 1.5) -> BodySpec:
    """A 40 x 150 x 150 mm plate whose near edge sits in the open jaw at the home pose:
    gripped across its 40 mm thickness, reaching 135 mm beyond the TCP."""
    T = home_tcp(arm)
    pos = T[:3, 3] + T[:3, :3] @ np.array([0.0, 0.0, 0.06])
    return BodySpec(
        "part",
        mass,
        tuple(pos),
        (GeomSpec("box", (0.02, 0.075, 0.075), friction=(1.0, 0.005, 0.0001)),),
        quat=tuple(matrix_to_quat(T[:3, :3])),
    )


def grasp_in_place(loop: Loop, force: float = 80.0) -> None:
    """Put the fingers on the plate of `part_in_hand` and squeeze (no approach needed)."""
    cell = loop.cell
    for side in ("left", "right"):
        jid = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_JOINT, f"{loop.arm}/finger_{side}")
        cell.data.qpos[cell.model.jnt_qposadr[jid]] = 0.0199
    mujoco.mj_forward(cell.model, cell.data)
    g = cell.grippers[loop.arm]
    g.hold_current()
    g.move(0.0, 0.05, force)


def part_offset(loop: Loop) -> F64:
    """(3,) the part's origin in the TCP frame [m] (slip = its change)."""
    T = transform_inverse(loop.tcp()) @ loop.cell.T_world_body("part")
    return T[:3, 3]
