"""The action vector a policy learns, built from an episode's recorded commands.

Per arm (arms in the episode's order, `meta["arms"]`, or as chosen), concatenated:
- `joint`: the joint position commands `q_cmd` (7) [rad] + the gripper command (1) [m];
- `ee_abs`: the commanded TCP position (3) [m] in the world frame + its rotation as 6D, the
  first two columns of R_world_cmd (6) + the gripper command (1) [m]: 10 per arm;
- `ee_delta`: the change of the commanded TCP from this output step to the next, in the
  world frame: position p[k+1] - p[k] (3) [m] + rotation R[k+1] R[k]^T as 6D (6; the
  identity is 1, 0, 0, 0, 1, 0) + the gripper command itself (1) [m], which is a set point,
  not a delta. The last step's delta is zero (hold). Replaying from the first command:
  p[k+1] = p[k] + dp[k], R[k+1] = dR[k] R[k] (`integrate_ee_delta`);
- `raw`: the recorded `action/...` series as they are (flattened), all or those chosen.
6D keeps rotations continuous (no wrap of a rotation vector at pi, no quaternion sign).
The components become `action/<arm>/<component>` series of the exported episode, so every
writer lays them out the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unsnap.errors import ConfigError
from unsnap.teleop.export.rotations import matrix_from_rot6d, rot6d_from_matrix
from unsnap.teleop.recorder import Episode

ACTION_SPACES = ("raw", "joint", "ee_abs", "ee_delta")

# (component, unit) per arm, in order, for each built space.
COMPONENTS: dict[str, list[tuple[str, str]]] = {
    "joint": [("q_cmd", "rad"), ("gripper", "m (commanded finger opening)")],
    "ee_abs": [
        ("abs_pos", "m (commanded TCP position, world frame)"),
        ("abs_rot_6d", "6D rotation: first two columns of R_world_cmd"),
        ("gripper", "m (commanded finger opening)"),
    ],
    "ee_delta": [
        ("rel_pos", "m (change of the commanded TCP position per step, world frame)"),
        ("rel_rot_6d", "6D rotation: first two columns of R[k+1] R[k]^T (world frame)"),
        ("gripper", "m (commanded finger opening, absolute)"),
    ],
}


@dataclass(frozen=True)
class ActionSpace:
    """Which action vector to export. `name` in ACTION_SPACES; `arms` (built spaces only):
    the arms to include (default: the episode's `meta["arms"]`)."""

    name: str = "raw"
    arms: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.name not in ACTION_SPACES:
            raise ConfigError(
                f"unknown action space {self.name!r}; choose one of {', '.join(ACTION_SPACES)}",
                field="action_space",
            )
        if self.arms is not None and not self.arms:
            raise ConfigError("no arms chosen", field="arms")

    def arms_of(self, ep: Episode, *, source: str | None = None) -> list[str]:
        known = [str(a) for a in ep.meta.get("arms") or []] or sorted(
            {k.split("/")[1] for k in ep.series if k.startswith("action/") and k.count("/") == 2}
        )
        if self.arms is None:
            return known
        unknown = [a for a in self.arms if a not in known]
        if unknown:
            raise ConfigError(
                f"unknown arms {unknown}; the episode has {known}", source=source, field="arms"
            )
        return list(self.arms)

    def keys(self, arms: list[str]) -> list[str]:
        """The action series this space makes, in the order of the action vector."""
        return [f"action/{a}/{c}" for a in arms for c, _ in COMPONENTS[self.name]]

    def apply(self, ep: Episode, *, source: str | None = None) -> tuple[Episode, list[str]]:
        """`ep` with its `action/...` series replaced by this space's (raw: unchanged), and
        the action keys in order (raw: [] meaning all)."""
        if self.name == "raw":
            return ep, []
        arms = self.arms_of(ep, source=source)
        built: dict[str, np.ndarray] = {}
        units = dict(ep.meta.get("units", {}))
        for arm in arms:
            for key, a in _arm_actions(self.name, ep, arm, source=source).items():
                built[f"action/{arm}/{key}"] = a
        for arm in arms:
            for c, unit in COMPONENTS[self.name]:
                units[f"action/{arm}/{c}"] = unit
        series = {k: v for k, v in ep.series.items() if not k.startswith("action/")}
        series.update(built)
        meta = {**ep.meta, "units": units, "action_space": self.name}
        return Episode(series, meta), self.keys(arms)


def _need(ep: Episode, key: str, space: str, source: str | None) -> np.ndarray:
    if key not in ep.series:
        raise ConfigError(f"action space {space} needs the series {key}", source=source, field=key)
    return np.asarray(ep.series[key], dtype=np.float64)


def _arm_actions(space: str, ep: Episode, arm: str, *, source: str | None) -> dict[str, np.ndarray]:
    n = ep.n
    grip = _need(ep, f"action/{arm}/gripper_target", space, source).reshape(n, 1)
    if space == "joint":
        q = _need(ep, f"action/{arm}/q_cmd", space, source).reshape(n, -1)
        return {"q_cmd": q, "gripper": grip}
    T = _need(ep, f"action/{arm}/T_world_cmd", space, source)
    if T.shape[1:] != (4, 4) or not np.all(np.isfinite(T)):
        raise ConfigError(
            "commanded TCP poses must be finite 4x4 transforms",
            source=source,
            field=f"action/{arm}/T_world_cmd",
        )
    p, R = T[:, :3, 3], T[:, :3, :3]
    if space == "ee_abs":
        return {"abs_pos": p, "abs_rot_6d": rot6d_from_matrix(R), "gripper": grip}
    dp = np.zeros_like(p)
    dp[:-1] = p[1:] - p[:-1]
    dR = np.broadcast_to(np.eye(3), R.shape).copy()
    dR[:-1] = R[1:] @ np.swapaxes(R[:-1], 1, 2)
    return {"rel_pos": dp, "rel_rot_6d": rot6d_from_matrix(dR), "gripper": grip}


def integrate_ee_delta(
    p0: np.ndarray, R0: np.ndarray, rel_pos: np.ndarray, rel_rot_6d: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Replay ee_delta actions from the command (p0 (3,), R0 (3, 3)): positions (n, 3) and
    rotations (n, 3, 3) of the commands at each step, the first being (p0, R0)."""
    n = len(rel_pos)
    p = np.empty((n, 3))
    R = np.empty((n, 3, 3))
    p[0], R[0] = p0, R0
    dR = matrix_from_rot6d(rel_rot_6d)
    for k in range(n - 1):
        p[k + 1] = p[k] + rel_pos[k]
        R[k + 1] = dR[k] @ R[k]
    return p, R
