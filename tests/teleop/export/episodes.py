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
