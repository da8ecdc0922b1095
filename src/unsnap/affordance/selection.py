"""Hand-to-grasp selection (DESIGN §4.2): which grasp candidate the operator's commanded
gripper pose is reaching for, so that the gripper can align itself to it and grasp.

A candidate is in reach when its position distance (Euclidean, [m]) and its orientation
distance (the quaternion inner product mapped linearly in angle: 0 deg -> 0, 180 deg -> 1,
with q and -q the same) are both strictly under their thresholds. A parallel gripper's two
finger orders are the same grasp: the distance to a candidate is the smaller of the
distances to it and to its twin turned 180 deg about the approach axis, and the selection
returns whichever of the two the hand is nearer.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from unsnap.affordance.grasp_poses import FLIP_Z
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import matrix_to_quat

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class SelectionConfig:
    """Thresholds of `select_grasp`.

    max_position_distance: in reach below this distance between grasp centres [m].
    max_orientation_distance: in reach below this orientation distance, in [0, 1]
        (0.2 = 36 deg) [-].
    compare_at_tcp: compare the grasp centres (TCP) rather than the flanges' origins.
    quality_weight: ranking among the candidates in reach is by
        d_pos / max_pos + d_ori / max_ori - quality_weight * quality (lower is better) [-].
    switch_margin: a current selection still in reach is kept unless another one ranks
        better by more than this (hysteresis against flicker) [-].
    """

    max_position_distance: float = 0.06
    max_orientation_distance: float = 0.2
    compare_at_tcp: bool = True
    quality_weight: float = 0.0
    switch_margin: float = 0.1

    def __post_init__(self) -> None:
        check_range(
            self.max_position_distance,
            field="max_position_distance",
            low=0.0,
            high=10.0,
            low_inclusive=False,
            unit="m",
        )
        check_range(
            self.max_orientation_distance,
            field="max_orientation_distance",
            low=0.0,
            high=1.0,
            low_inclusive=False,
        )
        check_range(self.quality_weight, field="quality_weight", low=0.0, high=100.0)
        check_range(self.switch_margin, field="switch_margin", low=0.0, high=100.0)

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], *, source: str | None = None) -> SelectionConfig:
        known = set(cls.__dataclass_fields__)
        for k in data:
            if k not in known:
                raise ConfigError(
                    f"unknown field; allowed: {sorted(known)}", source=source, field=str(k)
                )
        try:
            return cls(**dict(data))
        except ConfigError as e:
            if source is None:
                raise
            raise ConfigError(
                str(e).removeprefix(f"{e.field}: "), source=source, field=e.field
            ) from None


def orientation_distances(q: ArrayLike, quats: ArrayLike) -> F64:
    """(n,) orientation distance in [0, 1] between unit quaternion q (4,) (w, x, y, z) and
    each of (n, 4): 2 acos(|q . q_i|) / pi, so 0 deg -> 0, 90 deg -> 0.5, 180 deg -> 1."""
    a = np.asarray(q, dtype=float)
    a = a / np.linalg.norm(a)
    b = np.asarray(quats, dtype=float).reshape(-1, 4)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    dot = np.clip(np.abs(b @ a), 0.0, 1.0)
    return 2.0 * np.arccos(dot) / math.pi


def matrices_to_quats(R: F64) -> F64:
    """(n, 3, 3) rotations -> (n, 4) unit quaternions (w, x, y, z), vectorised."""
    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    tr = R[:, 0, 0] + R[:, 1, 1] + R[:, 2, 2]
    q = np.empty((len(R), 4))
    # Shepperd: the largest of 4w^2 - 1 = tr and 4x^2 - 1 = 2 R_00 - tr (etc.) is the stable branch
    k = np.argmax(
        np.stack([tr, 2 * R[:, 0, 0] - tr, 2 * R[:, 1, 1] - tr, 2 * R[:, 2, 2] - tr], 1), 1
    )
    for branch in range(4):
        i = np.flatnonzero(k == branch)
        if i.size == 0:
            continue
        Ri = R[i]
        if branch == 0:
            s = 2.0 * np.sqrt(np.maximum(1.0 + tr[i], 1e-300))
            q[i] = np.stack(
                [
                    0.25 * s,
                    (Ri[:, 2, 1] - Ri[:, 1, 2]) / s,
                    (Ri[:, 0, 2] - Ri[:, 2, 0]) / s,
                    (Ri[:, 1, 0] - Ri[:, 0, 1]) / s,
                ],
                1,
            )
        elif branch == 1:
            s = 2.0 * np.sqrt(np.maximum(1.0 + Ri[:, 0, 0] - Ri[:, 1, 1] - Ri[:, 2, 2], 1e-300))
            q[i] = np.stack(
                [
                    (Ri[:, 2, 1] - Ri[:, 1, 2]) / s,
                    0.25 * s,
                    (Ri[:, 0, 1] + Ri[:, 1, 0]) / s,
                    (Ri[:, 0, 2] + Ri[:, 2, 0]) / s,
                ],
                1,
            )
        elif branch == 2:
            s = 2.0 * np.sqrt(np.maximum(1.0 + Ri[:, 1, 1] - Ri[:, 0, 0] - Ri[:, 2, 2], 1e-300))
            q[i] = np.stack(
                [
                    (Ri[:, 0, 2] - Ri[:, 2, 0]) / s,
                    (Ri[:, 0, 1] + Ri[:, 1, 0]) / s,
                    0.25 * s,
                    (Ri[:, 1, 2] + Ri[:, 2, 1]) / s,
                ],
                1,
            )
        else:
            s = 2.0 * np.sqrt(np.maximum(1.0 + Ri[:, 2, 2] - Ri[:, 0, 0] - Ri[:, 1, 1], 1e-300))
            q[i] = np.stack(
                [
                    (Ri[:, 1, 0] - Ri[:, 0, 1]) / s,
                    (Ri[:, 0, 2] + Ri[:, 2, 0]) / s,
                    (Ri[:, 1, 2] + Ri[:, 2, 1]) / s,
                    0.25 * s,
                ],
                1,
            )
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[q[:, 0] < 0] *= -1.0
    return q


@dataclass(frozen=True)
class Selection:
    """The chosen candidate.

    index: row in the candidate array; T_world_gripper: (4, 4) the pose to align to (the
    candidate, or its finger-swapped twin when `flipped`); position_distance [m];
    orientation_distance [-]; cost: the ranking value (lower is better).
    """

    index: int
    T_world_gripper: F64
    position_distance: float
    orientation_distance: float
    flipped: bool
    cost: float


@dataclass(frozen=True)
class CandidateFrames:
    """What distance queries need from (n, 4, 4) candidate poses, computed once.

    quat, quat_flipped: (n, 4) orientations of the candidates and of their finger-swapped
    twins; flange, approach: (n, 3) flange origins [m] and approach axes.
    """

    quat: F64
    quat_flipped: F64
    flange: F64
    approach: F64

    @classmethod
    def of(cls, T_world_candidates: ArrayLike) -> CandidateFrames:
        Tk = np.asarray(T_world_candidates, dtype=float).reshape(-1, 4, 4)
        R = Tk[:, :3, :3]
        return cls(
            matrices_to_quats(R),
            matrices_to_quats(R @ FLIP_Z[:3, :3]),
            Tk[:, :3, 3].copy(),
            Tk[:, :3, 2].copy(),
        )


def candidate_distances(
    T_world_cmd: ArrayLike,
    T_world_candidates: ArrayLike | CandidateFrames,
    *,
    tcp_offset: float,
    compare_at_tcp: bool = True,
) -> tuple[F64, F64, NDArray[np.bool_]]:
    """Distances from a commanded gripper pose (4, 4) to (n, 4, 4) candidates (or their
    precomputed `CandidateFrames`).

    Returns (position (n,) [m], orientation (n,) in [0, 1], flipped (n,)): the orientation
    distance is the smaller over the candidate and its finger-swapped twin; `flipped` says
    the twin was nearer."""
    Tc = np.asarray(T_world_cmd, dtype=float)
    c = (
        T_world_candidates
        if isinstance(T_world_candidates, CandidateFrames)
        else CandidateFrames.of(T_world_candidates)
    )
    off = tcp_offset if compare_at_tcp else 0.0
    p_cmd = Tc[:3, 3] + off * Tc[:3, 2]
    dpos = np.linalg.norm(c.flange + off * c.approach - p_cmd, axis=1)
    q_cmd = matrix_to_quat(Tc[:3, :3])
    d0 = orientation_distances(q_cmd, c.quat)
    d1 = orientation_distances(q_cmd, c.quat_flipped)
    flipped = d1 < d0
    return dpos, np.where(flipped, d1, d0), flipped


def select_grasp(
    T_world_cmd: ArrayLike,
    T_world_candidates: ArrayLike,
    *,
    config: SelectionConfig | None = None,
    tcp_offset: float,
    quality: ArrayLike | None = None,
    current: int | None = None,
    frames: CandidateFrames | None = None,
) -> Selection | None:
    """The best candidate in reach of the commanded gripper pose, or None.

    T_world_cmd: (4, 4) the gripper (flange) pose the operator commands.
    T_world_candidates: (n, 4, 4) candidate gripper poses in the world frame.
    tcp_offset: flange -> grasp centre along z [m] (HandEGeometry.tcp_offset).
    quality: (n,) candidate quality, used when `config.quality_weight` > 0.
    current: index selected on the previous tick; kept while in reach unless another ranks
        better by more than `config.switch_margin`.
    frames: `CandidateFrames.of(T_world_candidates)`, to skip recomputing them every tick.
    """
    cfg = config or SelectionConfig()
    Tk = np.asarray(T_world_candidates, dtype=float).reshape(-1, 4, 4)
    if len(Tk) == 0:
        return None
    dpos, dori, flipped = candidate_distances(
        T_world_cmd,
        frames if frames is not None else Tk,
        tcp_offset=tcp_offset,
        compare_at_tcp=cfg.compare_at_tcp,
    )
    reach = (dpos < cfg.max_position_distance) & (dori < cfg.max_orientation_distance)
    if not reach.any():
        return None
    cost = dpos / cfg.max_position_distance + dori / cfg.max_orientation_distance
    if quality is not None and cfg.quality_weight > 0:
        qv = np.asarray(quality, dtype=float).reshape(-1)
        if qv.shape != (len(Tk),):
            raise ConfigError(
                f"quality has shape {qv.shape}, expected ({len(Tk)},)", field="quality"
            )
        cost = cost - cfg.quality_weight * qv
    cost = np.where(reach, cost, np.inf)
    best = int(np.argmin(cost))
    if (
        current is not None
        and 0 <= current < len(Tk)
        and reach[current]
        and cost[best] >= cost[current] - cfg.switch_margin
    ):
        best = current
    T = Tk[best] @ FLIP_Z if flipped[best] else Tk[best].copy()
    return Selection(
        best, T, float(dpos[best]), float(dori[best]), bool(flipped[best]), float(cost[best])
    )


class GraspSelector:
    """Stateful selection over a fixed candidate set, with hysteresis between ticks.

    T_world_candidates: (n, 4, 4); quality: (n,) or None; tcp_offset [m].
    """

    def __init__(
        self,
        T_world_candidates: ArrayLike,
        *,
        tcp_offset: float,
        quality: ArrayLike | None = None,
        config: SelectionConfig | None = None,
    ) -> None:
        self.candidates = np.asarray(T_world_candidates, dtype=float).reshape(-1, 4, 4)
        self.quality = None if quality is None else np.asarray(quality, dtype=float)
        self.tcp_offset = float(tcp_offset)
        self.config = config or SelectionConfig()
        self.frames = CandidateFrames.of(self.candidates)
        self.current: Selection | None = None

    @classmethod
    def from_grasps(
        cls,
        grasps: Any,
        T_world_part: ArrayLike,
        *,
        tcp_offset: float,
        config: SelectionConfig | None = None,
    ) -> GraspSelector:
        """Selector over a `GraspSet` (part frame) placed at `T_world_part` (4, 4); indices
        of the selections are rows of `grasps`."""
        return cls(
            grasps.poses_in(np.asarray(T_world_part, float)),
            tcp_offset=tcp_offset,
            quality=grasps.quality,
            config=config,
        )

    def update(self, T_world_cmd: ArrayLike) -> Selection | None:
        prev = None if self.current is None else self.current.index
        self.current = select_grasp(
            T_world_cmd,
            self.candidates,
            config=self.config,
            tcp_offset=self.tcp_offset,
            quality=self.quality,
            current=prev,
            frames=self.frames,
        )
        return self.current

    def reset(self) -> None:
        self.current = None
