"""Experiments over many assemblies: which files to run (`--assemblies DIR_OR_GLOB`) and
the per-assembly report (success, failure reasons, forces, and the release force measured
in the simulation next to the affordance's prediction)."""

from __future__ import annotations

import glob
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from unsnap.errors import ConfigError
from unsnap.experiments.metrics import mean_sd
from unsnap.experiments.report import json_safe, write_csv
from unsnap.experiments.trial import TrialRecord

RELEASE_TOLERANCE = 0.10
"""Measured release force within this fraction of the predicted one counts as agreeing."""

_SUFFIXES = (".yaml", ".yml")


def resolve_assemblies(pattern: str) -> list[str]:
    """The assembly files `pattern` names: a folder (its *.yaml / *.yml files), a glob, or
    one file; sorted, so runs list them in a fixed order. ConfigError when none matches."""
    p = Path(pattern)
    if p.is_dir():
        found = sorted(str(f) for f in p.iterdir() if f.suffix in _SUFFIXES and f.is_file())
        what = f"folder {pattern} has no .yaml or .yml file"
    elif p.is_file():
        found = [str(p)]
        what = ""
    else:
        found = sorted(f for f in glob.glob(pattern) if Path(f).suffix in _SUFFIXES)
        what = f"no .yaml or .yml file matches {pattern!r}"
    if not found:
        raise ConfigError(what, field="--assemblies")
    return found


def summarise_assemblies(records: Sequence[TrialRecord]) -> list[dict[str, Any]]:
    """One row per (assembly, method), in the order of `records`: trials, successes,
    failure reasons, the pulling arm's peak mount force, and the release force measured
    (mean over trials) against the prediction, with their ratio and whether they agree
    within RELEASE_TOLERANCE."""
    groups: dict[tuple[str, str | None, str], list[TrialRecord]] = {}
    for r in records:
        groups.setdefault((r.assembly, r.assembly_file, r.method), []).append(r)
    rows = []
    for (name, file, method), rs in groups.items():
        measured, _, n_meas = mean_sd([r.peak_release_force_N for r in rs])
        predicted = next(
            (r.predicted_release_force_N for r in rs if math.isfinite(r.predicted_release_force_N)),
            math.nan,
        )
        mount, _, _ = mean_sd([r.peak_mount_force_disassembly_N for r in rs])
        ratio = measured / predicted if predicted > 0 and n_meas else math.nan
        reasons: dict[str, int] = {}
        for r in rs:
            if not r.success:
                key = r.failure or "?"
                reasons[key] = reasons.get(key, 0) + 1
        rows.append(
            {
                "assembly": name,
                "file": file,
                "method": method,
                "trials": len(rs),
                "successes": sum(r.success for r in rs),
                "failures": reasons,
                "errors": [r.failure_reason for r in rs if r.failure == "error"],
                "peak_mount_force_disassembly_N": mount,
                "peak_release_force_N": measured,
                "predicted_release_force_N": predicted,
                "release_ratio": ratio,
                "release_agrees": bool(
                    math.isfinite(ratio) and abs(ratio - 1.0) <= RELEASE_TOLERANCE
                ),
            }
        )
    return rows


def overall(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Totals over the rows of `summarise_assemblies` (per method)."""
    out: dict[str, Any] = {}
    for r in rows:
        o = out.setdefault(
            r["method"],
            {"assemblies": 0, "trials": 0, "successes": 0, "all_succeeded": 0, "release_agrees": 0},
        )
        o["assemblies"] += 1
        o["trials"] += r["trials"]
        o["successes"] += r["successes"]
        o["all_succeeded"] += r["successes"] == r["trials"]
        o["release_agrees"] += r["release_agrees"]
    return out


def _num(v: float, fmt: str = ".1f") -> str:
    return format(v, fmt) if isinstance(v, float) and math.isfinite(v) else "-"


def assemblies_markdown(rows: Sequence[dict[str, Any]]) -> str:
    lines = [
        "# Per assembly",
        "",
        "Release force: the pull against the hooks and the part's weight along the "
        "affordance's direction, the peak measured in the simulation (mean over trials) and "
        "the affordance's quasi-static prediction; agrees: within "
        f"{RELEASE_TOLERANCE:.0%}.",
        "",
        "| assembly | method | success | failures | peak mount force, pulling arm [N] "
        "| release force measured / predicted [N] | ratio | agrees |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        fails = ", ".join(f"{k} {v}" for k, v in r["failures"].items()) or "-"
        lines.append(
            f"| {r['assembly']} | {r['method']} | {r['successes']}/{r['trials']} | {fails} "
            f"| {_num(r['peak_mount_force_disassembly_N'], '.0f')} "
            f"| {_num(r['peak_release_force_N'])} / {_num(r['predicted_release_force_N'])} "
            f"| {_num(r['release_ratio'], '.2f')} | {'yes' if r['release_agrees'] else 'no'} |"
        )
    lines += [
        "",
        "| method | assemblies | trials succeeded | assemblies all succeeded "
        "| release force agrees |",
        "|---|---|---|---|---|",
    ]
    for m, o in overall(rows).items():
        lines.append(
            f"| {m} | {o['assemblies']} | {o['successes']}/{o['trials']} "
            f"| {o['all_succeeded']}/{o['assemblies']} | {o['release_agrees']}/{o['assemblies']} |"
        )
    errors = [(r["assembly"], e) for r in rows for e in r["errors"]]
    if errors:
        lines += ["", "Trials that raised:", ""]
        lines += [f"- {a}: {e}" for a, e in errors]
    return "\n".join(lines) + "\n"


def write_assemblies(out: Path, rows: Sequence[dict[str, Any]]) -> list[Path]:
    """assemblies.md / .csv / .json in `out`; the paths written."""
    out.mkdir(parents=True, exist_ok=True)
    md = out / "assemblies.md"
    md.write_text(assemblies_markdown(rows))
    js = out / "assemblies.json"
    js.write_text(
        json.dumps(json_safe({"assemblies": list(rows), "overall": overall(rows)}), indent=1)
    )
    cs = out / "assemblies.csv"
    write_csv(
        cs,
        [
            {
                **{k: v for k, v in r.items() if k not in ("failures", "errors")},
                "failures": "; ".join(f"{k} {v}" for k, v in r["failures"].items()),
            }
            for r in rows
        ],
    )
    return [md, cs, js]
