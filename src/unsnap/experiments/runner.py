"""Run every (method, seed) trial of an experiment in worker processes and collect the
records in a fixed order, so the same seed gives the same tables whatever the scheduling."""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from unsnap.errors import ConfigError, check_range
from unsnap.experiments.fiducial import FiducialConfig
from unsnap.experiments.methods import MethodSpec
from unsnap.experiments.trial import TrialRecord, TrialSpec, run_trial
from unsnap.teleop.session_config import MonitorConfig


@dataclass(frozen=True)
class ExperimentConfig:
    """methods: in report order; trials per method, with seeds seed, seed + 1, ... (the
    same list for every method, so methods meet the same operator behaviour); workers:
    processes (1 runs in this process); timeout [s] per session; fiducial: the marker
    measurement (None: off); monitors: failure thresholds (None: the session's defaults);
    perturb: each trial's physics drawn from its seed (`experiments.perturb`);
    assemblies: the assembly files to run every method and seed on, in report order (None
    in it: the built-in condenser unit)."""

    methods: tuple[MethodSpec, ...]
    trials: int = 10
    seed: int = 0
    workers: int = 2
    timeout: float = 40.0
    fiducial: FiducialConfig | None = field(default_factory=FiducialConfig)
    monitors: MonitorConfig | None = None
    perturb: bool = False
    assemblies: tuple[str | None, ...] = (None,)

    def __post_init__(self) -> None:
        if not self.methods:
            raise ConfigError("no methods to run", field="methods")
        if not self.assemblies:
            raise ConfigError("no assemblies to run", field="assemblies")
        if len(set(self.assemblies)) != len(self.assemblies):
            raise ConfigError("an assembly is listed twice", field="assemblies")
        if len(set(self.methods)) != len(self.methods):
            raise ConfigError("a method is listed twice", field="methods")
        for name in ("trials", "workers"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ConfigError(f"expected a positive integer, got {v!r}", field=name)
        check_range(
            self.timeout, field="timeout", low=0.0, low_inclusive=False, high=3600.0, unit="s"
        )

    @property
    def seeds(self) -> list[int]:
        return [self.seed + i for i in range(self.trials)]

    def specs(self) -> list[TrialSpec]:
        """Every trial, seed-major (each seed's methods together, so a partial run is
        balanced across methods), assembly by assembly."""
        return [
            TrialSpec(
                m,
                s,
                timeout=self.timeout,
                fiducial=self.fiducial,
                monitors=self.monitors,
                perturb=self.perturb,
                assembly=a,
            )
            for a in self.assemblies
            for s in self.seeds
            for m in self.methods
        ]


def run_trials(
    specs: Sequence[TrialSpec],
    *,
    workers: int = 2,
    on_result: Callable[[TrialRecord], None] | None = None,
) -> list[TrialRecord]:
    """Run `specs` (in `workers` spawned processes, or here for 1) and return their records
    in the order of `specs`; `on_result` is called in this process as each one finishes."""
    if not isinstance(workers, int) or workers < 1:
        raise ConfigError(
            f"expected a positive number of workers, got {workers!r}", field="workers"
        )
    records: list[TrialRecord | None] = [None] * len(specs)
    if workers == 1 or len(specs) <= 1:
        for i, spec in enumerate(specs):
            records[i] = rec = run_trial(spec)
            if on_result is not None:
                on_result(rec)
    else:
        # spawn: a fresh interpreter per worker (no forked GL or MuJoCo state), the same on
        # every platform.
        ctx = mp.get_context("spawn")
        with ctx.Pool(min(workers, len(specs))) as pool:
            for i, rec in pool.imap_unordered(_indexed, list(enumerate(specs)), chunksize=1):
                records[i] = rec
                if on_result is not None:
                    on_result(rec)
    return [r for r in records if r is not None]


def _indexed(item: tuple[int, TrialSpec]) -> tuple[int, TrialRecord]:
    i, spec = item
    return i, run_trial(spec)


def run_experiment(
    config: ExperimentConfig, *, on_result: Callable[[TrialRecord], None] | None = None
) -> list[TrialRecord]:
    """Every trial of `config`, ordered by assembly and method (config order), then seed."""
    records = run_trials(config.specs(), workers=config.workers, on_result=on_result)
    order = {m.name: i for i, m in enumerate(config.methods)}
    where = {a: i for i, a in enumerate(config.assemblies)}
    return sorted(records, key=lambda r: (where[r.assembly_file], order[r.method], r.seed))
