"""Values for the transport tests, built by code."""

from __future__ import annotations

import numpy as np

from unsnap.geometry.se3 import make_transform, quat_normalize, quat_to_matrix
from unsnap.robots.base import ArmState, GripperState
from unsnap.teleop.phases import Phase
from unsnap.teleop.transport.messages import RobotState
from unsnap.teleop.view import Arrow, Candidate, OperatorView


def pose(rng: np.random.Generator):
    R = quat_to_matrix(quat_normalize(rng.normal(size=4)))
    return make_transform(R, rng.uniform(-1, 1, 3))


def view(
    t: float = 0.0, *, phase: Phase = Phase.PULL, arm: str = "right", seed: int = 0
) -> OperatorView:
    rng = np.random.default_rng(seed)
    d = rng.normal(size=3)
    return OperatorView(
        t=t,
        phase=phase,
        active_arm=arm,
        T_world_tcp={"left": pose(rng), "right": pose(rng)},
        candidates=tuple(Candidate(pose(rng), float(rng.uniform()), 0.01 * k) for k in range(5)),
        arrows=(
            Arrow(rng.normal(size=3), d / np.linalg.norm(d), 0.05),
            Arrow(rng.normal(size=3), np.array([0.0, 0.0, 1.0]), 0.03),
        ),
        affordance_shown=True,
        part_released=False,
        part_poses={"cover": pose(rng), "housing": np.array([0.8, 0.3, 0.55])},
    )


def robot_state(t: float = 1.25, seed: int = 0) -> RobotState:
    rng = np.random.default_rng(seed)
    arms = {
        n: ArmState(
            t, rng.normal(size=7), rng.normal(size=7), rng.normal(size=7), rng.normal(size=6)
        )
        for n in ("left", "right")
    }
    grippers = {
        "left": GripperState(t, 0.021, 0.0, 60.0, True, False, ""),
        "right": GripperState(t, 0.05, 0.05, 20.0, False, True, "overheat"),
    }
    return RobotState(t, arms, {n: pose(rng) for n in arms}, grippers)
