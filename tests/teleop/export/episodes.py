"""Synthetic episodes with the series a session records, built by code."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from unsnap.geometry.se3 import make_transform
from unsnap.teleop.recorder import EpisodeRecorder

UNITS = {
    "obs/right/q": "rad",
    "obs/right/wrench_world": "N, N m",
    "obs/right/gripper_width": "m",
    "action/right/q_cmd": "rad",
    "truth/front_cover/pose": "m, wxyz",
}


def make_episode(
    path: Path,
    *,
    n: int = 40,
    seed: int = 0,
    success: bool = True,
    period: float = 0.02,
    camera: bool = False,
    extra_key: str | None = None,
) -> Path:
    rng = np.random.default_rng(seed)
    rec = EpisodeRecorder(period=period, units=UNITS)
    for i in range(n):
        t = i * period
        s = {}
        for arm in ("left", "right"):
            s[f"obs/{arm}/q"] = rng.normal(size=7)
            s[f"obs/{arm}/dq"] = rng.normal(size=7)
            s[f"obs/{arm}/wrench_world"] = rng.normal(size=6) * 10
            s[f"obs/{arm}/gripper_width"] = rng.uniform(0, 0.05)
            s[f"obs/{arm}/T_world_tcp"] = make_transform(p=rng.normal(size=3))
            s[f"action/{arm}/q_cmd"] = rng.normal(size=7)
            s[f"action/{arm}/T_world_cmd"] = make_transform(p=rng.normal(size=3))
            s[f"action/{arm}/gripper_target"] = rng.uniform(0, 0.05)
        lost = i % 7 == 3
        s["obs/hand/T_world_target"] = (
            np.full((4, 4), np.nan) if lost else make_transform(p=rng.normal(size=3))
        )
        s["obs/hand/grip_closed"] = float(i > n // 2)
        s["obs/phase"] = float(i * 8 // n)
        s["truth/front_cover/pose"] = np.concatenate([rng.normal(size=3), [1.0, 0, 0, 0]])
        if camera:
            s["obs/camera/rgb"] = rng.integers(0, 256, size=(12, 16, 3))
        if extra_key:
            s[extra_key] = 0.0
        rec.record(t, s)
    meta = {
        "success": success,
        "failure": None if success else "SLIPPED",
        "method": "proposed",
        "seed": seed,
        "control_period_s": 0.002,
        "arms": ["left", "right"],
    }
    return rec.save(path, meta)


def smooth_pose(t: float, arm: int) -> np.ndarray:
    """A commanded TCP moving smoothly: position on a slow curve [m], rotation turning about
    a tilted axis (never more than ~1 rad from the start)."""
    from scipy.spatial.transform import Rotation

    p = np.array([0.4 + 0.1 * np.sin(t), 0.2 * arm - 0.1 + 0.05 * t, 0.3 + 0.02 * np.cos(2 * t)])
    axis = np.array([0.3, 0.2 + 0.1 * arm, 1.0])
    R = Rotation.from_rotvec(axis / np.linalg.norm(axis) * 0.8 * np.sin(t)).as_matrix()
    return make_transform(R, p)


def make_smooth_episode(
    path: Path, *, n: int = 501, period: float = 0.002, success: bool = True, t0: float = 0.0
) -> Path:
    """Two arms at 500 Hz: joints linear in time, commands on smooth curves, the gripper
    command and the phase stepping at t = 0.5 s, the hand lost for 0.1-0.2 s."""
    rec = EpisodeRecorder(period=period, units=UNITS)
    for i in range(n):
        t = t0 + i * period
        s = {}
        for a, arm in enumerate(("left", "right")):
            s[f"obs/{arm}/q"] = np.arange(7) * 0.1 + t * (1 + a)
            s[f"obs/{arm}/gripper_width"] = 0.05 - 0.02 * t
            s[f"obs/{arm}/T_world_tcp"] = smooth_pose(t - 0.01, a)
            s[f"action/{arm}/q_cmd"] = np.arange(7) * 0.1 + (t + 0.01) * (1 + a)
            s[f"action/{arm}/T_world_cmd"] = smooth_pose(t, a)
            s[f"action/{arm}/gripper_target"] = 0.05 if t < t0 + 0.5 else 0.01
        lost = t0 + 0.1 <= t < t0 + 0.2
        s["obs/hand/T_world_target"] = np.full((4, 4), np.nan) if lost else smooth_pose(t, 1)
        s["obs/hand/grip_closed"] = float(t >= t0 + 0.5)
        s["obs/phase"] = 2.0 if t < t0 + 0.5 else 3.0
        s["truth/front_cover/pose"] = np.array([0.5, 0.0, 0.1 + 0.01 * t, 1.0, 0, 0, 0])
        rec.record(t, s)
    meta = {
        "success": success,
        "failure": None if success else "SLIPPED",
        "method": "proposed",
        "control_period_s": 0.002,
        "arms": ["left", "right"],
    }
    return rec.save(path, meta)
