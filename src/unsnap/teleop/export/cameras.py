"""Camera frames recorded on their own timeline (`camera/<cam>/t`, `.../rgb`, `.../depth`)
brought onto an episode's timeline for export: each exported sample gets the last frame
taken at or before it (before the first frame: the first), as `obs/<cam>/image` (H, W, 3)
uint8 and `obs/<cam>/depth` (H, W, 1) float32 [m]. Done after resampling, so a 10 Hz export
holds 10 frames a second, not the 500 Hz recording's."""

from __future__ import annotations

import numpy as np

from unsnap.errors import ConfigError
from unsnap.teleop.recorder import CAMERA_GROUP, Episode

_TOL = 1e-9  # [s] a frame this close after a sample counts as at it


def camera_keys(series: dict[str, np.ndarray]) -> list[str]:
    return sorted(k for k in series if k.startswith(f"{CAMERA_GROUP}/"))


def check_cameras(series: dict[str, np.ndarray], *, source: str | None = None) -> None:
    """Each camera has a strictly increasing `t` and as many frames in every series."""
    cams = sorted({k.split("/")[1] for k in camera_keys(series) if k.count("/") == 2})
    for k in camera_keys(series):
        if k.count("/") != 2:
            raise ConfigError("camera series must be camera/<cam>/<name>", source=source, field=k)
    for cam in cams:
        tk = f"{CAMERA_GROUP}/{cam}/t"
        if tk not in series:
            raise ConfigError(f"camera {cam!r} has no time series", source=source, field=tk)
        t = series[tk]
        if t.ndim != 1 or (len(t) > 1 and not np.all(np.diff(t) > 0)):
            raise ConfigError("frame times are not strictly increasing", source=source, field=tk)
        for k in camera_keys(series):
            if k.startswith(f"{CAMERA_GROUP}/{cam}/") and series[k].shape[:1] != t.shape:
                raise ConfigError(
                    f"series has {series[k].shape[0]} frames, its 't' has {len(t)}",
                    source=source,
                    field=k,
                )


def split(ep: Episode) -> tuple[Episode, dict[str, np.ndarray]]:
    """(the episode without its camera series, those series)."""
    cams = {k: ep.series[k] for k in camera_keys(ep.series)}
    if not cams:
        return ep, {}
    return Episode({k: v for k, v in ep.series.items() if k not in cams}, ep.meta), cams


def attach(ep: Episode, cams: dict[str, np.ndarray]) -> Episode:
    """`ep` with each camera's frames held onto its timeline `t` (see the module)."""
    if not cams:
        return ep
    t = ep.series["t"]
    series = dict(ep.series)
    for tk in [k for k in cams if k.endswith("/t")]:
        cam = tk.split("/")[1]
        tf = cams[tk]
        if len(tf) == 0:
            raise ConfigError(f"camera {cam!r} recorded no frame", field=tk)
        i = np.clip(np.searchsorted(tf, t + _TOL, side="right") - 1, 0, len(tf) - 1)
        rgb = cams.get(f"{CAMERA_GROUP}/{cam}/rgb")
        if rgb is not None:
            series[f"obs/{cam}/image"] = rgb[i]
        depth = cams.get(f"{CAMERA_GROUP}/{cam}/depth")
        if depth is not None:
            d = depth[i].astype(np.float32)
            series[f"obs/{cam}/depth"] = d[..., None] if d.ndim == 3 else d
    units = dict(ep.meta.get("units", {}))
    for k in series:
        if k.startswith("obs/") and k.endswith("/image"):
            units.setdefault(k, "RGB, uint8")
        if k.startswith("obs/") and k.endswith("/depth"):
            units.setdefault(k, "m along the optical axis (0: no return)")
    return Episode(series, {**ep.meta, "units": units})
