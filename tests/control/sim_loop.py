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
from unsnap.models.hande import HANDE
from unsnap.robots.ft import ToolLoadCompensation
from unsnap.robots.sim.cell import CellConfig
from unsnap.robots.sim.sim import SimCell
from unsnap.robots.sim.specs import BodySpec, GeomSpec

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


@dataclass
class HoldResult:
    """What a disturbance did to an arm holding a part in HYBRID."""

    late_speed: float  # [m/s] peak TCP speed over the last 0.3 s
    late_angular_speed: float  # [rad/s]
    slip: float  # [m] change of the part's position in the hand
    peak_correction: float  # [m] largest translational admittance correction
    peak_rotation: float  # [rad] largest rotational correction
    peak_force: float  # [N] largest external force at the mount

    @property
    def stable(self) -> bool:
        return self.late_speed < 5e-3 and self.late_angular_speed < 0.05 and self.slip < 5e-3


def hold_and_disturb(
    config: ArmControllerConfig,
    *,
    part_mass: float = 1.5,
    force: tuple[float, float, float] = (15.0, -10.0, 10.0),
    torque: tuple[float, float, float] = (0.5, 0.5, 0.5),
    push_time: float = 0.1,
    seconds: float = 1.5,
) -> HoldResult:
    """Grasp the plate at the home pose, tare after 0.5 s, switch to HYBRID, push the part
    with `force` [N] and `torque` [N m] (world) for `push_time` [s], then watch."""
    from unsnap.control.modes import ArmMode

    loop = make_loop("left", config, bodies=(part_in_hand("left", part_mass),))
    grasp_in_place(loop)
    T_hat = loop.ctl.T_world_cmd.copy()
    for _ in range(500):
        loop.tick(T_hat)
    loop.tare()
    p0 = part_offset(loop)
    loop.ctl.set_mode(ArmMode.HYBRID)
    cell = loop.cell
    bid = mujoco.mj_name2id(cell.model, mujoco.mjtObj.mjOBJ_BODY, "part")
    n = round(seconds / cell.timestep)
    n_push = round(push_time / cell.timestep)
    late = round(0.3 / cell.timestep)
    T_prev = loop.tcp()
    v, w, xs, rs, fs = [], [], [], [], []
    from unsnap.control.fast_so3 import rotvec_between

    for k in range(n):
        cell.data.xfrc_applied[bid] = (*force, *torque) if 50 <= k < 50 + n_push else 0.0
        out = loop.tick(T_hat)
        T = loop.tcp()
        v.append(float(np.linalg.norm(T[:3, 3] - T_prev[:3, 3])) / cell.timestep)
        w.append(float(np.linalg.norm(rotvec_between(T[:3, :3], T_prev[:3, :3]))) / cell.timestep)
        T_prev = T
        xs.append(float(np.linalg.norm(out.correction[:3])))
        rs.append(float(np.linalg.norm(out.correction[3:])))
        fs.append(float(np.linalg.norm(loop.wrench_world()[:3])))
    return HoldResult(
        late_speed=max(v[-late:]),
        late_angular_speed=max(w[-late:]),
        slip=float(np.linalg.norm(part_offset(loop) - p0)),
        peak_correction=max(xs),
        peak_rotation=max(rs),
        peak_force=max(fs),
    )
