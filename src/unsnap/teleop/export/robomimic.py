"""Episodes as one robomimic HDF5 file (`demos.hdf5`), written with h5py, with the
per-dimension statistics beside it (`stats.json`).

Layout (robomimic's, plus unsnap's extras; N = samples of a demo at the export's rate):

    data/                         attrs: total (samples), env_args (JSON), unsnap (JSON)
      demo_0/                     attrs: num_samples, success, failure, source, meta (JSON)
        obs/<name>                (N, k) float, one per low-dimensional `obs/...` series,
                                  name = path with '_' (`obs/right/q` -> `right_q` (N, 7)
                                  [rad], `obs/phase` -> `phase` (N, 1)); a 4x4 transform as
                                  `<name>_pos` (N, 3) [m] + `<name>_rot_6d` (N, 6) (first
                                  two columns of R); camera frames (`.../rgb`, `.../image`)
                                  as uint8 (N, H, W, C): a recorded camera <cam>
                                  (`unsnap demo --camera-rate`) as `<cam>_image` (N, H, W,
                                  3) uint8 and `<cam>_depth` (N, H, W, 1) float32 [m] (0:
                                  no return), each sample the last frame at or before it
        obs/<name>_valid          (N, 1) bool for a series that can be missing (the hand's
                                  target while the hand is lost): false where it was; the
                                  value there is the last valid one (see observations.py)
        next_obs/<name>           optional: obs shifted by one sample (last one repeated)
        actions                   (N, A) float: the action space's components concatenated
                                  in the order of env_args action_layout; scaled to [-1, 1]
                                  with --normalize (stats.json says how to undo it)
        action_dict/<name>        (N, k) each component unscaled (`right_abs_pos`, ...), the
                                  form robomimic's action_keys/action_config read
        states                    (N, S) float: the `truth/...` series (ground truth, e.g.
                                  part poses position [m] + quaternion wxyz), flattened
        rewards                   (N,) 1.0 at the last sample of a successful demo, else 0
        dones                     (N,) 1 at the last sample, else 0
        timestamps                (N,) session time [s]
    mask/<filter>                 demo names (bytes): `success`, and `train`/`valid` when a
                                  validation fraction is asked for

stats.json: {"actions", "states", "obs": {name}} each with count, mean, std, min, max per
dimension (of the unscaled values, over every sample of every exported demo), and
"normalization": null or {"method": "min_max", "scale", "offset"} with
actions = (raw - offset) / scale.

`env_args` carries what a trainer needs without unsnap: rates (exported and recorded), the
resampling rule, units per key, frames, the action space and the action, state and
observation layouts. Its `type` is 0: robomimic knows no unsnap environment, so the file is
for offline training (rollouts need the unsnap simulator).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from unsnap.errors import ConfigError, MissingDependencyError
from unsnap.teleop.export.inputs import Source
from unsnap.teleop.export.layout import Layout, concat, flat_name
from unsnap.teleop.export.observations import ObsField, obs_array, obs_fields
from unsnap.teleop.export.stats import Stats

FILE_NAME = "demos.hdf5"
STATS_NAME = "stats.json"
FORMAT = "unsnap-robomimic"
FORMAT_VERSION = 2


@dataclass(frozen=True)
class RobomimicOptions:
    """next_obs: also write `next_obs/` (only offline-RL algorithms read it).
    float32: store float series as float32 (half the size; the default keeps float64 so a
    reload gives the exported values exactly). compression: gzip level 0-9 (0: none).
    valid_fraction: share of demos put in `mask/valid` (rest in `mask/train`), chosen by
    `seed`; 0 writes no train/valid masks. normalize: scale `actions` to [-1, 1] per
    dimension from the statistics of all exported demos (min-max; stats.json)."""

    next_obs: bool = False
    float32: bool = False
    compression: int = 4
    valid_fraction: float = 0.0
    seed: int = 0
    normalize: bool = False

    def __post_init__(self) -> None:
        if not 0 <= self.compression <= 9:
            raise ConfigError(f"{self.compression} is outside 0-9", field="compression")
        if not 0.0 <= self.valid_fraction < 1.0:
            raise ConfigError(f"{self.valid_fraction} is outside [0, 1)", field="valid_fraction")


def require_h5py() -> Any:
    try:
        import h5py
    except ImportError:
        raise MissingDependencyError(
            "h5py", "dataset", "Exporting demonstrations in the robomimic HDF5 layout"
        ) from None
    return h5py


def _as_stored(f: ObsField, a: np.ndarray, float32: bool) -> np.ndarray:
    if f.part == "image":
        if a.size and (a.min() < 0 or a.max() > 255 or not np.all(a == np.round(a))):
            raise ConfigError(
                "camera frames must hold integers 0-255 to be stored as uint8", field=f.key
            )
        return a.astype(np.uint8)
    if f.part == "depth":
        return a.astype(np.float32)
    if np.issubdtype(a.dtype, np.floating):
        return a.astype(np.float32 if float32 else np.float64)
    return a


def _dataset(group: Any, name: str, data: np.ndarray, compression: int) -> None:
    kw: dict[str, Any] = {}
    if compression and data.size:
        kw = {"compression": "gzip", "compression_opts": compression}
        if data.ndim == 4:  # one chunk per camera frame
            kw["chunks"] = (1, *data.shape[1:])
    group.create_dataset(name, data=data, **kw)


def env_args(sources: list[Source], layout: Layout, fields: list[ObsField]) -> dict[str, Any]:
    meta = sources[0].episode.meta
    period = float(meta.get("period_s", 0.0))
    recorded = float(meta.get("recorded_period_s", period))
    return {
        "env_name": "unsnap-" + str(meta.get("method", "session")),
        "type": 0,
        "env_kwargs": {
            "sample_period_s": period,
            "sample_rate_hz": 1.0 / period if period > 0 else None,
            "recorded_rate_hz": 1.0 / recorded if recorded > 0 else None,
            "resampling": None
            if recorded == period
            else "states linear, rotations slerp, gripper command / phase / grip / images "
            "held (last sample at or before each output time); see unsnap.teleop.export."
            "resample",
            "control_period_s": meta.get("control_period_s"),
            "units": layout.units,
            "frames": meta.get("frames", ""),
            "arms": meta.get("arms"),
            "action_space": meta.get("action_space", "raw"),
            "action_layout": [s.as_dict() for s in layout.action_slots()],
            "state_layout": [s.as_dict() for s in layout.state_slots()],
            "obs": {f.name: f.key for f in fields},
            "obs_layout": [f.as_dict() for f in fields],
            "cameras": meta.get("cameras"),
        },
    }


def write_robomimic(
    sources: list[Source], stage: Path, layout: Layout, options: RobomimicOptions
) -> Path:
    """Write `stage/demos.hdf5` and `stage/stats.json`; returns the HDF5 file's path."""
    h5py = require_h5py()
    stage.mkdir(parents=True)
    path = stage / FILE_NAME
    o = options
    names = [f"demo_{i}" for i in range(len(sources))]
    fields = obs_fields(sources, layout)
    args = env_args(sources, layout, fields)
    ftype = np.float32 if o.float32 else np.float64
    actions = [concat(s.episode.series, layout.action_slots(), s.n) for s in sources]
    states = [concat(s.episode.series, layout.state_slots(), s.n) for s in sources]
    obs = [{f.name: obs_array(s.episode.series, f) for f in fields} for s in sources]
    action_stats = Stats.of(actions)
    stats: dict[str, Any] = {
        "actions": action_stats.as_dict(),
        "states": Stats.of(states).as_dict(),
        "obs": {
            f.name: Stats.of([d[f.name] for d in obs]).as_dict()
            for f in fields
            if f.part not in ("image", "depth", "valid")
        },
        "normalization": None,
    }
    if o.normalize:
        scale, offset = action_stats.scale_offset()
        stats["normalization"] = {
            "method": "min_max",
            "key": "actions",
            "scale": scale.tolist(),
            "offset": offset.tolist(),
            "formula": "actions = (raw - offset) / scale; raw = actions * scale + offset",
        }
        actions = [action_stats.normalize(a) for a in actions]
    args["env_kwargs"]["normalization"] = stats["normalization"]
    with h5py.File(path, "w") as f:
        data = f.create_group("data")
        total = 0
        for name, src, acts, st, ob in zip(names, sources, actions, states, obs, strict=True):
            ep, n = src.episode, src.n
            g = data.create_group(name)
            og = g.create_group("obs")
            for fl in fields:
                _dataset(og, fl.name, _as_stored(fl, ob[fl.name], o.float32), o.compression)
            if o.next_obs:
                nxt = g.create_group("next_obs")
                for fl in fields:
                    a = ob[fl.name]
                    shifted = np.concatenate([a[1:], a[-1:]], axis=0)
                    _dataset(nxt, fl.name, _as_stored(fl, shifted, o.float32), o.compression)
            _dataset(g, "actions", acts.astype(ftype), o.compression)
            ad = g.create_group("action_dict")
            for k in layout.action_keys:
                a = np.asarray(ep.series[k], dtype=np.float64).reshape(n, -1)
                _dataset(ad, flat_name(k), a.astype(ftype), o.compression)
            _dataset(g, "states", st.astype(ftype), o.compression)
            rewards = np.zeros(n)
            rewards[-1] = 1.0 if src.success else 0.0
            dones = np.zeros(n, dtype=np.int64)
            dones[-1] = 1
            g.create_dataset("rewards", data=rewards)
            g.create_dataset("dones", data=dones)
            g.create_dataset("timestamps", data=ep.series["t"].astype(np.float64))
            g.attrs["num_samples"] = n
            g.attrs["success"] = src.success
            failure = ep.meta.get("failure")
            g.attrs["failure"] = "" if failure is None else str(failure)
            g.attrs["source"] = src.path.name
            g.attrs["meta"] = json.dumps(ep.meta, default=_json_default)
            total += n
        data.attrs["total"] = total
        data.attrs["env_args"] = json.dumps(args)
        data.attrs["unsnap"] = json.dumps(
            {
                "format": FORMAT,
                "version": FORMAT_VERSION,
                "num_demos": len(sources),
                "sources": [s.path.name for s in sources],
                "stats": STATS_NAME,
            }
        )
        mask = f.create_group("mask")
        ok = [nm for nm, s in zip(names, sources, strict=True) if s.success]
        mask.create_dataset("success", data=np.array(ok, dtype="S"))
        if o.valid_fraction > 0:
            rng = np.random.default_rng(o.seed)
            order = rng.permutation(len(names))
            n_valid = max(1, round(o.valid_fraction * len(names))) if len(names) > 1 else 0
            valid = sorted(names[i] for i in order[:n_valid])
            train = [nm for nm in names if nm not in valid]
            mask.create_dataset("train", data=np.array(train, dtype="S"))
            mask.create_dataset("valid", data=np.array(valid, dtype="S"))
    (stage / STATS_NAME).write_text(json.dumps(stats, indent=1))
    return path


def _json_default(o: Any) -> Any:
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, np.generic):
        return o.item()
    return str(o)
