"""Recorded episodes as imitation-learning datasets: robomimic's HDF5 layout (default, h5py)
or a LeRobot dataset (optional `lerobot` package). `export_episodes` validates every input
first, resamples it (`resample.py`), builds the chosen action space (`action_space.py`),
writes into a staging folder and renames it into place, so an error writes nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from unsnap.errors import ConfigError
from unsnap.teleop.export import cameras
from unsnap.teleop.export.action_space import ACTION_SPACES, ActionSpace
from unsnap.teleop.export.inputs import Source, read_all
from unsnap.teleop.export.layout import Layout
from unsnap.teleop.export.resample import resample
from unsnap.teleop.export.robomimic import RobomimicOptions, write_robomimic
from unsnap.teleop.export.staging import check_out, staged

FORMATS = ("robomimic", "lerobot")


@dataclass(frozen=True)
class ExportSummary:
    format: str
    out: Path
    episodes: int
    samples: int
    successes: int
    bytes: int
    interrupted: int
    seconds: float


def export_episodes(
    episodes: list[Path],
    *,
    out: Path,
    format: str = "robomimic",
    overwrite: bool = False,
    actions: list[str] | None = None,
    robomimic: RobomimicOptions | None = None,
    repo_id: str = "unsnap/demos",
    include_failed: bool = True,
    rate: float | None = None,
    action_space: ActionSpace | None = None,
) -> ExportSummary:
    """Export `episodes` (files or folders of `.npz` episodes) to the folder `out`.

    actions: with the `raw` action space, the `action/...` series to concatenate into the
    action vector (default: all).
    include_failed: keep failed sessions (their `success` flag is false) or drop them.
    rate: [Hz] resample every episode to this rate on its recorded timeline (states linear,
    rotations slerp, the gripper command and the phase held; see `resample.py`); None keeps
    the recorded rate.
    action_space: the action vector (`joint`, `ee_abs`, `ee_delta` or `raw`, the default).
    """
    t0 = time.perf_counter()
    if format not in FORMATS:
        raise ConfigError(
            f"unknown format {format!r}; choose one of {', '.join(FORMATS)}", field="format"
        )
    space = action_space or ActionSpace()
    if actions and space.name != "raw":
        raise ConfigError(
            f"choosing action series is for the raw action space, not {space.name}",
            field="actions",
        )
    if format == "lerobot" and robomimic is not None and robomimic.normalize:
        raise ConfigError(
            "normalising is for robomimic; LeRobot computes its own statistics",
            field="normalize",
        )
    out = Path(out)
    check_out(out, overwrite=overwrite)
    if format == "lerobot":
        from unsnap.teleop.export.lerobot import require_lerobot

        require_lerobot()  # fail before reading anything when it is missing
    sources = read_all(list(episodes))
    if not include_failed:
        sources = [s for s in sources if s.success]
        if not sources:
            raise ConfigError("none of the episodes succeeded", field="include_failed")
    sources, keys = prepare(sources, rate=rate, action_space=space)
    layout = Layout.of(sources, keys or actions)
    with staged(out, overwrite=overwrite) as stage:
        if format == "robomimic":
            write_robomimic(sources, stage, layout, robomimic or RobomimicOptions())
        else:
            from unsnap.teleop.export.lerobot import write_lerobot

            write_lerobot(sources, stage, layout, repo_id=repo_id)
    size = sum(p.stat().st_size for p in out.rglob("*") if p.is_file())
    return ExportSummary(
        format=format,
        out=out,
        episodes=len(sources),
        samples=sum(s.n for s in sources),
        successes=sum(s.success for s in sources),
        bytes=size,
        interrupted=sum(s.interrupted for s in sources),
        seconds=time.perf_counter() - t0,
    )


def prepare(
    sources: list[Source], *, rate: float | None, action_space: ActionSpace
) -> tuple[list[Source], list[str]]:
    """The sources resampled to `rate` and with `action_space`'s action series, and that
    space's action keys in order ([] for raw: all). Camera frames are held onto the
    resampled timeline as `obs/<cam>/image` and `obs/<cam>/depth` (see `cameras.py`)."""
    out: list[Source] = []
    keys: list[str] = []
    for s in sources:
        ep, frames = cameras.split(s.episode)
        if rate is not None:
            ep = resample(ep, rate, source=str(s.path))
        ep = cameras.attach(ep, frames)
        ep, keys = action_space.apply(ep, source=str(s.path))
        out.append(Source(s.path, ep))
    return out, keys


__all__ = [
    "ACTION_SPACES",
    "FORMATS",
    "ActionSpace",
    "ExportSummary",
    "RobomimicOptions",
    "export_episodes",
    "prepare",
]
