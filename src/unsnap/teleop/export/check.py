"""`unsnap export --check`: re-open a written robomimic dataset and verify it against what
its own attributes say: shapes (every obs (N, k), actions (N, A) laid out as its action
space), the rate (timestamp spacing against `sample_period_s`), masks (boolean, (N, 1)),
no non-finite value anywhere, the filter keys, and `stats.json` (recomputed from the data
and compared; normalised actions within [-1, 1] and equal to the scaled `action_dict`).

Each check that fails is a `Finding` naming the file, the key, what was expected and what
was found; the report counts every check made, by kind.
"""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from unsnap.errors import ConfigError
from unsnap.teleop.export.action_space import ACTION_SPACES, COMPONENTS
from unsnap.teleop.export.layout import flat_name
from unsnap.teleop.export.robomimic import (
    FILE_NAME,
    FORMAT,
    FORMAT_VERSION,
    STATS_NAME,
    require_h5py,
)
from unsnap.teleop.export.stats import Stats

KINDS = ("file", "shapes", "rate", "masks", "finite", "filters", "stats", "normalization")
_COMPONENT_SIZE = {"abs_pos": 3, "rel_pos": 3, "abs_rot_6d": 6, "rel_rot_6d": 6, "gripper": 1}
_LOW_DIM = ("all", "pos", "rot_6d")


@dataclass(frozen=True)
class Finding:
    """One failed check: `kind` (one of KINDS), where (`file`, `key`), `expected`, `found`."""

    kind: str
    file: str
    key: str
    expected: str
    found: str

    def __str__(self) -> str:
        return f"{self.kind}: {self.file}: {self.key}: expected {self.expected}, found {self.found}"


@dataclass
class CheckReport:
    """Every check made on one dataset: `checked[kind]` how many, `failures` the failed."""

    path: Path
    format: str
    demos: int = 0
    samples: int = 0
    checked: Counter[str] = field(default_factory=Counter)
    failures: list[Finding] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.failures

    def failed(self, kind: str) -> int:
        return sum(f.kind == kind for f in self.failures)

    def expect(
        self, kind: str, ok: bool, file: str, key: str, expected: object, found: object
    ) -> bool:
        self.checked[kind] += 1
        if not ok:
            self.failures.append(Finding(kind, file, key, str(expected), str(found)))
        return ok


def check_dataset(path: Path) -> CheckReport:
    """Check the dataset at `path`: a folder `unsnap export` wrote, or its `demos.hdf5`.
    Raises `ConfigError` only when `path` is not a dataset unsnap can check."""
    path = Path(path)
    if path.is_dir():
        if (path / FILE_NAME).is_file():
            return check_robomimic(path / FILE_NAME)
        if (path / "meta" / "info.json").is_file():
            raise ConfigError(
                "this is a LeRobot dataset; --check reads robomimic HDF5 only (LeRobot's parquet "
                "files need pyarrow, which is not in unsnap's environment: load it with "
                "LeRobotDataset in LeRobot's own environment, docs/lerobot.md)",
                source=str(path),
            )
        raise ConfigError(f"no {FILE_NAME} (robomimic) in this folder", source=str(path))
    if not path.exists():
        raise ConfigError("not found", source=str(path))
    return check_robomimic(path)


def _json_attr(report: CheckReport, attrs: Any, name: str, where: str) -> dict[str, Any] | None:
    raw = attrs.get(name)
    try:
        value = json.loads(raw) if raw is not None else None
    except (TypeError, ValueError):
        value = None
    report.expect("file", isinstance(value, dict), where, name, "a JSON object", repr(raw)[:60])
    return value if isinstance(value, dict) else None


def check_robomimic(path: Path) -> CheckReport:
    h5py = require_h5py()
    report = CheckReport(path, "robomimic")
    fname = path.name
    try:
        f = h5py.File(path, "r")
    except OSError as e:
        raise ConfigError(f"cannot be opened as HDF5 ({e})", source=str(path)) from None
    with f:
        if not report.expect("file", "data" in f, fname, "data", "a group", "nothing"):
            return report
        data = f["data"]
        args = _json_attr(report, data.attrs, "env_args", fname)
        info = _json_attr(report, data.attrs, "unsnap", fname)
        if args is None or info is None:
            return report
        report.expect(
            "file", info.get("format") == FORMAT, fname, "format", FORMAT, info.get("format")
        )
        version = info.get("version")
        report.expect(
            "file",
            isinstance(version, int) and version <= FORMAT_VERSION,
            fname,
            "version",
            f"at most {FORMAT_VERSION}",
            version,
        )
        kw = args.get("env_kwargs", {})
        names = sorted(data.keys(), key=lambda s: (len(s), s))
        report.demos = len(names)
        report.expect(
            "file",
            info.get("num_demos") == len(names),
            fname,
            "num_demos",
            info.get("num_demos"),
            f"{len(names)} demo groups",
        )
        _check_action_layout(report, fname, kw)
        demos = {}
        for name in names:
            demos[name] = _check_demo(report, fname, data[name], name, kw)
        total = sum(d["n"] for d in demos.values())
        report.samples = total
        report.expect(
            "shapes",
            data.attrs.get("total") == total,
            fname,
            "data.total",
            total,
            data.attrs.get("total"),
        )
        _check_filters(report, fname, f, demos)
        _check_stats(report, path, demos, kw)
    return report


