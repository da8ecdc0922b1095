"""Reading the episodes to export: every input must be an unsnap episode (`.npz` with its
`.json` beside it), and all of them must have the same series with the same shapes. Every
check runs before anything is written; an error names the offending file."""

from __future__ import annotations

import json
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from unsnap.errors import ConfigError
from unsnap.teleop.export.cameras import camera_keys, check_cameras
from unsnap.teleop.recorder import Episode, load_episode, parts_of

GROUPS = ("obs", "action", "truth")


@dataclass(frozen=True)
class Source:
    """One loaded episode and the file it came from."""

    path: Path
    episode: Episode

    @property
    def n(self) -> int:
        return self.episode.n

    @property
    def success(self) -> bool:
        return bool(self.episode.meta.get("success", False))

    @property
    def interrupted(self) -> bool:
        """The recording was cut off (a killed run's chunks): not the whole session."""
        return self.episode.meta.get("complete") is False


def expand(paths: list[Path]) -> list[Path]:
    """Episodes to read: each path as given, a directory as its `*.npz` files and the
    `.parts` folders of interrupted recordings that have no `.npz` (sorted). The path given
    to `unsnap demo --record` (no suffix) names its `.npz` or, when the run was killed, its
    `.parts` folder, which is one episode. A path given twice is an error (it would
    duplicate a demonstration)."""
    out: list[Path] = []
    for p in paths:
        p = Path(p)
        parts = parts_of(p)
        if parts is not None:
            out.append(parts)
        elif p.is_dir():
            found = sorted(
                [*p.glob("*.npz"), *(d for d in p.glob("*.parts") if parts_of(d) is not None)]
            )
            found = [f for f in found if f.suffix == ".npz" or not f.with_suffix(".npz").exists()]
            if not found:
                raise ConfigError("directory holds no episode (.npz) files", source=str(p))
            out.extend(found)
        elif not p.suffix and p.with_suffix(".npz").exists():
            out.append(p.with_suffix(".npz"))
        else:
            out.append(p)
    # An episode named by both its files (as `runs/*` expands) is one episode; the same
    # episode named twice otherwise would duplicate a demonstration.
    seen: dict[Path, Path] = {}
    unique: list[Path] = []
    for p in out:
        key = p.with_suffix(".npz").resolve()
        if key in seen:
            if {p.suffix, seen[key].suffix} == {".npz", ".json"}:
                continue
            raise ConfigError(f"episode given twice (also as {seen[key]})", source=str(p))
        seen[key] = p
        unique.append(p)
    out = unique
    if not out:
        raise ConfigError("no episodes given", field="episodes")
    return out


def read_one(path: Path) -> Source:
    """Load one episode; anything that is not an unsnap episode raises `ConfigError` naming
    the file."""
    if not path.exists():
        raise ConfigError("file not found", source=str(path))
    interrupted = path.suffix == ".parts" and path.is_dir()
    if path.suffix not in (".npz", ".json") and not interrupted:
        raise ConfigError(
            "not an unsnap episode: expected a .npz file with its .json metadata beside it",
            source=str(path),
        )
    try:
        ep = load_episode(path)
    except ConfigError:
        raise
    except (zipfile.BadZipFile, json.JSONDecodeError, OSError, ValueError, KeyError) as e:
        raise ConfigError(
            f"not an unsnap episode (cannot be read: {type(e).__name__}: {e})", source=str(path)
        ) from None
    src = str(path if interrupted else path.with_suffix(".npz"))
    if "t" not in ep.series:
        raise ConfigError("episode has no time series 't'", source=src)
    n = ep.n
    if n < 1:
        raise ConfigError("episode has no samples", source=src)
    check_cameras(ep.series, source=src)  # frames run on their own timelines
    cams = set(camera_keys(ep.series))
    for k, v in ep.series.items():
        if k in cams:
            continue
        if v.shape[:1] != (n,):
            raise ConfigError(f"series has {v.shape[0]} samples, 't' has {n}", source=src, field=k)
        if k != "t" and k.split("/", 1)[0] not in GROUPS:
            raise ConfigError(
                f"series key outside the groups {', '.join(GROUPS)}", source=src, field=k
            )
        if not np.issubdtype(v.dtype, np.number) and v.dtype != np.bool_:
            raise ConfigError(f"series is not numeric ({v.dtype})", source=src, field=k)
    if not any(k.startswith("action/") for k in ep.series):
        raise ConfigError("episode has no action/ series", source=src)
    if not any(k.startswith("obs/") for k in ep.series):
        raise ConfigError("episode has no obs/ series", source=src)
    t = ep.series["t"]
    if n > 1 and not np.all(np.diff(t) > 0):
        raise ConfigError("times are not strictly increasing", source=src, field="t")
    return Source(path if interrupted else path.with_suffix(".npz"), ep)


def read_all(paths: list[Path]) -> list[Source]:
    """Load every input and check they agree: same series keys with the same per-sample
    shapes as the first one."""
    sources = [read_one(p) for p in expand(paths)]
    first = sources[0]
    ref = {k: v.shape[1:] for k, v in first.episode.series.items()}
    for s in sources[1:]:
        got = {k: v.shape[1:] for k, v in s.episode.series.items()}
        if got.keys() != ref.keys():
            diff = sorted(set(got) ^ set(ref))
            raise ConfigError(f"series differ from {first.path.name}'s: {diff}", source=str(s.path))
        for k, shape in got.items():
            if shape != ref[k]:
                raise ConfigError(
                    f"sample shape {shape} differs from {first.path.name}'s {ref[k]}",
                    source=str(s.path),
                    field=k,
                )
    return sources
