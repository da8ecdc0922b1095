"""`unsnap assembly ...`: commands that make assembly files."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console

from unsnap.console import print_error
from unsnap.errors import UnsnapError, check_output_file

AssemblyFile = Annotated[
    Path | None,
    typer.Option(
        "--assembly",
        help="Assembly YAML to take apart (default: the built-in condenser unit); its target "
        "part is pulled off the part its hooks catch on.",
    ),
]
"""The `--assembly FILE` option of the commands that run a session (demo, teleop,
controller, experiment); `builtin.load_assembly_or_builtin` reads it."""

app = typer.Typer(
    help="Assembly files: generate random but valid snap-fit assemblies.",
    no_args_is_help=True,
)


@app.callback()
def _assembly() -> None:
    """Assembly files (see the commands below)."""


@app.command("generate")
def generate(
    seed: Annotated[int, typer.Option("--seed", min=0, help="Random seed (an integer >= 0).")],
    out: Annotated[Path, typer.Option("--out", help="YAML file to write.")],
) -> None:
    """Write a random but valid cover-on-housing snap-fit assembly (housing and cover sizes,
    number and placement of hooks, beams, angles, material, which side releases first),
    drawn from the documented ranges in unsnap.experiments.generate. The same seed writes the
    same bytes; every file loads, and its hooks release within the gripper's budget.

    Example: unsnap assembly generate --seed 3 --out cover_3.yaml
    """
    from unsnap.experiments.generate import write_generated

    err = Console(stderr=True)
    try:
        check_output_file(out, field="--out")
        gen = write_generated(seed, out)
    except UnsnapError as e:
        print_error(err, e)
        raise typer.Exit(code=2) from None
    n = len(gen.doc["mates"])
    mat = gen.doc["mates"][0]["material"]
    Console().print(
        f"wrote {out}: {gen.doc['name']}, {n} hooks ({mat}), {gen.release_first} release first, "
        f"straight-pull estimate {gen.release_force:.1f} N "
        f"(budget {gen.budget:.1f} N)"
    )