def _check_action_layout(report: CheckReport, fname: str, kw: dict[str, Any]) -> None:
    """The action layout must be the action space's components, in order, per arm."""
    space = kw.get("action_space", "raw")
    layout = kw.get("action_layout") or []
    report.expect(
        "shapes", space in ACTION_SPACES, fname, "action_space", "/".join(ACTION_SPACES), space
    )
    if space not in COMPONENTS:
        return
    keys = [s["key"] for s in layout]
    arms = list(dict.fromkeys(k.split("/")[1] for k in keys if k.count("/") == 2))
    want = [f"action/{a}/{c}" for a in arms for c, _ in COMPONENTS[space]]
    report.expect("shapes", bool(arms) and keys == want, fname, "action_layout", want, keys)
    for s in layout:
        comp = str(s["key"]).rsplit("/", 1)[-1]
        size = int(s["stop"]) - int(s["start"])
        if comp in _COMPONENT_SIZE:
            report.expect(
                "shapes",
                size == _COMPONENT_SIZE[comp],
                fname,
                f"action_layout {s['key']}",
                f"{_COMPONENT_SIZE[comp]} dimensions ({space})",
                size,
            )


def _shape_ok(report: CheckReport, fname: str, key: str, a: Any, want: tuple[int, ...]) -> bool:
    return report.expect("shapes", tuple(a.shape) == want, fname, key, want, tuple(a.shape))


def _finite(report: CheckReport, fname: str, key: str, a: np.ndarray) -> None:
    bad = int(a.size - np.count_nonzero(np.isfinite(a)))
    report.expect("finite", bad == 0, fname, key, "no NaN or inf", f"{bad} non-finite values")


def _check_demo(
    report: CheckReport, fname: str, g: Any, name: str, kw: dict[str, Any]
) -> dict[str, Any]:
    """Check one demo group; returns what the statistics need (n, arrays by name)."""
    at = f"data/{name}"
    n = int(g.attrs.get("num_samples", -1))
    out: dict[str, Any] = {
        "n": max(n, 0),
        "obs": {},
        "success": bool(g.attrs.get("success", False)),
    }
    ok_n = report.expect("shapes", n > 0, fname, f"{at}.num_samples", "a positive count", n)
    need = ("actions", "timestamps", "rewards", "dones", "states", "obs")
    for k in need:
        report.expect("file", k in g, fname, f"{at}/{k}", "present", "missing")
    if not ok_n or any(k not in g for k in need):
        return out
    ts = g["timestamps"][()]
    _shape_ok(report, fname, f"{at}/timestamps", ts, (n,))
    _finite(report, fname, f"{at}/timestamps", ts)
    _check_rate(report, fname, f"{at}/timestamps", ts, kw)
    a_stop = max((int(s["stop"]) for s in kw.get("action_layout") or []), default=0)
    acts = g["actions"][()]
    if _shape_ok(report, fname, f"{at}/actions", acts, (n, a_stop)):
        out["actions"] = acts
    _finite(report, fname, f"{at}/actions", acts)
    raw = []
    for s in kw.get("action_layout") or []:
        key = f"{at}/action_dict/{flat_name(s['key'])}"
        if not report.expect("file", key[len(at) + 1 :] in g, fname, key, "present", "missing"):
            continue
        a = g[key[len(at) + 1 :]][()]
        if _shape_ok(report, fname, key, a, (n, int(s["stop"]) - int(s["start"]))):
            raw.append(a)
        _finite(report, fname, key, a)
    if len(raw) == len(kw.get("action_layout") or []):
        out["raw_actions"] = np.concatenate(raw, axis=1) if raw else np.zeros((n, 0))
    s_stop = max((int(s["stop"]) for s in kw.get("state_layout") or []), default=0)
    st = g["states"][()]
    if _shape_ok(report, fname, f"{at}/states", st, (n, s_stop)):
        out["states"] = st
    _finite(report, fname, f"{at}/states", st)
    for k in ("rewards", "dones"):
        a = g[k][()]
        _shape_ok(report, fname, f"{at}/{k}", a, (n,))
        _finite(report, fname, f"{at}/{k}", a)
    dones = g["dones"][()]
    if dones.shape == (n,):
        want = np.zeros(n)
        want[-1] = 1
        report.expect(
            "shapes",
            np.array_equal(dones, want),
            fname,
            f"{at}/dones",
            "1 at the last sample only",
            f"1 at samples {np.flatnonzero(dones).tolist()[:5]}",
        )
    fields = kw.get("obs_layout") or []
    for grp in ("obs", "next_obs"):
        if grp == "next_obs" and grp not in g:
            continue
        arrays = _check_obs(report, fname, g[grp], f"{at}/{grp}", fields, n)
        if grp == "obs":
            out["obs"] = arrays
    return out


