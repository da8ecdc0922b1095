"""Recording sessions as demonstrations: one episode = one compressed `.npz` of time series
plus a `.json` of metadata (rates, units, frames, outcome), written atomically.

Crash safety: a recorder given a `stream_to` path also writes what it has as numbered chunk
files in `<path>.parts/` (each written atomically), with the metadata known at the start:
the first chunk at the first sample, then whenever `flush_period` [s] of session time or
`flush_wall_period` [s] of wall time has passed since the last one, whichever comes first
(a session slower than real time still loses at most about a second of wall time). A run
killed mid-way therefore leaves an episode that `load_episode` reads back up to its last
flush, marked interrupted (`complete` false, `success` false, `failure` "interrupted"); a
completed run writes the whole `.npz` and removes the chunks.

Each series is an array whose first axis is the sample index; every sample has the same keys.
Keys are `group/name` strings, e.g. `obs/right/q` (7,) [rad], `obs/right/wrench_world` (6,)
[N, N m], `action/right/q_cmd` (7,) [rad], `obs/hand/T_world_target` (4, 4) (NaN while the
hand is lost), `truth/cover/pose` (7,) position [m] + quaternion wxyz. The metadata carries
units per key, the sample rate, the frame conventions and the session's outcome.

Camera frames run on a timeline of their own (a camera renders far slower than the control
rate): `camera/<cam>/t` (M,) [s], `camera/<cam>/rgb` (M, H, W, 3) uint8 and, with depth,
`camera/<cam>/depth` (M, H, W) float32 [m] (0: no return), taken by the recorder's
`frame_sources` at the samples' own instants; meta["cameras"][<cam>] gives the period,
size and intrinsics. The exporter holds each frame onto its timeline.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
import zlib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol
from zipfile import BadZipFile

import numpy as np

from unsnap.errors import ConfigError

FORMAT = "unsnap-episode"
FORMAT_VERSION = 1


@dataclass
class Episode:
    series: dict[str, np.ndarray]
    meta: dict[str, Any]

    @property
    def n(self) -> int:
        return len(self.series["t"]) if "t" in self.series else 0


CAMERA_GROUP = "camera"


class FrameSource(Protocol):
    """A camera the recorder samples at its own `period` [s]: `capture` returns the frame
    of the state the session is at now ({"rgb": (H, W, 3) uint8, "depth": (H, W) float32
    [m]}, always the same keys), never stepping the simulation; `close` frees it."""

    name: str
    period: float

    def describe(self) -> dict[str, Any]: ...

    def capture(self) -> dict[str, np.ndarray]: ...

    def close(self) -> None: ...


@dataclass
class EpisodeRecorder:
    """Collects samples at most every `period` [s] of session time; `save` writes them.
    Each of `frame_sources` is sampled with the sample at most every source's period.
    With `stream_to`, chunks are written at the first sample and then at least every
    `flush_period` [s] of session time and every `flush_wall_period` [s] of `clock` time;
    each of `on_flush` is called with (chunk file, chunk index, session time [s]) after one
    is written."""

    period: float = 0.02
    units: dict[str, str] = field(default_factory=dict)
    stream_to: Path | None = None
    flush_period: float = 1.0  # [s] of session time between chunk files
    flush_wall_period: float = 1.0  # [s] of wall time between chunk files
    start_meta: dict[str, Any] = field(default_factory=dict)
    frame_sources: list[FrameSource] = field(default_factory=list)
    clock: Callable[[], float] = time.monotonic
    on_flush: list[Callable[[Path, int, float], None]] = field(default_factory=list)
    _rows: dict[str, list[np.ndarray]] = field(default_factory=dict)
    _frames: dict[str, list[np.ndarray]] = field(default_factory=dict)
    _frames_done: dict[str, int] = field(default_factory=dict)  # frames in chunk files, by key
    _last_frame_t: dict[str, float] = field(default_factory=dict)
    _last_t: float = -1e18
    _flushed: int = 0  # rows already in chunk files
    _chunks: int = 0
    _last_flush_t: float = -1e18
    _last_flush_wall: float = -1e18

    def add_start_meta(self, meta: dict[str, Any]) -> None:
        """Metadata to write with the first chunk (what a killed run's episode will say),
        added before the first sample."""
        if self._chunks:
            raise ConfigError("the first chunk is already written", field="start_meta")
        self.start_meta = {**self.start_meta, **meta}

    def due(self, t: float) -> bool:
        return t - self._last_t >= self.period - 1e-9

    def record(self, t: float, sample: dict[str, Any]) -> None:
        if self._rows and set(sample) | {"t"} != set(self._rows):
            missing = set(self._rows) ^ (set(sample) | {"t"})
            raise ConfigError(f"sample keys changed mid-episode: {sorted(missing)}", field="sample")
        self._last_t = t
        self._rows.setdefault("t", []).append(np.asarray(t, dtype=float))
        for k, v in sample.items():
            self._rows.setdefault(k, []).append(np.asarray(v, dtype=float))
        for src in self.frame_sources:
            if t - self._last_frame_t.get(src.name, -1e18) >= src.period - 1e-9:
                self.record_frame(src.name, t, src.capture())
        if self.stream_to is not None and (
            t - self._last_flush_t >= self.flush_period - 1e-9  # session time sums 2 ms ticks
            or self.clock() - self._last_flush_wall >= self.flush_wall_period
        ):
            self.flush(t)

    def record_frame(self, camera: str, t: float, images: dict[str, np.ndarray]) -> None:
        """Append one frame of `camera` at time `t` [s] to its own timeline; arrays keep
        their dtype (uint8 colour stays uint8)."""
        keys = {f"{CAMERA_GROUP}/{camera}/{k}" for k in images}
        have = {k for k in self._frames if k.startswith(f"{CAMERA_GROUP}/{camera}/")}
        if have and keys | {f"{CAMERA_GROUP}/{camera}/t"} != have:
            raise ConfigError(f"frame keys of camera {camera!r} changed mid-episode", field="frame")
        self._last_frame_t[camera] = t
        self._frames.setdefault(f"{CAMERA_GROUP}/{camera}/t", []).append(np.asarray(t, float))
        for k, v in images.items():
            self._frames.setdefault(f"{CAMERA_GROUP}/{camera}/{k}", []).append(np.asarray(v))

    def close(self) -> None:
        """Free the frame sources (their renderers). Safe to call twice."""
        for src in self.frame_sources:
            src.close()

    def _cameras_meta(self) -> dict[str, Any]:
        return {src.name: src.describe() for src in self.frame_sources}

    @property
    def parts_dir(self) -> Path | None:
        return None if self.stream_to is None else _parts_dir(Path(self.stream_to))

    def flush(self, t: float | None = None) -> None:
        """Write the rows not yet in a chunk file as the next chunk (atomically)."""
        d = self.parts_dir
        if d is None:
            return
        d.mkdir(parents=True, exist_ok=True)
        if self._chunks == 0:
            meta = self._meta({**self.start_meta, "complete": False})
            _atomic_write(
                d / "meta.json",
                lambda tmp: Path(tmp).write_text(json.dumps(meta, indent=2, default=_json_default)),
            )
        n = len(self._rows.get("t", ()))
        m = {k: len(v) for k, v in self._frames.items()}
        if n > self._flushed:
            arrays = {
                k.replace("/", "__"): np.stack(v[self._flushed : n]) for k, v in self._rows.items()
            }
            for k, v in self._frames.items():
                done = self._frames_done.get(k, 0)
                if m[k] > done:
                    arrays[k.replace("/", "__")] = np.stack(v[done : m[k]])

            def write_npz(tmp: str) -> None:
                with open(tmp, "wb") as f:
                    np.savez(f, **arrays)

            chunk = d / f"chunk_{self._chunks:06d}.npz"
            _atomic_write(chunk, write_npz)
            self._chunks += 1
            self._flushed = n
            self._frames_done.update(m)
            for notify in self.on_flush:
                notify(chunk, self._chunks - 1, float(self._rows["t"][n - 1]))
        if t is not None:
            self._last_flush_t = t
        self._last_flush_wall = self.clock()

    def _meta(self, meta: dict[str, Any]) -> dict[str, Any]:
        cams = self._cameras_meta()
        return {
            "format": FORMAT,
            "version": FORMAT_VERSION,
            "period_s": self.period,
            "units": self.units,
            "frames": "world: z up, origin on the table top under the appliance; "
            "quaternions w, x, y, z; T_a_b maps b to a",
            **({"cameras": cams} if cams else {}),
            **meta,
        }

    def episode(self, meta: dict[str, Any]) -> Episode:
        series = {k: np.stack(v) for k, v in self._rows.items()}
        series.update({k: np.stack(v) for k, v in self._frames.items()})
        return Episode(series, self._meta({"complete": True, **meta}))

    def save(self, path: str | Path, meta: dict[str, Any]) -> Path:
        self.close()
        out = save_episode(self.episode(meta), path)
        d = _parts_dir(Path(path)) if self.stream_to is None else self.parts_dir
        if d is not None and d.exists():
            shutil.rmtree(d, ignore_errors=True)
        return out


def _parts_dir(path: Path) -> Path:
    p = path.with_suffix("")
    return p.with_name(p.name + ".parts")


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; an episode is an ordinary file
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def save_episode(ep: Episode, path: str | Path) -> Path:
    """Write `path` (.npz) and its sidecar `path.with_suffix('.json')`; returns the npz path."""
    p = Path(path).with_suffix(".npz")
    p.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k.replace("/", "__"): v for k, v in ep.series.items()}

    def write_npz(tmp: str) -> None:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)

    _atomic_write(p, write_npz)
    _atomic_write(
        p.with_suffix(".json"),
        lambda tmp: Path(tmp).write_text(json.dumps(ep.meta, indent=2, default=_json_default)),
    )
    return p


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _unreadable(episode: Path, what: str) -> ConfigError:
    return ConfigError(f"not an unsnap episode (cannot be read: {what})", source=str(episode))


def _read_meta(meta_path: Path, *, episode: Path) -> dict[str, Any]:
    """The metadata of `episode` from `meta_path`, checked to be a JSON object of this
    format and a version this unsnap reads; else `ConfigError` naming the file and field."""
    try:
        text = meta_path.read_bytes().decode("utf-8")
    except OSError as e:
        raise _unreadable(episode, f"{meta_path.name}: {e.strerror or e}") from None
    except UnicodeDecodeError as e:
        raise _unreadable(
            episode, f"{meta_path.name} is not UTF-8 text (byte {e.start}: {e.reason})"
        ) from None
    try:
        meta = json.loads(text)
    except json.JSONDecodeError as e:
        raise _unreadable(
            episode,
            f"{meta_path.name} is not valid JSON ({e.msg}: line {e.lineno} column {e.colno})",
        ) from None
    except (ValueError, RecursionError) as e:  # an integer of over 4300 digits; nesting too deep
        raise _unreadable(episode, f"{meta_path.name} is not usable JSON ({e})") from None
    if not isinstance(meta, dict):
        raise ConfigError(
            f"expected a JSON object, got {type(meta).__name__}",
            source=str(meta_path),
            field="metadata",
        )
    if meta.get("format") != FORMAT:
        raise ConfigError(
            f"not an unsnap episode (format {meta.get('format')!r})",
            source=str(meta_path),
            field="format",
        )
    version = meta.get("version", 0)
    if not isinstance(version, int) or isinstance(version, bool):
        raise ConfigError(
            f"expected an integer, got {version!r}", source=str(meta_path), field="version"
        )
    if version > FORMAT_VERSION:
        raise ConfigError(
            f"episode version {version} is newer than this unsnap reads ({FORMAT_VERSION})",
            source=str(meta_path),
            field="version",
        )
    return meta


# What np.load and reading an archive member raise on bytes that are not a whole .npz of
# plain arrays: a cut-short or foreign file, a bad CRC or deflate stream, a lying header.
_NPZ_ERRORS = (
    OSError,
    EOFError,
    ValueError,
    BadZipFile,
    zlib.error,
    NotImplementedError,
    RuntimeError,
    MemoryError,
)


def _read_npz(path: Path, *, episode: Path) -> dict[str, np.ndarray]:
    """The arrays of the `.npz` at `path` by series key; `ConfigError` naming `episode` and
    the file when it is not a readable archive of arrays (pickles are never loaded)."""
    try:
        z = np.load(path, allow_pickle=False)
    except _NPZ_ERRORS as e:
        raise _unreadable(
            episode,
            f"{path.name} is not a readable .npz archive, truncated? ({type(e).__name__}: {e})",
        ) from None
    if not isinstance(z, np.lib.npyio.NpzFile):
        raise _unreadable(episode, f"{path.name} is a single .npy array, not a .npz archive")
    arrays: dict[str, np.ndarray] = {}
    with z:
        for k in z.files:
            try:
                v = z[k]
            except _NPZ_ERRORS as e:
                raise _unreadable(
                    episode, f"{path.name}: array {k!r} is damaged ({type(e).__name__}: {e})"
                ) from None
            if not isinstance(v, np.ndarray):
                raise _unreadable(episode, f"{path.name}: member {k!r} is not a .npy array")
            arrays[k.replace("__", "/")] = v
    return arrays


def _load_parts(d: Path) -> Episode:
    meta_path = d / "meta.json"
    if not meta_path.exists():
        raise ConfigError("interrupted episode has no meta.json", source=str(d))
    meta = _read_meta(meta_path, episode=d)
    chunks = sorted(d.glob("chunk_*.npz"))
    if not chunks:
        raise ConfigError("interrupted episode has no chunk files", source=str(d))
    # The run ended before the session did: whatever it was heading for, it did not succeed.
    meta = {**meta, "complete": False, "success": False, "failure": "interrupted"}
    parts: dict[str, list[np.ndarray]] = {}
    for c in chunks:
        for k, a in _read_npz(c, episode=d).items():
            parts.setdefault(k, []).append(a)
    series: dict[str, np.ndarray] = {}
    for k, arrays in parts.items():
        try:
            series[k] = np.concatenate(arrays)
        except (ValueError, TypeError) as e:  # 0-d, mismatched shapes or dtypes
            raise ConfigError(
                f"the chunks' arrays do not join ({e})", source=str(d), field=k
            ) from None
    return Episode(series, meta)


def parts_of(path: str | Path) -> Path | None:
    """The chunk folder of an interrupted recording named by `path` (the path given to the
    recorder, its `.npz`, or the `.parts` folder itself) when there is no complete `.npz`;
    else None."""
    p = Path(path)
    if p.suffix == ".parts":
        return p if p.is_dir() else None
    if p.with_suffix(".npz").exists():
        return None
    d = _parts_dir(p)
    return d if d.is_dir() else None


def load_episode(path: str | Path) -> Episode:
    """Read an episode: the complete `.npz` + `.json`, or, when the run was interrupted,
    the chunks in `<path>.parts/` (meta["complete"] and meta["success"] are then False,
    meta["failure"] "interrupted"). `path` may also be the `.parts` folder."""
    if Path(path).suffix == ".parts" and Path(path).is_dir():
        return _load_parts(Path(path))
    p = Path(path).with_suffix(".npz")
    meta_path = p.with_suffix(".json")
    if not p.exists() and _parts_dir(p).is_dir():
        return _load_parts(_parts_dir(p))
    if not p.exists():
        raise ConfigError("episode file not found", source=str(p))
    if not meta_path.exists():
        raise ConfigError(
            "episode metadata (.json) not found beside the .npz", source=str(meta_path)
        )
    meta = _read_meta(meta_path, episode=p)
    return Episode(_read_npz(p, episode=p), meta)
