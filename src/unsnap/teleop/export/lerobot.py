"""Episodes as a LeRobot dataset, through the `lerobot` package (optional extra).

lerobot is not a dependency of unsnap: `pip install lerobot` pulls a CUDA build of torch of
several GB. Install it in its own environment, CPU-only torch first so pip keeps it:

    pip install torch torchvision --index-url https://download.pytorch.org/whl/cpu
    pip install lerobot
    pip install -e /path/to/unsnap

Features written (float32, one row per recorded sample at the episode's fixed rate):
- `observation.state` (D,): every non-image `obs/...` series, flattened and concatenated in
  sorted key order; non-finite values (a lost hand's pose) become 0 and a per-series flag
  `observation.missing.<name>` (1,) is 1 where they were;
- `observation.images.<name>` (H, W, C) uint8 for camera frames;
- `action` (A,): the chosen `action/...` series, flattened and concatenated.
Element names (`right_q.0`, ...) are in the dataset's `info.json`; the task string is the
episode's `task` metadata or a description of the fix-and-disassemble session.
"""

from __future__ import annotations

import inspect
import math
from pathlib import Path
from typing import Any

import numpy as np

from unsnap.errors import ConfigError, MissingDependencyError
from unsnap.teleop.export.inputs import Source
from unsnap.teleop.export.layout import Layout, concat, flat_name, is_image, slots

DEFAULT_TASK = "fix the housing with one arm, then pull the front cover off along the arrows"
INSTALL_HINT = (
    "It is an optional extra that pulls torch; install it in its own environment, CPU torch "
    "first: pip install torch torchvision --index-url https://download.pytorch.org/whl/cpu "
    "&& pip install lerobot"
)


def import_lerobot_dataset() -> Any:
    """`LeRobotDataset` from whichever module path this lerobot version uses."""
    try:
        from lerobot.datasets.lerobot_dataset import LeRobotDataset
    except ImportError:
        try:
            from lerobot.common.datasets.lerobot_dataset import LeRobotDataset
        except ImportError:
            raise MissingDependencyError(
                "lerobot",
                "lerobot",
                "Exporting demonstrations as a LeRobot dataset",
                hint=INSTALL_HINT,
            ) from None
    return LeRobotDataset


def fixed_rate(sources: list[Source]) -> int:
    """The integer frame rate [Hz] every episode is sampled at (LeRobot needs one)."""
    period = float(sources[0].episode.meta.get("period_s", 0.0))
    if period <= 0:
        raise ConfigError("episode metadata has no period_s", source=str(sources[0].path))
    fps = round(1.0 / period)
    if abs(1.0 / period - fps) > 1e-6:
        raise ConfigError(
            f"sample period {period} s is not 1/integer Hz, which LeRobot needs",
            source=str(sources[0].path),
            field="period_s",
        )
    for s in sources:
        t = s.episode.series["t"]
        ideal = t[0] + np.arange(len(t)) / fps
        if np.max(np.abs(t - ideal)) > 0.25 / fps:
            raise ConfigError(
                f"samples are not at a fixed {fps} Hz (LeRobot needs a fixed rate)",
                source=str(s.path),
                field="t",
            )
    return fps


def _element_names(layout: Layout, keys: list[str]) -> list[str]:
    out: list[str] = []
    for k in keys:
        size = math.prod(layout.shapes[k])
        out.extend(f"{flat_name(k)}.{i}" for i in range(size))
    return out


def features(
    sources: list[Source], layout: Layout
) -> tuple[dict[str, Any], list[str], list[str], list[str]]:
    """(features, state keys, image keys, keys with missing values)."""
    state_keys = [k for k in layout.obs_keys if not is_image(k, layout.shapes[k])]
    image_keys = [k for k in layout.obs_keys if is_image(k, layout.shapes[k])]
    missing = [
        k for k in state_keys if any(not np.all(np.isfinite(s.episode.series[k])) for s in sources)
    ]
    feats: dict[str, Any] = {
        "observation.state": {
            "dtype": "float32",
            "shape": (sum(math.prod(layout.shapes[k]) for k in state_keys),),
            "names": _element_names(layout, state_keys),
        },
        "action": {
            "dtype": "float32",
            "shape": (sum(math.prod(layout.shapes[k]) for k in layout.action_keys),),
            "names": _element_names(layout, layout.action_keys),
        },
    }
    for k in missing:
        feats[f"observation.missing.{flat_name(k)}"] = {
            "dtype": "float32",
            "shape": (1,),
            "names": None,
        }
    for k in image_keys:
        feats[f"observation.images.{flat_name(k)}"] = {
            "dtype": "image",
            "shape": layout.shapes[k],
            "names": ["height", "width", "channels"],
        }
    return feats, state_keys, image_keys, missing


def _call(fn: Any, *args: Any, task: str, **kw: Any) -> Any:
    """Call a lerobot method that takes `task` as a keyword in some versions."""
    if "task" in inspect.signature(fn).parameters:
        kw["task"] = task
    return fn(*args, **kw)


def write_lerobot(
    sources: list[Source], stage: Path, layout: Layout, *, repo_id: str = "unsnap/demos"
) -> Path:
    """Create a LeRobot dataset rooted at `stage` (which must not exist yet)."""
    LeRobotDataset = import_lerobot_dataset()
    fps = fixed_rate(sources)
    feats, state_keys, image_keys, missing = features(sources, layout)
    ds = LeRobotDataset.create(
        repo_id=repo_id,
        fps=fps,
        features=feats,
        root=stage,
        robot_type="dual_iiwa14_hande",
        use_videos=False,
    )
    state_slots = slots(state_keys, layout.shapes, layout.units)
    takes_task = "task" in inspect.signature(ds.add_frame).parameters
    for s in sources:
        ep, n = s.episode, s.n
        task = str(ep.meta.get("task", DEFAULT_TASK))
        state = concat(ep.series, state_slots, n)
        action = concat(ep.series, layout.action_slots(), n)
        flags = {k: ~np.all(np.isfinite(ep.series[k].reshape(n, -1)), axis=1) for k in missing}
        state = np.where(np.isfinite(state), state, 0.0).astype(np.float32)
        for i in range(n):
            frame: dict[str, Any] = {
                "observation.state": state[i],
                "action": action[i].astype(np.float32),
            }
            for k in missing:
                frame[f"observation.missing.{flat_name(k)}"] = np.array(
                    [flags[k][i]], dtype=np.float32
                )
            for k in image_keys:
                frame[f"observation.images.{flat_name(k)}"] = ep.series[k][i].astype(np.uint8)
            if takes_task:
                ds.add_frame(frame, task=task)
            else:
                frame["task"] = task
                ds.add_frame(frame)
        _call(ds.save_episode, task=task)
    if hasattr(ds, "finalize"):
        ds.finalize()
    return stage
