"""Tables of an experiment: per-trial records (results.json, results.csv) and the
per-method summary (summary.md, summary.csv, summary.json): success rate, failure reasons,
times, peak forces, pose deviations and the fiducial measurement's error."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from unsnap.experiments.methods import MethodSpec
from unsnap.experiments.metrics import SCALED_DURATION, band, mean_sd, scaled_time_axis
from unsnap.experiments.perturb import PerturbationRanges
from unsnap.experiments.runner import ExperimentConfig
from unsnap.experiments.trial import ERROR, TrialRecord
from unsnap.teleop.phases import Failure

FAILURES: tuple[str, ...] = (*(f.name.lower() for f in Failure), ERROR)
"""Failure names in table order: the session's reasons, then a trial that raised."""

FAILURE_LABELS = {**{f.name.lower(): f.value for f in Failure}, ERROR: "trial raised an error"}

# (summary key, record field, restrict to successful trials)
_STATS: tuple[tuple[str, str, bool], ...] = (
    ("disassembly_time_s", "disassembly_time_s", True),
    ("pull_time_s", "pull_time_s", True),
    ("duration_s", "duration_s", False),
    ("peak_mount_force_disassembly_N", "peak_mount_force_disassembly_N", False),
    ("peak_mount_force_fixation_N", "peak_mount_force_fixation_N", False),
    ("peak_mount_torque_disassembly_Nm", "peak_mount_torque_disassembly_Nm", False),
    ("peak_mount_torque_fixation_Nm", "peak_mount_torque_fixation_Nm", False),
    ("peak_pull_force_disassembly_N", "peak_pull_force_disassembly_N", False),
    ("peak_hook_force_N", "peak_hook_force_N", False),
    ("deviation_max", "deviation_max", False),
    ("deviation_final", "deviation_final", False),
    ("deviation_mean", "deviation_mean", False),
    ("marker_detection_rate", "marker_detection_rate", False),
    ("marker_deviation_max", "marker_deviation_max", False),
    ("marker_truth_deviation_max", "marker_truth_deviation_max", False),
    ("marker_deviation_error_rms", "marker_deviation_error_rms", False),
    ("marker_deviation_error_max", "marker_deviation_error_max", False),
    ("marker_position_error_rms_m", "marker_position_error_rms_m", False),
    ("marker_angle_error_rms_rad", "marker_angle_error_rms_rad", False),
    ("post_release_oscillations", "post_release_oscillations", False),
)


def summarise(
    records: Sequence[TrialRecord], methods: Sequence[MethodSpec]
) -> list[dict[str, Any]]:
    """One summary per method (in `methods` order): counts, success rate, failure counts
    by reason, mean / sd / n / max of every figure (times over successful trials only,
    everything else over all trials), and the mean +- sd deviation curves on scaled time."""
    out = []
    for m in methods:
        rs = [r for r in records if r.method == m.name]
        ok = [r for r in rs if r.success]
        s: dict[str, Any] = {
            "method": m.name,
            "label": m.label,
            "dual_arm": m.dual_arm,
            "affordance": m.affordance,
            "hybrid": m.hybrid,
            "trials": len(rs),
            "successes": len(ok),
            "success_rate": len(ok) / len(rs) if rs else math.nan,
            "failures": {f: sum(r.failure == f for r in rs) for f in FAILURES},
            "seeds": [r.seed for r in rs],
        }
        for key, fld, only_ok in _STATS:
            vals = [getattr(r, fld) for r in (ok if only_ok else rs)]
            mean, sd, n = mean_sd(vals)
            finite = [v for v in vals if math.isfinite(v)]
            s[key] = {
                "mean": mean,
                "sd": sd,
                "n": n,
                "max": max(finite) if finite else math.nan,
                "p95": float(np.percentile(finite, 95)) if finite else math.nan,
            }
        for curve in (
            "deviation_scaled",
            "marker_deviation_scaled",
            "marker_truth_deviation_scaled",
        ):
            cs = [getattr(r, curve) for r in rs if len(getattr(r, curve))]
            mean_c, sd_c = band(cs) if cs else (np.array([]), np.array([]))
            s[curve] = {"n": len(cs), "mean": mean_c.tolist(), "sd": sd_c.tolist()}
        out.append(s)
    return out


