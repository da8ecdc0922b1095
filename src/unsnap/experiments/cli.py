"""`unsnap experiment`: the paper's evaluation in simulation. The command function is
registered on the main `unsnap` app; `python -m unsnap.experiments.cli` runs it alone."""

from __future__ import annotations

import math
import shlex
import time
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)
from rich.table import Table

from unsnap.assembly.cli import AssemblyFile
from unsnap.console import print_error
from unsnap.errors import ConfigError, UnsnapError, check_output_dir

if TYPE_CHECKING:
    from unsnap.experiments.trial import TrialRecord


_METHOD_HELP = (
    "Method (repeat, or comma-separate): baseline, comparison, proposed, or any of the "
    "ablation's combinations named like single-no_affordance-position. Default: the "
    "paper's three (all eight with --ablation)."
)


def experiment(
    methods: Annotated[
        list[str] | None, typer.Option("--methods", "-m", help=_METHOD_HELP, show_default=False)
    ] = None,
    trials: Annotated[int, typer.Option(min=1, help="Trials per method.")] = 10,
    seed: Annotated[
        int, typer.Option(help="First seed; trials use seed, seed+1, ... for every method.")
    ] = 0,
    workers: Annotated[int, typer.Option(min=1, help="Worker processes (1: in this process).")] = 2,
    out: Annotated[Path, typer.Option("--out", "-o", help="Output folder.")] = Path(
        "runs/experiment"
    ),
    ablation: Annotated[
        bool, typer.Option("--ablation", help="Run the full 2x2x2 ablation (with no affordance).")
    ] = False,
    timeout: Annotated[
        float, typer.Option(min=0.1, max=3600.0, help="Session timeout per trial, in seconds.")
    ] = 40.0,
    fiducial: Annotated[
        bool,
        typer.Option(
            "--fiducial/--no-fiducial",
            help="Also measure the deviation from an ArUco marker in the simulated camera.",
        ),
    ] = True,
    fiducial_period: Annotated[
        float,
        typer.Option(min=0.005, max=10.0, help="Time between fiducial camera frames, in seconds."),
    ] = 0.2,
    perturb: Annotated[
        bool,
        typer.Option(
            "--perturb",
            help="Draw each trial's physics from its seed (friction, masses, snap-fit "
            "stiffness and undercut, grip force, start pose, sensor noise; ranges in "
            "unsnap.experiments.perturb); the drawn values go into results.json.",
        ),
    ] = False,
    assembly: AssemblyFile = None,
    assemblies: Annotated[
        str | None,
        typer.Option(
            "--assemblies",
            help="Run on many assemblies: a folder of .yaml files or a glob (quote it); "
            "adds assemblies.md/.csv/.json (per assembly: success, forces, the release "
            "force measured against the affordance's prediction).",
        ),
    ] = None,
) -> None:
    """Run the paper's evaluation in simulation: every method for N trials with the
    simulated operator (the same seeds for every method), in parallel worker processes.
    Writes results.json/.csv (per trial), summary.md/.csv/.json (success rate, failure
    reasons, times, peak forces, pose deviation, fiducial error) and PNG plots into --out.

    Example: unsnap experiment --methods baseline,comparison,proposed --trials 10 --workers 2 --out runs/experiment

    Robustness sweep: unsnap experiment --methods proposed --trials 20 --perturb --out runs/perturbed

    Many assemblies: unsnap experiment --methods proposed --trials 1 --assemblies 'runs/gen/*.yaml' --out runs/gen-exp
    """
    from unsnap.assembly.loader import load_assembly
    from unsnap.experiments.assemblies import resolve_assemblies
    from unsnap.experiments.fiducial import FiducialConfig
    from unsnap.experiments.methods import resolve_methods
    from unsnap.experiments.pipeline import run_and_write
    from unsnap.experiments.runner import ExperimentConfig

    err = Console(stderr=True)
    console = Console()
    try:
        if assembly is not None and assemblies is not None:
            raise ConfigError("give --assembly or --assemblies, not both", field="--assemblies")
        files: tuple[str | None, ...] = (None,)
        if assemblies is not None:
            files = tuple(resolve_assemblies(assemblies))
        elif assembly is not None:
            load_assembly(assembly)  # a bad file fails here, not in every trial
            files = (str(assembly),)
        specs = resolve_methods(methods, ablation=ablation)
        fid = replace(FiducialConfig(), period=fiducial_period) if fiducial else None
        config = ExperimentConfig(
            methods=tuple(specs),
            trials=trials,
            seed=seed,
            workers=workers,
            timeout=timeout,
            fiducial=fid,
            perturb=perturb,
            assemblies=files,
        )
        check_output_dir(out, field="--out")  # before the trials, not after them
    except UnsnapError as e:
        print_error(err, e)
        raise typer.Exit(code=2) from None
    command = " ".join(
        [
            "unsnap experiment",
            f"--methods {','.join(m.name for m in specs)}",
            f"--trials {trials}",
            f"--seed {seed}",
            f"--workers {workers}",
            f"--out {shlex.quote(str(out))}",
            *(["--ablation"] if ablation else []),
            f"--timeout {timeout:g}",
            f"--fiducial-period {fiducial_period:g}" if fiducial else "--no-fiducial",
            *(["--perturb"] if perturb else []),
            *([f"--assembly {shlex.quote(str(assembly))}"] if assembly is not None else []),
            *([f"--assemblies {shlex.quote(assemblies)}"] if assemblies is not None else []),
        ]
    )
    n = len(specs) * trials * len(files)
    on = "" if files == (None,) else f" x {len(files)} assembly file(s)"
    console.print(
        f"[bold]unsnap experiment[/]: {len(specs)} method(s) x {trials} trial(s){on} = {n}, "
        f"{workers} worker(s) -> {out}"
    )
    t0 = time.perf_counter()
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=console,
    ) as progress:
        task = progress.add_task("trials", total=n)

        def on_result(rec: TrialRecord) -> None:
            outcome = "[green]success[/]" if rec.success else f"[red]{rec.failure}[/]"
            t = rec.disassembly_time_s
            where = "" if rec.assembly_file is None else f"{rec.assembly} "
            progress.console.print(
                f"  {where}{rec.method} seed {rec.seed}: {outcome}"
                + (f", released at {t:.2f} s" if math.isfinite(t) else "")
                + f" ({rec.wall_time_s:.1f} s wall)"
            )
            progress.advance(task)

        try:
            result = run_and_write(config, out, command=command, on_result=on_result)
        except UnsnapError as e:
            print_error(err, e)
            raise typer.Exit(code=2) from None

    table = Table(title=f"{n} trials in {time.perf_counter() - t0:.0f} s")
    for col in (
        "method",
        "success",
        "failures",
        "time (s)",
        "peak mount force, pulling arm [N]",
        "max deviation [mm+mrad]",
    ):
        table.add_column(col)
    for s in result.summaries:
        fails = ", ".join(f"{k} {v}" for k, v in s["failures"].items() if v) or "-"
        dt, fm, dv = (
            s["disassembly_time_s"],
            s["peak_mount_force_disassembly_N"],
            s["deviation_max"],
        )
        table.add_row(
            s["method"],
            f"{s['successes']}/{s['trials']}",
            fails,
            f"{dt['mean']:.2f} ± {dt['sd']:.2f}" if dt["n"] else "-",
            f"{fm['mean']:.0f} ± {fm['sd']:.0f}" if fm["n"] else "-",
            f"{dv['mean'] * 1e3:.1f} ± {dv['sd'] * 1e3:.1f}" if dv["n"] else "-",
        )
    console.print(table)
    if result.assemblies:
        _print_assemblies(console, result.assemblies)
    console.print("wrote " + ", ".join(p.name for p in result.paths) + f" in {out}")


