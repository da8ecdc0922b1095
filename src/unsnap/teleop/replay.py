"""Replay a recorded episode: re-drive a fresh simulated cell with the recorded joint and
gripper commands at their recorded times, and compare the joints it reaches with the
recorded ones."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import F64
from unsnap.robots.sim.sim import SimCell
from unsnap.teleop.recorder import Episode


@dataclass(frozen=True)
class ReplayResult:
    t: F64  # (n,) [s] the episode's sample times
    q_recorded: dict[str, F64]  # arm -> (n, 7) [rad]
    q_replayed: dict[str, F64]  # arm -> (n, 7) [rad]

    def max_error(self) -> float:
        """Largest joint difference over all arms and samples [rad]."""
        return max(
            float(np.abs(self.q_replayed[a] - self.q_recorded[a]).max()) for a in self.q_recorded
        )


def replay(episode: Episode, cell: SimCell, *, t0: float = 0.0) -> ReplayResult:
    """Send each sample's `action/<arm>/q_cmd` and gripper target to `cell` at the sample's
    time and step to the next sample. `cell` must be built like the recorded one (same
    seed and appliance); `t0` is the session's start time in cell time."""
    s = episode.series
    if "t" not in s or episode.n < 2:
        raise ConfigError("episode has fewer than two samples", field="t")
    arms = [a for a in cell.arms if f"action/{a}/q_cmd" in s]
    if not arms:
        raise ConfigError(
            f"episode has no joint commands for the cell's arms {list(cell.arms)}", field="action"
        )
    t = s["t"]
    out = {a: np.zeros((episode.n, 7)) for a in arms}
    dt = cell.timestep
    for i in range(episode.n):
        target = t0 + t[i]
        while cell.t < target - 0.5 * dt:
            cell.step()
        for a in arms:
            out[a][i] = cell.arms[a].read_state().q
            cell.arms[a].send_joint_command(s[f"action/{a}/q_cmd"][i])
            key = f"action/{a}/gripper_target"
            if key in s:
                g = cell.grippers[a]
                w = float(s[key][i])
                if abs(w - g.target_width) > 1e-6:
                    force = g.max_force if w < g.width() else g.min_force
                    g.move(w, g.max_speed * 0.5, force)
    return ReplayResult(t, {a: s[f"obs/{a}/q"] for a in arms}, out)