def _check_rate(
    report: CheckReport, fname: str, key: str, ts: np.ndarray, kw: dict[str, Any]
) -> None:
    period = float(kw.get("sample_period_s") or 0.0)
    if not report.expect("rate", period > 0, fname, "env_kwargs.sample_period_s", "> 0", period):
        return
    if len(ts) < 2:
        return
    dt = np.diff(ts.astype(np.float64))
    # A recorded timeline samples on control ticks: its spacing may be off by part of a tick.
    tol = max(1e-6, 0.5 * float(kw.get("control_period_s") or 0.0))
    worst = int(np.argmax(np.abs(dt - period)))
    report.expect(
        "rate",
        bool(np.all(np.abs(dt - period) <= tol)),
        fname,
        key,
        f"spacing {period:g} s ({1 / period:g} Hz) within {tol:g} s",
        f"{dt[worst]:g} s between samples {worst} and {worst + 1}",
    )


def _check_obs(
    report: CheckReport, fname: str, og: Any, at: str, fields: list[dict[str, Any]], n: int
) -> dict[str, np.ndarray]:
    arrays: dict[str, np.ndarray] = {}
    listed = {str(fl["name"]) for fl in fields}
    for extra in sorted(set(og.keys()) - listed):
        report.expect(
            "file", False, fname, f"{at}/{extra}", "a key in env_kwargs.obs_layout", "not listed"
        )
    for fl in fields:
        name, part = str(fl["name"]), str(fl["part"])
        key = f"{at}/{name}"
        if not report.expect("file", name in og, fname, key, "present", "missing"):
            continue
        a = og[name][()]
        want = (n, *(int(x) for x in fl["shape"]))
        shape_ok = _shape_ok(report, fname, key, a, want)
        if part == "valid":
            report.expect("masks", a.dtype == np.bool_, fname, key, "bool", a.dtype)
            report.expect("masks", a.shape == (n, 1), fname, key, (n, 1), tuple(a.shape))
            continue
        if part == "image":
            report.expect("shapes", a.dtype == np.uint8, fname, key, "uint8 (N, H, W, 3)", a.dtype)
            continue
        if part == "depth":
            report.expect("shapes", a.dtype == np.float32, fname, key, "float32", a.dtype)
        else:
            report.expect("shapes", a.ndim == 2, fname, key, "(N, k)", tuple(a.shape))
        _finite(report, fname, key, a)
        if part in _LOW_DIM and shape_ok:
            arrays[name] = a
    return arrays


def _check_filters(report: CheckReport, fname: str, f: Any, demos: dict[str, Any]) -> None:
    if not report.expect(
        "filters",
        "mask" in f and "success" in f["mask"],
        fname,
        "mask/success",
        "present",
        "missing",
    ):
        return
    got = sorted(x.decode() for x in f["mask/success"][()])
    want = sorted(nm for nm, d in demos.items() if d["success"])
    report.expect("filters", got == want, fname, "mask/success", want, got)
    if "train" in f["mask"] or "valid" in f["mask"]:
        train = {x.decode() for x in f["mask/train"][()]} if "train" in f["mask"] else set()
        valid = {x.decode() for x in f["mask/valid"][()]} if "valid" in f["mask"] else set()
        report.expect(
            "filters",
            not (train & valid) and train | valid == set(demos),
            fname,
            "mask/train, mask/valid",
            "a partition of the demos",
            f"train {sorted(train)}, valid {sorted(valid)}",
        )


def _tolerance(arrays: list[np.ndarray]) -> float:
    """Relative tolerance for statistics recomputed from stored values: stats.json was
    computed in float64 before a float32 store rounded them."""
    f32 = any(a.dtype == np.float32 for a in arrays)
    return 2e-6 if f32 else 1e-10


