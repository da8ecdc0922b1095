"""PNG plots of an experiment (matplotlib, Agg backend): pose deviation vs normalised
time per method (trials, mean and +-1 sd band), success and failure counts, peak-force
distributions, and the fiducial measurement against the truth."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from unsnap.experiments.metrics import SCALED_DURATION, scaled_time_axis
from unsnap.experiments.report import FAILURES
from unsnap.experiments.trial import TrialRecord

_FAIL_COLOURS = {
    "slipped": "#e6a23c",
    "mount_overload": "#d62728",
    "range_of_motion": "#9467bd",
    "snapfit_damaged": "#8c564b",
    "timeout": "#7f7f7f",
    "estop": "#17becf",
    "operator_lost": "#bcbd22",
    "error": "#000000",
}
_OK = "#2ca02c"
_MILLI = 1e3


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def _panels(plt: Any, n: int, *, height: float = 3.2) -> tuple[Any, list[Any]]:
    cols = min(n, 4)
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(
        rows, cols, figsize=(4.2 * cols, height * rows), squeeze=False, sharey=True
    )
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def plot_deviation(
    summaries: Sequence[dict[str, Any]], records: Sequence[TrialRecord], path: Path
) -> Path:
    """Ground-truth deviation on scaled time: one panel per method, each trial thin
    (green: success, red: failed), the mean bold with a +-1 sd band (cut at 0: a
    deviation is never negative)."""
    plt = _pyplot()
    tau = scaled_time_axis()
    fig, axes = _panels(plt, len(summaries))
    for ax, s in zip(axes, summaries, strict=True):
        for r in records:
            if r.method == s["method"] and len(r.deviation_scaled) == len(tau):
                ax.plot(
                    tau,
                    np.asarray(r.deviation_scaled) * _MILLI,
                    color=_OK if r.success else "#d62728",
                    lw=0.7,
                    alpha=0.45,
                )
        c = s["deviation_scaled"]
        if c["n"]:
            mean, sd = np.asarray(c["mean"]) * _MILLI, np.asarray(c["sd"]) * _MILLI
            ax.fill_between(
                tau, np.maximum(mean - sd, 0.0), mean + sd, color="#1f77b4", alpha=0.2, lw=0
            )
            ax.plot(tau, mean, color="#1f77b4", lw=2.0, label=f"mean of {c['n']} ± sd (≥ 0)")
            ax.legend(loc="upper left", fontsize=8)
        ax.set_title(f"{s['method']} ({s['successes']}/{s['trials']} ok)", fontsize=10)
        ax.set_xlabel(f"normalised time [s] (each trial scaled to {SCALED_DURATION:g} s)")
        ax.set_xlim(0, SCALED_DURATION)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("housing deviation [mm + mrad]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_deviation_means(summaries: Sequence[dict[str, Any]], path: Path) -> Path:
    """The methods' mean deviation curves (+-1 sd) in one plot."""
    plt = _pyplot()
    tau = scaled_time_axis()
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    for s in summaries:
        c = s["deviation_scaled"]
        if not c["n"]:
            continue
        mean, sd = np.asarray(c["mean"]) * _MILLI, np.asarray(c["sd"]) * _MILLI
        (line,) = ax.plot(tau, mean, lw=2.0, label=f"{s['method']} (n={c['n']})")
        ax.fill_between(
            tau, np.maximum(mean - sd, 0.0), mean + sd, color=line.get_color(), alpha=0.15, lw=0
        )
    ax.set_xlabel(f"normalised time [s] (each trial scaled to {SCALED_DURATION:g} s)")
    ax.set_ylabel("housing deviation [mm + mrad]")
    ax.set_xlim(0, SCALED_DURATION)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_success(summaries: Sequence[dict[str, Any]], path: Path) -> Path:
    """Stacked bars per method: successes, then each failure reason."""
    plt = _pyplot()
    names = [s["method"] for s in summaries]
    x = np.arange(len(names))
    fig, ax = plt.subplots(figsize=(max(4.0, 1.3 * len(names) + 2.5), 3.8))
    bottom = np.zeros(len(names))
    ok = np.array([s["successes"] for s in summaries], dtype=float)
    ax.bar(x, ok, color=_OK, label="success")
    bottom += ok
    for f in FAILURES:
        n = np.array([s["failures"].get(f, 0) for s in summaries], dtype=float)
        if n.any():
            ax.bar(x, n, bottom=bottom, color=_FAIL_COLOURS.get(f, "#444444"), label=f)
            bottom += n
    for xi, s in zip(x, summaries, strict=True):
        ax.text(xi, bottom[xi] + 0.05, f"{100 * s['success_rate']:.0f} %", ha="center", fontsize=9)
    ax.set_xticks(x, names, rotation=20, ha="right", fontsize=8)
    ax.set_ylabel("trials")
    ax.set_ylim(0, max(1.0, float(bottom.max())) * 1.15)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_peak_forces(
    summaries: Sequence[dict[str, Any]], records: Sequence[TrialRecord], path: Path
) -> Path:
    """Per-trial peak mount force of each arm and peak snap-fit force, per method (points,
    green success / red failed, with a box), and the mount rating."""
    plt = _pyplot()
    names = [s["method"] for s in summaries]
    fields = (
        ("peak_mount_force_disassembly_N", "peak mount force, pulling arm [N]"),
        ("peak_mount_force_fixation_N", "peak mount force, fixing arm [N]"),
        ("peak_hook_force_N", "peak snap-fit force [N]"),
    )
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 3.8))
    rng = np.random.default_rng(0)  # jitter of the points only
    for ax, (fld, label) in zip(axes, fields, strict=True):
        data = []
        for i, name in enumerate(names):
            rs = [r for r in records if r.method == name and np.isfinite(getattr(r, fld))]
            v = np.array([getattr(r, fld) for r in rs])
            data.append(v)
            if v.size:
                ax.scatter(
                    i + rng.uniform(-0.12, 0.12, v.size),
                    v,
                    s=14,
                    c=[_OK if r.success else "#d62728" for r in rs],
                    zorder=3,
                )
        if any(d.size for d in data):
            ax.boxplot(
                [d if d.size else np.array([np.nan]) for d in data],
                positions=range(len(names)),
                widths=0.5,
                showfliers=False,
            )
        if fld.startswith("peak_mount"):
            limits = {r.mount_force_limit_N for r in records if np.isfinite(r.mount_force_limit_N)}
            for lim in limits:
                ax.axhline(lim, color="#d62728", ls="--", lw=1, label=f"mount rating {lim:g} N")
            if limits:
                ax.legend(fontsize=8)
        ax.set_xticks(range(len(names)), names, rotation=20, ha="right", fontsize=8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_marker(summaries: Sequence[dict[str, Any]], path: Path) -> Path:
    """Per method: the marker-based deviation and the true deviation of the marker frame
    (means over trials, +-1 sd band for the marker)."""
    plt = _pyplot()
    tau = scaled_time_axis()
    fig, axes = _panels(plt, len(summaries))
    for ax, s in zip(axes, summaries, strict=True):
        est, tru = s["marker_deviation_scaled"], s["marker_truth_deviation_scaled"]
        if est["n"]:
            m, sd = np.asarray(est["mean"]) * _MILLI, np.asarray(est["sd"]) * _MILLI
            ax.fill_between(tau, np.maximum(m - sd, 0.0), m + sd, color="#ff7f0e", alpha=0.2, lw=0)
            ax.plot(tau, m, color="#ff7f0e", lw=2.0, label="ArUco estimate")
        if tru["n"]:
            ax.plot(tau, np.asarray(tru["mean"]) * _MILLI, "k--", lw=1.2, label="ground truth")
        if est["n"] or tru["n"]:
            ax.legend(fontsize=8, loc="upper left")
        ax.set_title(s["method"], fontsize=10)
        ax.set_xlabel("normalised time [s]")
        ax.set_xlim(0, SCALED_DURATION)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("marker deviation [mm + mrad]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(
    out: Path,
    summaries: Sequence[dict[str, Any]],
    records: Sequence[TrialRecord],
    *,
    fiducial: bool = True,
) -> list[Path]:
    """All plots into `out`; returns their paths."""
    out.mkdir(parents=True, exist_ok=True)
    paths = [
        plot_deviation(summaries, records, out / "deviation.png"),
        plot_deviation_means(summaries, out / "deviation_means.png"),
        plot_success(summaries, out / "success.png"),
        plot_peak_forces(summaries, records, out / "peak_forces.png"),
    ]
    if fiducial:
        paths.append(plot_marker(summaries, out / "marker_deviation.png"))
    return paths
