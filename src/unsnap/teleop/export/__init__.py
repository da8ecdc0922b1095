"""Recorded episodes as imitation-learning datasets: robomimic's HDF5 layout (default, h5py)
or a LeRobot dataset (optional `lerobot` package). `export_episodes` validates every input
first, writes into a staging folder and renames it into place, so an error writes nothing.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

from unsnap.errors import ConfigError
from unsnap.teleop.export.inputs import read_all
from unsnap.teleop.export.layout import Layout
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
) -> ExportSummary:
    """Export `episodes` (files or folders of `.npz` episodes) to the folder `out`.

    actions: the `action/...` series to concatenate into the action vector (default: all).
    include_failed: keep failed sessions (their `success` flag is false) or drop them.
    """
    t0 = time.perf_counter()
    if format not in FORMATS:
        raise ConfigError(
            f"unknown format {format!r}; choose one of {', '.join(FORMATS)}", field="format"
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
    layout = Layout.of(sources, actions)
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
        seconds=time.perf_counter() - t0,
    )


__all__ = ["FORMATS", "ExportSummary", "RobomimicOptions", "export_episodes"]
