"""Episodes as a LeRobot dataset: unsnap turns them into a frame plan (`lerobot_writer.py`),
which LeRobot's own environment writes with `LeRobotDataset` (see docs/lerobot.md).

LeRobot cannot share unsnap's environment: every lerobot from 0.4 on needs numpy >= 2 (0.4.x
through rerun-sdk >= 0.24, 0.5+ directly, with Python >= 3.12), unsnap needs numpy < 2
(MediaPipe 0.10.21). So the dataset is written by the interpreter named in
`UNSNAP_LEROBOT_PYTHON` (a Python 3.12 environment with `lerobot[dataset]`), in its own
process, from files. Where `lerobot` imports in this interpreter, it is used here instead.

Features written (float32, one row per recorded sample at the episode's fixed rate):
- `observation.state` (D,): every non-image, non-depth `obs/...` series, flattened and concatenated in
  sorted key order; non-finite values (a lost hand's pose) become 0 and a per-series flag
  `observation.missing.<name>` (1,) is 1 where they were;
- `observation.images.<name>` (H, W, 3) uint8 for camera frames, as LeRobot's image writer
  takes only 3-channel uint8: a grey frame (H, W, 1) is replicated to 3 equal channels, an
  RGBA frame (H, W, 4) loses its alpha; the feature's `info` says so
  (`unsnap.recorded_channels`, `unsnap.conversion`); a recorded camera's colour is
  `observation.images.<cam>_image`; its depth frames are left out;
- `action` (A,): the chosen `action/...` series, flattened and concatenated.
Element names (`right_q.0`, ...) are in the dataset's `info.json`; the task string is the
episode's `task` metadata or a description of the fix-and-disassemble session.
"""

from __future__ import annotations

import importlib.util
import math
import os
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from unsnap.errors import ConfigError, MissingDependencyError, UnsnapError
from unsnap.teleop.export import lerobot_writer
from unsnap.teleop.export.inputs import Source
from unsnap.teleop.export.layout import Layout, concat, flat_name, is_depth, is_image, slots
from unsnap.teleop.export.lerobot_writer import Plan, PlanEpisode

DEFAULT_TASK = "fix the housing with one arm, then pull the front cover off along the arrows"
ROBOT_TYPE = "dual_iiwa14_hande"
PYTHON_ENV = "UNSNAP_LEROBOT_PYTHON"
INSTALL_HINT = (
    "LeRobot needs numpy >= 2 and unsnap numpy < 2, so give it its own Python 3.12 environment "
    "(python3.12 -m venv ~/lerobot-env && ~/lerobot-env/bin/pip install 'lerobot[dataset]"
    ">=0.7.1,<0.8') and name its interpreter in UNSNAP_LEROBOT_PYTHON "
    "(export UNSNAP_LEROBOT_PYTHON=~/lerobot-env/bin/python); see docs/lerobot.md"
)
_CONVERSIONS = {
    1: "grey (H, W, 1) replicated to 3 equal channels",
    4: "RGBA (H, W, 4): alpha dropped",
}
_PROBE = "import importlib.util, sys; sys.exit(importlib.util.find_spec('lerobot') is None)"


class LeRobotWriteError(UnsnapError, RuntimeError):
    """LeRobot's environment could not write the dataset; the message has its last words."""


@dataclass(frozen=True)
class Backend:
    """Who writes the dataset: `python` (LeRobot's environment), or this process if None."""

    python: Path | None


def require_lerobot() -> Backend:
    """The interpreter in `UNSNAP_LEROBOT_PYTHON` if set (checked to have lerobot), else this
    process if lerobot imports here; otherwise `MissingDependencyError` saying how to set up."""
    named = os.environ.get(PYTHON_ENV)
    if named:
        python = Path(named).expanduser()
        try:
            probe = subprocess.run(
                [str(python), "-I", "-c", _PROBE], capture_output=True, timeout=120
            )
        except (OSError, subprocess.TimeoutExpired) as e:
            raise ConfigError(
                f"cannot run it as the LeRobot environment's Python: {e}",
                source=str(python),
                field=PYTHON_ENV,
            ) from None
        if probe.returncode != 0:
            raise MissingDependencyError(
                "lerobot",
                "lerobot",
                f"Exporting a LeRobot dataset with {python}",
                hint=INSTALL_HINT,
            )
        return Backend(python)
    if importlib.util.find_spec("lerobot") is not None:
        return Backend(None)
    raise MissingDependencyError(
        "lerobot", "lerobot", "Exporting demonstrations as a LeRobot dataset", hint=INSTALL_HINT
    )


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