def _compare_stats(
    report: CheckReport, sfile: str, key: str, got: Any, arrays: list[np.ndarray]
) -> Stats | None:
    if not report.expect("stats", isinstance(got, dict), sfile, key, "statistics", "missing"):
        return None
    arrays = [np.asarray(a).reshape(len(a), -1) for a in arrays]
    if not arrays:
        return None
    ref = Stats.of(arrays)
    report.expect(
        "stats", got.get("count") == ref.count, sfile, f"{key}.count", ref.count, got.get("count")
    )
    span = 1.0 + np.maximum(np.abs(ref.min), np.abs(ref.max))
    tol = _tolerance(arrays) * span
    for stat in ("mean", "std", "min", "max"):
        want = getattr(ref, stat)
        have = np.asarray(got.get(stat, []), dtype=np.float64)
        if have.shape != want.shape:
            report.expect(
                "stats", False, sfile, f"{key}.{stat}", f"{want.size} values", f"{have.size}"
            )
            continue
        err = np.abs(have - want)
        i = int(np.argmax(err - tol)) if err.size else 0
        report.expect(
            "stats",
            bool(np.all(err <= tol)),
            sfile,
            f"{key}.{stat}[{i}]",
            f"{want[i]:.9g} (recomputed from the data)" if want.size else "",
            f"{have[i]:.9g}" if have.size else "",
        )
    return ref


def _check_stats(
    report: CheckReport, path: Path, demos: dict[str, Any], kw: dict[str, Any]
) -> None:
    spath = path.with_name(STATS_NAME)
    sfile = STATS_NAME
    if not report.expect(
        "stats", spath.is_file(), sfile, STATS_NAME, f"beside {path.name}", "missing"
    ):
        return
    try:
        stats = json.loads(spath.read_text())
    except ValueError as e:
        report.expect("stats", False, sfile, STATS_NAME, "JSON", str(e))
        return
    ds = list(demos.values())
    if all("raw_actions" in d for d in ds):
        ref = _compare_stats(
            report, sfile, "actions", stats.get("actions"), [d["raw_actions"] for d in ds]
        )
        _check_normalization(report, path.name, sfile, ds, stats.get("normalization"), ref)
    if all("states" in d for d in ds):
        _compare_stats(report, sfile, "states", stats.get("states"), [d["states"] for d in ds])
    obs_stats = stats.get("obs") or {}
    low_dim = [str(f["name"]) for f in kw.get("obs_layout") or [] if f["part"] in _LOW_DIM]
    for name in low_dim:
        if all(name in d["obs"] for d in ds):
            _compare_stats(
                report, sfile, f"obs.{name}", obs_stats.get(name), [d["obs"][name] for d in ds]
            )


def _check_normalization(
    report: CheckReport,
    fname: str,
    sfile: str,
    ds: list[dict[str, Any]],
    norm: Any,
    ref: Stats | None,
) -> None:
    if not all("actions" in d for d in ds):
        return
    tol = _tolerance([d["actions"] for d in ds])
    if norm is None:
        for i, d in enumerate(ds):
            err = float(np.max(np.abs(d["actions"] - d["raw_actions"]), initial=0.0))
            report.expect(
                "normalization",
                err <= tol * (1 + float(np.max(np.abs(d["raw_actions"]), initial=0.0))),
                fname,
                f"data/demo_{i}/actions",
                "equal to action_dict (not normalised)",
                f"differs by up to {err:.3g}",
            )
        return
    scale = np.asarray(norm.get("scale", []), dtype=np.float64)
    offset = np.asarray(norm.get("offset", []), dtype=np.float64)
    if ref is not None:
        want_scale, want_offset = ref.scale_offset()
        for nm, have, want in (("scale", scale, want_scale), ("offset", offset, want_offset)):
            ok = have.shape == want.shape and bool(
                np.allclose(have, want, rtol=1e-6, atol=1e-9 + tol)
            )
            report.expect(
                "normalization",
                ok,
                sfile,
                f"normalization.{nm}",
                "min-max of the data",
                "different",
            )
    for i, d in enumerate(ds):
        a = d["actions"].astype(np.float64)
        key = f"data/demo_{i}/actions"
        lo, hi = float(a.min(initial=0.0)), float(a.max(initial=0.0))
        report.expect(
            "normalization",
            lo >= -1 and hi <= 1,  # exactly: robomimic's get_dataset_info.py checks so
            fname,
            key,
            "within [-1, 1]",
            f"[{lo!r}, {hi!r}]",
        )
        if scale.shape == (a.shape[1],) and offset.shape == (a.shape[1],):
            back = a * scale + offset
            err = float(np.max(np.abs(back - d["raw_actions"]), initial=0.0))
            report.expect(
                "normalization",
                err <= 1e-6 * (1 + float(np.max(np.abs(d["raw_actions"]), initial=0.0))),
                fname,
                key,
                "actions * scale + offset == action_dict",
                f"differs by up to {err:.3g}",
            )