def json_safe(v: Any) -> Any:
    """JSON-safe: NaN and infinities become null."""
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if isinstance(v, dict):
        return {k: json_safe(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [json_safe(x) for x in v]
    return v


def _fmt(stat: dict[str, Any], scale: float = 1.0, digits: int = 1) -> str:
    m, sd = stat["mean"], stat["sd"]
    if not math.isfinite(m):
        return "–"
    return f"{m * scale:.{digits}f} ± {sd * scale:.{digits}f}"


def _config_dict(config: ExperimentConfig) -> dict[str, Any]:
    return {
        "methods": [m.name for m in config.methods],
        "trials": config.trials,
        "seeds": config.seeds,
        "timeout_s": config.timeout,
        "fiducial": None if config.fiducial is None else asdict(config.fiducial),
        "monitors": None if config.monitors is None else asdict(config.monitors),
        "scaled_duration_s": SCALED_DURATION,
        "perturb": config.perturb,
        "perturbation_ranges": asdict(PerturbationRanges()) if config.perturb else None,
        "assemblies": list(config.assemblies),
    }


def peaks_table(summaries: Sequence[dict[str, Any]]) -> list[str]:
    """The pulling arm's peak force spread and its ringing after the release (issue 21)."""
    L = [
        "",
        "## Peak force and post-release oscillation",
        "",
        "Pulling arm, over all trials: 95th percentile and max of the peak mount force; "
        "swings of the mount force of more than 5 N after the release "
        "(`metrics.count_oscillations`).",
        "",
        "| method | peak mount force p95 [N] | peak mount force max [N] "
        "| post-release oscillations > 5 N | max |",
        "|---|---|---|---|---|",
    ]
    for s in summaries:
        f, o = s["peak_mount_force_disassembly_N"], s["post_release_oscillations"]
        L.append(
            "| {m} | {p95} | {fmax} | {osc} | {omax} |".format(
                m=s["method"],
                p95=f"{f['p95']:.1f}" if math.isfinite(f["p95"]) else "–",
                fmax=f"{f['max']:.1f}" if math.isfinite(f["max"]) else "–",
                osc=_fmt(o),
                omax=f"{o['max']:.0f}" if math.isfinite(o["max"]) else "–",
            )
        )
    return L


def summary_markdown(
    summaries: Sequence[dict[str, Any]],
    records: Sequence[TrialRecord],
    config: ExperimentConfig,
    command: str | None = None,
) -> str:
    """summary.md: the success-rate table with failure counts, times, forces, deviations;
    the fiducial table; one line per trial."""
    L: list[str] = ["# unsnap experiment: simulated reproduction", ""]
    if command:
        L += ["Command:", "", "```", command, "```", ""]
    L += [
        f"{config.trials} trial(s) per method, seeds {config.seeds[0]}..{config.seeds[-1]} "
        f"(the same for every method), session timeout {config.timeout:g} s. Every figure "
        "comes from the simulation; times are over successful trials, the rest over all "
        "trials; mean ± sd. Deviation = ||p - p0|| + 2 acos|q·q0| of the housing, "
        "in 10⁻³ (mm + mrad).",
        "",
        "| method | arms | affordance | control | success | failures | disassembly time [s] "
        "| pull time [s] | peak mount force, pulling arm [N] | peak mount force, fixing arm [N] "
        "| peak snap-fit force [N] | max deviation | final deviation |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in summaries:
        fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items() if v) or "none"
        L.append(
            "| {m} | {arms} | {aff} | {ctl} | {ok}/{n} ({rate:.0f} %) | {fails} | {t} | {pt} | {fd} "
            "| {ff} | {fh} | {dmax} | {dfin} |".format(
                m=s["method"],
                arms="dual" if s["dual_arm"] else "single",
                aff="yes" if s["affordance"] else "no",
                ctl="hybrid" if s["hybrid"] else "position",
                ok=s["successes"],
                n=s["trials"],
                rate=100.0 * s["success_rate"] if s["trials"] else 0.0,
                fails=fails,
                t=_fmt(s["disassembly_time_s"], digits=2),
                pt=_fmt(s["pull_time_s"], digits=2),
                fd=_fmt(s["peak_mount_force_disassembly_N"]),
                ff=_fmt(s["peak_mount_force_fixation_N"]),
                fh=_fmt(s["peak_hook_force_N"]),
                dmax=_fmt(s["deviation_max"], 1e3),
                dfin=_fmt(s["deviation_final"], 1e3),
            )
        )
    L += [
        "",
        "Failure reasons: " + "; ".join(f"{k} = {v}" for k, v in FAILURE_LABELS.items()) + ".",
    ]
    L += peaks_table(summaries)
    if config.fiducial is not None:
        f = config.fiducial
        L += [
            "",
            "## Fiducial measurement",
            "",
            f"ArUco {f.dictionary} id {f.marker_id}, {f.marker_length * 1000:g} mm, on the "
            f"{f.body}'s top face, seen by a {f.width}x{f.height} px camera "
            f"{f.camera_distance:g} m away every {f.period:g} s (fiducial.py). Marker-based "
            "deviation vs the true deviation of the same marker frame, 10⁻³ (mm + mrad); pose "
            "errors of the estimate against the true marker pose.",
            "",
            "| method | detected frames | max deviation (marker) | max deviation (truth) "
            "| deviation error rms | deviation error max | position error rms [mm] "
            "| angle error rms [deg] |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for s in summaries:
            L.append(
                "| {m} | {det} | {dm} | {dt} | {er} | {em} | {pe} | {ae} |".format(
                    m=s["method"],
                    det=_fmt(s["marker_detection_rate"], 100.0, 0) + " %"
                    if math.isfinite(s["marker_detection_rate"]["mean"])
                    else "–",
                    dm=_fmt(s["marker_deviation_max"], 1e3),
                    dt=_fmt(s["marker_truth_deviation_max"], 1e3),
                    er=_fmt(s["marker_deviation_error_rms"], 1e3, 2),
                    em=_fmt(s["marker_deviation_error_max"], 1e3, 2),
                    pe=_fmt(s["marker_position_error_rms_m"], 1e3, 2),
                    ae=_fmt(s["marker_angle_error_rms_rad"], math.degrees(1.0), 3),
                )
            )
    L += [
        "",
        "## Trials",
        "",
        "| method | seed | outcome | disassembly time [s] | duration [s] | note |",
        "|---|---|---|---|---|---|",
    ]
    for r in records:
        outcome = "success" if r.success else (r.failure or "failed")
        note = (
            (r.failure_note or "").splitlines()[-1:]
            if r.failure == ERROR
            else [r.failure_note or ""]
        )
        L.append(
            f"| {r.method} | {r.seed} | {outcome} | {_num(r.disassembly_time_s)} "
            f"| {_num(r.duration_s)} | {' '.join(note).replace('|', '/')} |"
        )
    return "\n".join(L) + "\n"


def _num(v: float, digits: int = 2) -> str:
    return f"{v:.{digits}f}" if math.isfinite(v) else "–"


def _summary_rows(summaries: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    rows = []
    for s in summaries:
        row: dict[str, Any] = {
            k: s[k]
            for k in (
                "method",
                "dual_arm",
                "affordance",
                "hybrid",
                "trials",
                "successes",
                "success_rate",
            )
        }
        for f, n in s["failures"].items():
            row[f"failures_{f}"] = n
        for key, _fld, _ok in _STATS:
            for part in ("mean", "sd", "n"):
                row[f"{key}_{part}"] = s[key][part]
        rows.append(row)
    return rows


def write_csv(path: Path, rows: Sequence[dict[str, Any]]) -> None:
    """`rows` as CSV, the first row's keys as the header; NaN and infinities empty."""
    with path.open("w", newline="") as fh:
        if not rows:
            return
        w = csv.DictWriter(fh, fieldnames=list(rows[0]))
        w.writeheader()
        for r in rows:
            w.writerow(
                {
                    k: ("" if isinstance(v, float) and not math.isfinite(v) else v)
                    for k, v in r.items()
                }
            )


def write_tables(
    out: Path,
    config: ExperimentConfig,
    records: Sequence[TrialRecord],
    *,
    command: str | None = None,
) -> tuple[list[dict[str, Any]], list[Path]]:
    """Write results.json/.csv (per trial) and summary.md/.csv/.json (per method) to
    `out` (created); return the summaries and the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    summaries = summarise(records, config.methods)
    paths = []
    p = out / "results.json"
    p.write_text(
        json.dumps(
            json_safe(
                {
                    "command": command,
                    "config": {**_config_dict(config), "workers": config.workers},
                    "scaled_time_s": scaled_time_axis().tolist(),
                    "trials": [asdict(r) for r in records],
                }
            ),
            indent=1,
        )
    )
    paths.append(p)
    p = out / "results.csv"
    write_csv(p, [r.row() for r in records])
    paths.append(p)
    p = out / "summary.json"
    p.write_text(
        json.dumps(
            json_safe(
                {
                    "command": command,
                    "config": _config_dict(config),
                    "scaled_time_s": scaled_time_axis().tolist(),
                    "methods": summaries,
                }
            ),
            indent=1,
        )
    )
    paths.append(p)
    p = out / "summary.csv"
    write_csv(p, _summary_rows(summaries))
    paths.append(p)
    p = out / "summary.md"
    p.write_text(summary_markdown(summaries, records, config, command))
    paths.append(p)
    return summaries, paths
