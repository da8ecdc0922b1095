"""One arm's grasp on one part, staged: pregrasp -> insert -> close at the gripper's lowest
force until both fingers touch -> squeeze with the grip force -> settle. The session starts
a grasp, ticks it with what it measures, and acts on what each tick comes to."""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np

from unsnap.geometry.se3 import F64, matrix_to_quat, quat_angle
from unsnap.robots.base import Gripper
from unsnap.teleop.session_config import SessionConfig

# [m] pre-shape: the jaws open this much wider than the opening the planner checked.
PRESHAPE_MARGIN = 0.004


class GraspStage(enum.Enum):
    PREGRASP = "pregrasp"
    INSERT = "insert"
    CLOSE = "close"  # closing with the gripper's lowest force until both fingers touch
    SQUEEZE = "squeeze"  # then squeezing with the grip force
    SETTLE = "settle"


@dataclass(frozen=True)
class GraspStep:
    """What one tick of the staging came to: the grasp settled (it holds the part), or the
    attempt failed and `failure` says why."""

    settled: bool = False
    failure: str = ""


def backed_off(T_world_tcp: F64, backoff: float) -> F64:
    """(4, 4) a planned TCP pose moved back by `backoff` [m] along its approach axis (z):
    a margin from the surface behind."""
    T = T_world_tcp.copy()
    T[:3, 3] -= backoff * T[:3, 2]
    return T


def preshape(gripper: Gripper, opening: float) -> None:
    """Open only as wide as the planner checked (`opening` [m]), before moving in."""
    gripper.move(opening + PRESHAPE_MARGIN, gripper.max_speed, gripper.min_force)


@dataclass
class Grasp:
    """The staging of one grasp. T_world_tcp (4, 4): the TCP pose to grasp at; t_stage [s]:
    when the current stage began; T_part_tcp (4, 4): where the grasp sits on the part, and
    width [m]: the jaw opening, both taken once settled."""

    arm: str
    part: str
    T_world_tcp: F64
    stage: GraspStage = GraspStage.PREGRASP
    t_stage: float = 0.0
    T_part_tcp: F64 | None = None
    width: float = math.nan

    def target(self, pregrasp_distance: float) -> F64:
        """(4, 4) where the TCP goes in this stage: `pregrasp_distance` [m] back along the
        approach axis before the insert, the grasp pose from then on."""
        T = self.T_world_tcp
        if self.stage is GraspStage.PREGRASP:
            T_pre = T.copy()
            T_pre[:3, 3] -= pregrasp_distance * T[:3, 2]
            return T_pre
        return T

    def close(self, gripper: Gripper, speed: float) -> None:
        """Start closing with the gripper's lowest force (speed [m/s])."""
        self.stage = GraspStage.CLOSE
        gripper.move(0.0, speed, gripper.min_force)

    def advance(
        self, now: float, T_world_meas: F64, gripper: Gripper, config: SessionConfig
    ) -> GraspStep | None:
        """One tick at session time `now` [s] with the measured TCP pose `T_world_meas`
        (4, 4): moves to the next stage when this one is done, commanding the gripper.
        None while the grasp is still on its way."""
        c = config
        if self.stage in (GraspStage.PREGRASP, GraspStage.INSERT):
            target = self.target(c.pregrasp_distance)
            ep = float(np.linalg.norm(T_world_meas[:3, 3] - target[:3, 3]))
            er = quat_angle(matrix_to_quat(T_world_meas[:3, :3]), matrix_to_quat(target[:3, :3]))
            tol_p, tol_r = c.align_tolerance
            if self.stage is GraspStage.PREGRASP:
                tol_p, tol_r = 4 * tol_p, 2 * tol_r
            if ep < tol_p and er < tol_r:
                if self.stage is GraspStage.PREGRASP:
                    self.stage, self.t_stage = GraspStage.INSERT, now
                else:
                    self.t_stage = now
                    self.close(gripper, c.grip_speed)
            elif now - self.t_stage > c.align_timeout:
                return GraspStep(
                    failure=f"could not align ({ep * 1000:.1f} mm, {math.degrees(er):.1f} deg)"
                )
        elif self.stage is GraspStage.CLOSE:
            st = gripper.read_state()
            if not st.moving and now - self.t_stage > 0.1:
                if st.object_detected and st.width > 0.0005:
                    # Both fingers touch: only now the full grip force, so an off-centre
                    # first contact never pushes the part (and the mount) hard.
                    self.stage, self.t_stage = GraspStage.SQUEEZE, now
                    gripper.move(0.0, c.grip_speed, c.grip_force)
                else:
                    return GraspStep(failure="closed on nothing")
            elif now - self.t_stage > 2.0:
                return GraspStep(failure="gripper did not stop")
        elif self.stage is GraspStage.SQUEEZE and now - self.t_stage > 0.15:
            self.stage, self.t_stage = GraspStage.SETTLE, now
        elif self.stage is GraspStage.SETTLE and now - self.t_stage >= c.monitors.settle_time:
            return GraspStep(settled=True)
        return None
