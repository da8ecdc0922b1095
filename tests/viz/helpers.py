"""Hand-made affordances for the viewer tests (what the affordance modules output)."""

from __future__ import annotations

import numpy as np

from unsnap.geometry.se3 import make_transform, quat_from_axis_angle, quat_to_matrix
from unsnap.viz.frame import DirectionView, GraspCandidates, HookView


def make_candidates(n: int = 6, *, part: str = "cover", seed: int = 0) -> GraspCandidates:
    """n grasps on the cover's top edge, approaching downward (-z), random yaw."""
    rng = np.random.default_rng(seed)
    T = np.zeros((n, 4, 4))
    flip = quat_to_matrix(quat_from_axis_angle([1.0, 0.0, 0.0], np.pi))  # z down
    for i in range(n):
        yaw = quat_to_matrix(quat_from_axis_angle([0.0, 0.0, 1.0], rng.uniform(-np.pi, np.pi)))
        T[i] = make_transform(yaw @ flip, [rng.uniform(-0.3, 0.3), 0.0, 0.42])
    contacts = np.stack([T[:, :3, 3] - [0.01, 0, 0], T[:, :3, 3] + [0.01, 0, 0]], axis=1)
    return GraspCandidates(
        part=part,
        T_part_gripper=T,
        opening=np.linspace(0.02, 0.045, n),
        quality=np.linspace(1.0, 0.2, n),
        contacts=contacts,
    )


def make_directions() -> tuple[DirectionView, ...]:
    return (
        DirectionView(
            mate="side_left",
            part="cover",
            origin=[-0.4, -0.01, 0.0],
            steps=[[0.0, -0.12, 0.0]],
            kind="horizontal",
            peak_force=35.0,
        ),
        DirectionView(
            mate="top_hook",
            part="cover",
            origin=[0.0, -0.01, 0.27],
            steps=[[0.0, 0.0, 0.06], [0.0, -0.1, 0.0]],
            kind="diagonal",
            peak_force=22.0,
        ),
    )


def make_hooks() -> tuple[HookView, ...]:
    return (
        HookView(
            mate="top_hook",
            part="cover",
            root=[0.0, 0.01, 0.25],
            beam_axis=[0.0, 1.0, 0.0],
            deflection_axis=[0.0, 0.0, 1.0],
            length=0.02,
            thickness=0.002,
            width=0.01,
            undercut=0.0015,
        ),
    )
