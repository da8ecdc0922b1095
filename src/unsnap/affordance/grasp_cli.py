"""`unsnap affordance grasps`: plan grasp candidates for one part, print a summary and
write them as JSON or npz. A plain typer command function; the affordance CLI app
registers it."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

from unsnap.errors import UnsnapError

console = Console()


def _resolve_part(part: str, assembly: Path | None, table: bool) -> tuple[Any, list[Any], Any, str]:
    """(mesh, obstacles, T_world_part, description) for PART (see `grasps`)."""
    from unsnap.affordance.grasp_assembly import part_and_obstacles
    from unsnap.affordance.grasp_primitives import is_primitive_spec, primitive
    from unsnap.affordance.grasps import table_obstacle

    if assembly is None and is_primitive_spec(part):
        mesh = primitive(part)
        obstacles = [table_obstacle(float(mesh.bounds[0, 2]))] if table else []
        return mesh, obstacles, np.eye(4), f"primitive {part}"
    if assembly is None and Path(part).suffix.lower() in {".stl", ".obj", ".ply", ".off", ".glb"}:
        import trimesh

        p = Path(part)
        if not p.is_file():
            raise typer.BadParameter(f"no such mesh file: {p}", param_hint="PART")
        loaded = trimesh.load(p, force="mesh")
        if not isinstance(loaded, trimesh.Trimesh):
            raise typer.BadParameter(f"{p} holds no triangle mesh", param_hint="PART")
        mesh = loaded
        obstacles = [table_obstacle(float(mesh.bounds[0, 2]))] if table else []
        return mesh, obstacles, np.eye(4), f"mesh {p}"
    from unsnap.assembly import load_assembly, load_builtin

    asm = load_builtin() if assembly is None else load_assembly(assembly)
    name = asm.target if part in ("", "target") else part
    mesh, obstacles, T_world_part = part_and_obstacles(
        asm, name, table_height=0.0 if table else None
    )
    return mesh, obstacles, T_world_part, f"part {name!r} of assembly {asm.name!r}"


def grasps(
    part: Annotated[
        str,
        typer.Argument(
            help="A part of the assembly (default: the built-in condenser unit; 'target' = "
            "the part to take off), a mesh file (.stl/.obj/.ply), or a primitive: "
            "box:X,Y,Z | cylinder:R,H | sphere:R | plate:X,Y,T (sizes in metres)."
        ),
    ],
    assembly: Annotated[
        Path | None, typer.Option("--assembly", "-a", help="Assembly YAML file.")
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("--out", "-o", help="Write the candidates to this .json or .npz file."),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option("--config", "-c", help="Planner settings YAML (a 'grasps:' mapping)."),
    ] = None,
    top: Annotated[int, typer.Option(min=0, max=1000, help="Rows in the printed table.")] = 10,
    table: Annotated[
        bool,
        typer.Option(
            "--table/--no-table", help="Treat the table (z = 0 under the part) as an obstacle."
        ),
    ] = True,
    cache_dir: Annotated[
        Path | None,
        typer.Option(
            help="Cache directory (default $UNSNAP_CACHE_DIR/grasps or ~/.cache/unsnap/grasps)."
        ),
    ] = None,
    no_cache: Annotated[
        bool, typer.Option("--no-cache", help="Plan afresh; do not read or write the cache.")
    ] = False,
    physics: Annotated[
        int,
        typer.Option(
            min=0,
            max=200,
            help="Lift-and-shake the N best grasps in MuJoCo and report how many hold.",
        ),
    ] = 0,
) -> None:
    """Plan parallel-jaw (Hand-E) grasp candidates on a part and print a summary.

    Example: unsnap affordance grasps front_cover --out cover_grasps.json
    """
    from unsnap.affordance.grasp_cache import default_cache_dir
    from unsnap.affordance.grasp_config import GraspPlannerConfig
    from unsnap.affordance.grasps import GraspPlanner
    from unsnap.robots.hande_geometry import HANDE

    try:
        cfg = GraspPlannerConfig.from_yaml(config) if config is not None else GraspPlannerConfig()
        if out is not None and out.suffix not in (".json", ".npz"):
            raise typer.BadParameter(
                "the output file must end in .json or .npz", param_hint="--out"
            )
        mesh, obstacles, T_world_part, what = _resolve_part(part, assembly, table)
        planner = GraspPlanner(
            cfg, cache_dir=None if no_cache else (cache_dir or default_cache_dir())
        )
        gs = planner.plan(
            mesh,
            obstacles=obstacles,
            R_world_part=T_world_part[:3, :3],
            part_name=part,
            use_cache=not no_cache,
        )
    except UnsnapError as e:
        console.print(f"[red]error:[/] {e}")
        raise typer.Exit(2) from None
    except KeyError as e:
        console.print(f"[red]error:[/] {e.args[0] if e.args else e}")
        raise typer.Exit(2) from None

    counts = gs.meta.get("counts", {})
    timings = gs.meta.get("timings_s", {})
    total = sum(timings.values())
    console.print(
        f"[bold]{gs.n_grasps}[/] grasps on {what} ({gs.meta.get('faces', len(mesh.faces))} faces, "
        f"{len(obstacles)} obstacles), cache: {gs.meta.get('cache', '-')}"
    )
    if counts:
        console.print(
            f"  facets {counts['facets']}, samples {counts['samples']} at "
            f"{counts['spacing_m'] * 1e3:.1f} mm, antipodal pairs {counts['pairs']}, poses "
            f"{counts['poses']}, collision-free {counts['collision_free']}"
        )
    if timings:
        split = ", ".join(f"{k} {v * 1e3:.0f}" for k, v in timings.items())
        console.print(f"  planning {total * 1e3:.0f} ms ({split} ms)")
    if top and len(gs):
        T_world = gs.poses_in(T_world_part)
        t = Table(title=f"best {min(top, gs.n_grasps)} (world frame)")
        for col in ("#", "quality", "width [mm]", "TCP [m]", "approach", "squeeze axis"):
            t.add_column(col)
        u = np.flatnonzero(gs.finger_order == 0)[:top]
        for rank, i in enumerate(u):
            tcp = T_world[i, :3, 3] + HANDE.tcp_offset * T_world[i, :3, 2]
            t.add_row(
                str(rank + 1),
                f"{gs.quality[i]:.3f}",
                f"{gs.width[i] * 1e3:.1f}",
                " ".join(f"{v:+.3f}" for v in tcp),
                " ".join(f"{v:+.2f}" for v in T_world[i, :3, 2]),
                " ".join(f"{v:+.2f}" for v in T_world[i, :3, 0]),
            )
        console.print(t)
    if physics and len(gs):
        from unsnap.affordance.grasp_physics import hold_fraction

        frac, trials = hold_fraction(mesh, gs, top=physics)
        worst = max((tr.slip_position for tr in trials), default=math.nan)
        console.print(
            f"  physics: {sum(tr.held for tr in trials)}/{len(trials)} held "
            f"({frac:.0%}), worst slip {worst * 1e3:.1f} mm"
        )
    if out is not None:
        path = gs.save(out)
        console.print(f"  wrote {len(gs)} candidates (both finger orders) to {path}")
