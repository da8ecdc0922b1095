"""mink's QP differential IK on the same arm model, with the same interface as
`DifferentialIK`: the reference the DLS solver was measured against (benchmarks/).

Tasks: a frame task on the TCP (position cost 1, orientation cost = the orientation weight
[m/rad]) and a low-cost posture task; limits: mink's configuration limit (with the same
margin) and velocity limit (the same fraction of the rated speeds). QP solver: daqp.
"""

from __future__ import annotations

import math

import mink
import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.fast_so3 import rotvec_between
from unsnap.control.ik import IKConfig, IKResult
from unsnap.control.kinematics import ArmKinematics


class MinkIK:
    """`step(q, T_world_target, dt, q_posture)` like `DifferentialIK.step`, solved by mink."""

    def __init__(
        self,
        kinematics: ArmKinematics,
        config: IKConfig | None = None,
        *,
        solver: str = "daqp",
        posture_cost: float = 1e-3,
        damping: float = 1e-6,
    ):
        self.kin = kinematics
        self.config = config or IKConfig()
        c = self.config
        model = kinematics.model
        self.solver = solver
        self.damping = damping
        self.configuration = mink.Configuration(model)
        self.frame = mink.FrameTask(
            "tcp", "site", position_cost=1.0, orientation_cost=c.orientation_weight, gain=c.gain
        )
        self.posture = mink.PostureTask(model, cost=posture_cost)
        lim = kinematics.limits
        names = [model.joint(i).name for i in range(model.njnt)]
        self.limits = [
            mink.ConfigurationLimit(model, min_distance_from_limits=c.limit_margin),
            mink.VelocityLimit(
                model,
                {
                    n: c.velocity_fraction * float(v)
                    for n, v in zip(names, lim.velocity, strict=True)
                },
            ),
        ]
        self._vmax = c.velocity_fraction * lim.velocity

    def step(
        self,
        q: ArrayLike,
        T_world_target: ArrayLike,
        dt: float,
        q_posture: ArrayLike | None = None,
    ) -> IKResult:
        q = np.asarray(q, dtype=float)
        T = np.asarray(T_world_target, dtype=float)
        self.configuration.update(q)
        self.frame.set_target(mink.SE3.from_matrix(T))
        tasks: list[mink.Task] = [self.frame]
        if q_posture is not None:
            self.posture.set_target(np.asarray(q_posture, dtype=float))
            tasks.append(self.posture)
        data = self.configuration.data
        sid = self.kin._tcp
        e = np.concatenate(
            [
                T[:3, 3] - data.site_xpos[sid],
                rotvec_between(T[:3, :3], data.site_xmat[sid].reshape(3, 3)),
            ]
        )
        v = mink.solve_ik(
            self.configuration, tasks, dt, self.solver, damping=self.damping, limits=self.limits
        )
        dq = v * dt
        lim = self.kin.limits
        m = self.config.limit_margin
        q_new = q + dq
        return IKResult(
            q=q_new,
            dq=dq,
            error=e,
            position_error=float(np.linalg.norm(e[:3])),
            orientation_error=float(np.linalg.norm(e[3:])),
            joint_limited=bool(
                np.any(q_new <= lim.lower + m + 1e-6) or np.any(q_new >= lim.upper - m - 1e-6)
            ),
            velocity_scaled=bool(np.any(np.abs(dq) >= self._vmax * dt * (1 - 1e-6))),
            damped=False,
            task_clamped=False,
            manipulability=math.nan,
        )
