"""`unsnap view`: an assembly with its grasp candidates and disassembly directions in the
browser viewer, without a session."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.console import Console

from unsnap.console import print_error

console = Console()


def build_view_content(assembly: Any) -> tuple[tuple[Any, ...], tuple[Any, ...], list[str]]:
    """(candidate sets, directions, notes) for every part of `assembly`: grasps planned clear
    of the other parts and the table, the target part's disassembly directions."""
    from unsnap.affordance.directions import DirectionError, estimate_directions
    from unsnap.affordance.grasp_assembly import plan_assembly_grasps
    from unsnap.viz.sources import candidate_sets, directions_from_report

    notes = []
    grasp_sets = []
    for name in assembly.parts:
        gs, _ = plan_assembly_grasps(assembly, name)
        gs = gs.unique()  # one finger order per grasp: the Hand-E looks the same either way
        grasp_sets.append(gs)
        notes.append(f"{name}: {len(gs)} grasp candidates")
    directions: tuple[Any, ...] = ()
    try:
        report = estimate_directions(assembly)
    except DirectionError as e:
        notes.append(f"no disassembly direction: {e}")
    else:
        T = assembly.part(assembly.target).T_world_part
        directions = directions_from_report(report, T_world_part=T)
        d = report.direction
        notes.append(
            f"{d.part}: {d.classification} pull, peak {d.peak_force:.1f} N "
            f"({len(report.mates)} mates)"
        )
    return candidate_sets(grasp_sets), directions, notes


def view(
    assembly: Annotated[
        Path | None,
        typer.Argument(help="Assembly YAML file (default: the built-in condenser unit)."),
    ] = None,
    port: int = typer.Option(8080, min=1, max=65535, help="TCP port of the viewer."),
    host: str = typer.Option(
        "127.0.0.1", help="Interface to serve on (127.0.0.1: this machine only)."
    ),
    max_candidates: int = typer.Option(40, min=1, max=500, help="Gripper ghosts drawn per part."),
    cell: bool = typer.Option(True, "--cell/--no-cell", help="Draw the simulated arms and table."),
    seconds: float = typer.Option(
        0.0, min=0.0, help="Serve this long (s), then exit; 0 serves until Ctrl-C."
    ),
) -> None:
    """Show an assembly with its grasp candidates and disassembly directions in the browser.

    The cover is drawn see-through so the snap-fit hooks show; ghosts are Hand-E grippers
    at the candidate poses (best in blue); one arrow per horizontal release, two chained per
    diagonal one, labelled with the peak force.

    Example: unsnap view --port 8080   (then open the printed URL)
    """
    from unsnap.assembly.builtin import load_builtin
    from unsnap.assembly.loader import load_assembly
    from unsnap.errors import UnsnapError
    from unsnap.viz.frame import BodyPoses, ViewerFrame
    from unsnap.viz.object import shapes_from_assembly
    from unsnap.viz.sources import hooks_from_assembly
    from unsnap.viz.viewer import Viewer

    try:
        asm = load_builtin() if assembly is None else load_assembly(assembly)
        grasps, directions, notes = build_view_content(asm)
    except UnsnapError as e:
        print_error(console, e)
        raise typer.Exit(2) from None
    model = bodies = None
    if cell:
        from unsnap.robots.sim.sim import SimCell

        sim = SimCell()
        model, bodies = sim.model, BodyPoses.capture(sim.data)
    viewer = Viewer(
        model,
        parts=(),
        part_shapes=shapes_from_assembly(asm),
        hooks=hooks_from_assembly(asm),
        translucent=(asm.target,),
        host=host,
        port=port,
        max_candidates_shown=max_candidates,
    )
    viewer.controls.show(())  # no session: nothing to pause, stop, reset or tune
    try:
        frame = ViewerFrame(
            phase=f"view: {asm.name}", bodies=bodies, grasps=grasps, directions=directions
        )
        viewer.submit(frame)
        viewer.wait_drawn(frame, timeout=10.0)
        for n in notes:
            console.print(f"  {n}")
        console.print(f"[bold]unsnap view[/] {asm.name}: open {viewer.url}")
        end = time.monotonic() + seconds if seconds > 0 else float("inf")
        while time.monotonic() < end:
            viewer.commands.drain()
            time.sleep(min(0.1, max(0.0, end - time.monotonic())))
    except KeyboardInterrupt:
        pass
    finally:
        viewer.close()
