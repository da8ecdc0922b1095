"""An experiment end to end: run every trial, then write the tables and the plots."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from unsnap.experiments.assemblies import summarise_assemblies, write_assemblies
from unsnap.experiments.plots import write_plots
from unsnap.experiments.report import write_tables
from unsnap.experiments.runner import ExperimentConfig, run_experiment
from unsnap.experiments.trial import TrialRecord


@dataclass(frozen=True)
class ExperimentOutput:
    records: list[TrialRecord]
    summaries: list[dict[str, Any]]
    paths: list[Path]
    assemblies: list[dict[str, Any]]  # per (assembly, method); empty for the built-in unit


def run_and_write(
    config: ExperimentConfig,
    out: Path,
    *,
    command: str | None = None,
    on_result: Callable[[TrialRecord], None] | None = None,
) -> ExperimentOutput:
    """Run `config` and write results.json/.csv, summary.md/.csv/.json and the PNG plots
    into `out`; with assembly files, also assemblies.md/.csv/.json (per assembly)."""
    records = run_experiment(config, on_result=on_result)
    summaries, paths = write_tables(out, config, records, command=command)
    paths += write_plots(out, summaries, records, fiducial=config.fiducial is not None)
    per_assembly: list[dict[str, Any]] = []
    if config.assemblies != (None,):
        per_assembly = summarise_assemblies(records)
        paths += write_assemblies(out, per_assembly)
    return ExperimentOutput(records, summaries, paths, per_assembly)
