"""Test-only: an ArmController driven by a perfect, instantaneous servo (the measured
joints are the last command), for controller logic without physics."""

from __future__ import annotations

import numpy as np

from unsnap.control.arm_controller import ArmController, ArmControllerConfig
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.models.iiwa import home_configuration
from unsnap.robots.base import ArmState
from unsnap.robots.sim.cell import CellConfig

DT = 0.001


class KinematicArm:
    def __init__(self, config: ArmControllerConfig | None = None, arm: str = "left"):
        mount = next(a for a in CellConfig().arms if a.name == arm)
        self.kin = ArmKinematics(T_world_base_from_mount(mount.base_pos, mount.base_yaw))
        self.fk_kin = ArmKinematics(T_world_base_from_mount(mount.base_pos, mount.base_yaw))
        self.ctl = ArmController(self.kin, config, dt=DT, name=arm)
        self.t = 0.0
        self.q = home_configuration()
        self.ctl.reset(self.state())
        self.T_home = self.fk_kin.fk(self.q)

    def state(self, q=None, t=None) -> ArmState:
        q = self.q if q is None else q
        return ArmState(
            t=self.t if t is None else t, q=q, dq=np.zeros(7), q_cmd=q, wrench_mount=np.zeros(6)
        )

    def tick(self, T_target, wrench=None, *, target_time=None, state=None):
        out = self.ctl.tick(
            self.t,
            T_target,
            state or self.state(),
            np.zeros(6) if wrench is None else wrench,
            target_time=target_time,
        )
        self.q = out.q
        self.t += DT
        return out

    def tcp(self):
        return self.fk_kin.fk(self.q)