def _print_assemblies(console: Console, rows: list[dict]) -> None:
    from unsnap.experiments.assemblies import RELEASE_TOLERANCE, overall

    table = Table(title="per assembly (release force: measured in the simulation / predicted)")
    for col in ("assembly", "method", "success", "failures", "pulling arm [N]", "release [N]"):
        table.add_column(col)
    for r in rows:
        meas, pred = r["peak_release_force_N"], r["predicted_release_force_N"]
        table.add_row(
            r["assembly"],
            r["method"],
            f"{r['successes']}/{r['trials']}",
            ", ".join(f"{k} {v}" for k, v in r["failures"].items()) or "-",
            f"{r['peak_mount_force_disassembly_N']:.0f}"
            if math.isfinite(r["peak_mount_force_disassembly_N"])
            else "-",
            (
                f"{meas:.1f} / {pred:.1f} ({r['release_ratio']:.2f})"
                if math.isfinite(r["release_ratio"])
                else "-"
            ),
        )
    console.print(table)
    for m, o in overall(rows).items():
        console.print(
            f"{m}: {o['successes']}/{o['trials']} trials succeeded on {o['assemblies']} "
            f"assemblies; release force within {RELEASE_TOLERANCE:.0%} of the prediction on "
            f"{o['release_agrees']}/{o['assemblies']}"
        )


def main() -> None:
    app = typer.Typer(add_completion=False)
    app.command()(experiment)
    app()


if __name__ == "__main__":
    main()