def as_rgb(frames: np.ndarray, *, key: str, source: str) -> np.ndarray:
    """(n, H, W, 3) uint8 from camera frames (n, H, W, C), C in 1, 3, 4, of values in
    [0, 255] (the recorder stores floats): grey is replicated, RGBA loses its alpha."""
    if not np.all(np.isfinite(frames)) or frames.min() < 0 or frames.max() > 255:
        raise ConfigError("camera frames must hold values in [0, 255]", source=source, field=key)
    pixels = np.rint(frames).astype(np.uint8)
    channels = pixels.shape[-1]
    if channels == 1:
        return np.repeat(pixels, 3, axis=-1)
    if channels == 4:
        return np.ascontiguousarray(pixels[..., :3])
    return pixels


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
    # Depth frames are not exported to LeRobot (its image features are 3-channel uint8).
    state_keys = [
        k
        for k in layout.obs_keys
        if not is_image(k, layout.shapes[k]) and not is_depth(k, layout.shapes[k])
    ]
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
        h, w, c = layout.shapes[k]
        feat: dict[str, Any] = {
            "dtype": "image",
            "shape": (h, w, 3),
            "names": ["height", "width", "channels"],
        }
        if c in _CONVERSIONS:
            feat["info"] = {"unsnap.recorded_channels": c, "unsnap.conversion": _CONVERSIONS[c]}
        feats[f"observation.images.{flat_name(k)}"] = feat
    return feats, state_keys, image_keys, missing


def episode_frames(
    source: Source, layout: Layout, state_keys: list[str], image_keys: list[str], missing: list[str]
) -> dict[str, np.ndarray]:
    """One episode as LeRobot features: name -> (n, *feature shape) float32 or uint8."""
    ep, n = source.episode, source.n
    state = concat(ep.series, slots(state_keys, layout.shapes, layout.units), n)
    out = {
        "observation.state": np.where(np.isfinite(state), state, 0.0).astype(np.float32),
        "action": concat(ep.series, layout.action_slots(), n).astype(np.float32),
    }
    for k in missing:
        lost = ~np.all(np.isfinite(ep.series[k].reshape(n, -1)), axis=1)
        out[f"observation.missing.{flat_name(k)}"] = lost.astype(np.float32)[:, None]
    for k in image_keys:
        out[f"observation.images.{flat_name(k)}"] = as_rgb(
            ep.series[k], key=k, source=str(source.path)
        )
    return out


def write_plan(sources: list[Source], layout: Layout, folder: Path, *, repo_id: str) -> Plan:
    """Write the frame plan of `sources` into the existing, empty `folder`."""
    fps = fixed_rate(sources)
    feats, state_keys, image_keys, missing = features(sources, layout)
    episodes = []
    for i, s in enumerate(sources):
        name = f"episode_{i:06d}.npz"
        np.savez(folder / name, **episode_frames(s, layout, state_keys, image_keys, missing))
        episodes.append(PlanEpisode(name, str(s.episode.meta.get("task", DEFAULT_TASK)), s.n))
    plan = Plan(folder, repo_id, fps, ROBOT_TYPE, feats, episodes)
    lerobot_writer.save_plan(plan)
    return plan


def _run_writer(python: Path, plan: Plan, stage: Path) -> None:
    script = Path(lerobot_writer.__file__)
    # -I keeps the script's folder (which has this module, named lerobot.py) off sys.path.
    cmd = [str(python), "-I", str(script), str(plan.folder), str(stage)]
    done = subprocess.run(cmd, capture_output=True, text=True)
    if done.returncode == lerobot_writer.EXIT_NO_LEROBOT:
        raise MissingDependencyError(
            "lerobot", "lerobot", f"Exporting a LeRobot dataset with {python}", hint=INSTALL_HINT
        )
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(nothing on stderr)"])[-1]
        raise LeRobotWriteError(
            f"LeRobot's environment ({python}) could not write the dataset "
            f"(exit status {done.returncode}): {last}"
        )


def write_lerobot(
    sources: list[Source], stage: Path, layout: Layout, *, repo_id: str = "unsnap/demos"
) -> Path:
    """Create a LeRobot dataset rooted at `stage` (which must not exist yet)."""
    backend = require_lerobot()
    with tempfile.TemporaryDirectory(dir=stage.parent, prefix=".lerobot-plan-") as tmp:
        plan = write_plan(sources, layout, Path(tmp), repo_id=repo_id)
        if backend.python is None:
            lerobot_writer.write_dataset(plan, stage)
        else:
            _run_writer(backend.python, plan, stage)
    return stage
