"""`unsnap affordance ...`: affordance commands (disassembly directions; grasps elsewhere)."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from unsnap.console import print_error
from unsnap.errors import ConfigError, UnsnapError, check_output_file

app = typer.Typer(
    help="Affordances computed from a part's geometry: which way snap-fits release, and how hard they hold.",
    no_args_is_help=True,
)


@app.callback()
def _affordance() -> None:
    """Affordances computed from a part's geometry (see the commands below)."""


def _fmt(x: float, digits: int = 1) -> str:
    return f"{x:.{digits}f}" if math.isfinite(x) else "inf"


@app.command("directions")
def directions(
    assembly: Annotated[
        Path | None,
        typer.Argument(
            help="Assembly YAML file (default: the built-in condenser unit).", show_default=False
        ),
    ] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Also write the full report to this JSON file.")
    ] = None,
    part: Annotated[
        str | None, typer.Option("--part", help="Part to take off (default: the file's target).")
    ] = None,
) -> None:
    """Print each snap-fit's release (class, best angle, forces) and the part's disassembly
    direction (the pull with the least peak force whose path is not blocked).

    Example: unsnap affordance directions --json directions.json
    """
    from unsnap.affordance.directions import estimate_directions
    from unsnap.assembly import load_assembly, load_builtin

    console = Console(width=max(Console().width, 100))
    err = Console(stderr=True)
    try:
        if json_out is not None:  # before the work, so the table is not printed in vain
            check_output_file(json_out, field="--json")
        asm = load_builtin() if assembly is None else load_assembly(assembly)
        if part is not None and part not in asm.parts:
            raise ConfigError(
                f"no part {part!r} in {asm.name!r}; parts: {', '.join(asm.parts)}", field="--part"
            )
        report = estimate_directions(asm, part)
    except UnsnapError as e:
        print_error(err, e)
        raise typer.Exit(code=2) from None

    table = Table(title=f"snap-fits of {report.part!r} in {report.assembly!r}")
    for col in ("mate", "mode", "class", "angle°", "P N", "W' N", "F N", "strain %", "notes"):
        table.add_column(
            col, justify="left" if col in ("mate", "mode", "class", "notes") else "right"
        )
    for m in report.mates:
        notes = []
        if m.self_locking:
            notes.append("self-locking")
        if m.destructive:
            notes.append("breaks first")
        table.add_row(
            m.mate,
            m.lateral,
            m.classification,
            _fmt(math.degrees(m.angle)),
            _fmt(m.deflection_force, 2),
            _fmt(m.straight_pull_force, 2),
            _fmt(m.peak_force, 2),
            f"{100 * m.strain_at_release:.2f}/{100 * m.permissible_strain:.1f}",
            ", ".join(notes) or "-",
        )
    console.print(table)
    console.print(
        "mode: guided = part held sideways at the mate, free = its motion helps; angle: best pull, "
        "from the separation axis toward the release direction; P: deflection force; W': straight "
        "pull; F: force at the best angle; strain: at release / allowed."
    )

    d = report.direction
    vec = ", ".join(f"{x:+.3f}" for x in d.direction_world)
    console.print(
        f"[bold]{d.part}[/bold]: {d.classification} pull along ({vec}), tilted "
        f"{math.degrees(d.tilt):.1f} deg from the separation axis; peak force {_fmt(d.peak_force)} N "
        f"(straight pull {_fmt(d.straight_pull_force)} N)"
    )
    pp = ", ".join(f"{x:.3f}" for x in d.pull_point_world)
    console.print(
        f"pull at ({pp}) m; releases: " + ", ".join(f"{n} @ {f:.1f} N" for n, f in d.release_order)
    )
    for i, a in enumerate(d.arrows, 1):
        s = ", ".join(f"{x:.3f}" for x in a.start)
        v = ", ".join(f"{1000 * x:.1f}" for x in a.vector)
        console.print(f"arrow {i}: from ({s}) m by ({v}) mm")
    if json_out is not None:
        json_out.write_text(json.dumps(report.to_dict(), indent=2))
        console.print(f"wrote {json_out}")
