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

from unsnap.console import print_error
from unsnap.errors import ConfigError, UnsnapError, check_output_file

console = Console()
MESH_SUFFIXES = (".stl", ".obj", ".ply", ".off", ".glb")


def _resolve_part(part: str, assembly: Path | None, table: bool) -> tuple[Any, list[Any], Any, str]:
    """(mesh, obstacles, T_world_part, description) for PART (see `grasps`)."""
    from unsnap.affordance.grasp_assembly import part_and_obstacles
    from unsnap.affordance.grasp_primitives import is_primitive_spec, primitive
    from unsnap.affordance.grasps import table_obstacle

    if assembly is None and is_primitive_spec(part):
        mesh = primitive(part)
        obstacles = [table_obstacle(float(mesh.bounds[0, 2]))] if table else []
        return mesh, obstacles, np.eye(4), f"primitive {part}"
    if assembly is None and Path(part).suffix.lower() in MESH_SUFFIXES:
        from unsnap.assembly.loader import read_mesh_file

        mesh = read_mesh_file(part, field="PART")
        obstacles = [table_obstacle(float(mesh.bounds[0, 2]))] if table else []
        return mesh, obstacles, np.eye(4), f"mesh {part}"
    if assembly is None and Path(part).is_file():
        raise ConfigError(
            f"{part!r} is a file but not a mesh file this reads ({', '.join(MESH_SUFFIXES)})",
            field="PART",
        )
    from unsnap.assembly import load_assembly, load_builtin

    asm = load_builtin() if assembly is None else load_assembly(assembly)
    name = asm.target if part in ("", "target") else part
    mesh, obstacles, T_world_part = part_and_obstacles(
        asm, name, table_height=0.0 if table else None
    )
    return mesh, obstacles, T_world_part, f"part {name!r} of assembly {asm.name!r}"


def _check_shakeable(mesh: Any, what: str) -> None:
    """Refuse an open mesh for --physics: it has no inside to decompose into convex pieces
    (a closed non-convex part is shaken as its convex decomposition)."""
    if not mesh.is_watertight:
        raise ConfigError(
            f"{what} is not a closed surface, so the physics check cannot decompose it into "
            "convex pieces; add --convex-hull to shake its convex hull, or leave out --physics",
            field="--physics",
        )


def why_no_grasps(
    mesh: Any, counts: dict[str, Any], *, config: Any, gripper: Any, table: bool, others: int
) -> str:
    """Why planning on `mesh` gave no grasp, from the stage whose count fell to zero
    (`counts` as in the plan's meta), in words a user can act on."""
    import trimesh

    ext = np.sort(trimesh.bounds.oriented_bounds(mesh)[1])  # (3,) narrowest first [m]
    size = " x ".join(f"{1e3 * e:.3g}" for e in ext[::-1]) + " mm"
    if not mesh.is_watertight:
        open_edges = len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))
        return (
            f"the mesh is not a closed surface ({open_edges} of its edges border one face "
            "only); the planner needs a solid part's closed mesh"
        )
    pad_w, pad_d = 2 * gripper.finger_half[1], gripper.pad_depth
    if not counts.get("facets") or not counts.get("samples"):
        small = (
            f"the part ({size}) is smaller than the finger pads ({1e3 * pad_w:.0f} x "
            f"{1e3 * pad_d:.0f} mm): "
            if ext[-1] < min(pad_w, pad_d)
            else f"the part ({size}) has no face to put a finger pad on: "
        )
        return small + (
            f"no flat face reaches min_facet_area {config.min_facet_area * 1e6:.3g} mm^2 with a "
            f"{config.boundary_margin * 1e3:.3g} mm margin to its edges"
        )
    lo, hi = config.width_limits(gripper.stroke)
    if not counts.get("pairs") and counts.get("antipodal_pairs"):
        found = counts["antipodal_pairs"]
        if counts.get("rejected_unlikely_hold"):
            return (
                f"{found} pairs lie inside the friction cone, but none is predicted to hold "
                f"with probability {config.min_hold_probability:g} (min_hold_probability): "
                "the squeeze would turn the part between the pads; lower it"
            )
        return (
            f"{found} pairs lie inside the friction cone, but at none do both finger pads "
            f"meet the surface within patch_tolerance {config.patch_tolerance * 1e3:.3g} mm "
            f"and over min_patch_radius {config.min_patch_radius * 1e3:.3g} mm: the surface "
            "stands out beside the contacts or ends in a ridge"
        )
    if not counts.get("pairs"):
        if ext[0] > hi:
            return (
                f"the part is too wide for the Hand-E: {1e3 * ext[0]:.1f} mm at its narrowest "
                f"({size}), and the jaws take at most {1e3 * hi:.0f} mm ({1e3 * gripper.stroke:.0f} "
                f"mm stroke less {1e3 * config.opening_clearance:.0f} mm opening clearance)"
            )
        if ext[-1] < lo:
            return f"the part ({size}) is narrower than min_width {1e3 * lo:.3g} mm"
        return (
            "no two faces oppose each other within the friction cone (friction_coefficient "
            f"{config.friction_coefficient:g}) at a width in [{1e3 * lo:.3g}, {1e3 * hi:.3g}] mm"
        )
    if not counts.get("collision_free"):
        blockers = [f"the {others} other parts"] if others else []
        blockers += ["the table (try --no-table)"] if table else []
        blocker = " or ".join(blockers) or "the part itself (the fingers find no room)"
        return f"all {counts.get('poses', 0)} gripper poses collide with {blocker}"
    return "every collision-free pose was dropped in scoring"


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
            help="Lift-and-shake the N best grasps (distinct contact pairs) in MuJoCo with the "
            "session's Hand-E model and grip force, and report how many hold; a non-convex part "
            "is shaken as its convex decomposition (CoACD, cached beside the grasps).",
        ),
    ] = 0,
    convex_hull: Annotated[
        bool,
        typer.Option(
            "--convex-hull",
            help="With --physics: shake the part as its convex hull instead of its convex "
            "decomposition (faster; optimistic for grasps in hollows; the only way for an "
            "open mesh).",
        ),
    ] = False,
) -> None:
    """Plan parallel-jaw (Hand-E) grasp candidates on a part and print a summary.

    The best grasps come on distinct contact pairs (a pair's rotations about the closing
    axis, depth offsets and finger orders count once; the 'pair' column numbers them).

    Example: unsnap affordance grasps front_cover --out cover_grasps.json
    """
    from unsnap.affordance.grasp_cache import default_cache_dir
    from unsnap.affordance.grasp_config import GraspPlannerConfig
    from unsnap.affordance.grasp_diversity import pair_ids
    from unsnap.affordance.grasps import GraspPlanner
    from unsnap.models.hande import HANDE

    try:
        if out is not None:  # before planning and the shake, so a bad path wastes no work
            if out.suffix not in (".json", ".npz"):
                raise ConfigError(f"{str(out)!r} must end in .json or .npz", field="--out")
            check_output_file(out, field="--out")
        cfg = GraspPlannerConfig.from_yaml(config) if config is not None else GraspPlannerConfig()
        mesh, obstacles, T_world_part, what = _resolve_part(part, assembly, table)
        if physics and not convex_hull:
            _check_shakeable(mesh, what)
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
        print_error(console, e)
        raise typer.Exit(2) from None
    except KeyError as e:
        print_error(console, e.args[0] if e.args else e)
        raise typer.Exit(2) from None

    counts = gs.meta.get("counts", {})
    if gs.n_grasps == 0:
        reason = why_no_grasps(
            mesh, counts, config=cfg, gripper=HANDE, table=table, others=len(obstacles) - table
        )
        console.print(f"[red]no grasps[/] on {what}:", reason)
        raise typer.Exit(1)
    timings = gs.meta.get("timings_s", {})
    total = sum(timings.values())
    pair = pair_ids(gs)
    console.print(
        f"[bold]{gs.n_grasps}[/] grasps on {what} ({gs.meta.get('faces', len(mesh.faces))} faces, "
        f"{len(obstacles)} obstacles): [bold]{int(np.unique(pair).size)}[/] distinct contact "
        f"pairs, cache: {gs.meta.get('cache', '-')}"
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
        for col in ("#", "pair", "quality", "width [mm]", "TCP [m]", "approach", "squeeze axis"):
            t.add_column(col)
        u = np.flatnonzero(gs.finger_order == 0)[:top]
        for rank, i in enumerate(u):
            tcp = T_world[i, :3, 3] + HANDE.tcp_offset * T_world[i, :3, 2]
            t.add_row(
                str(rank + 1),
                str(pair[i] + 1),
                f"{gs.quality[i]:.3f}",
                f"{gs.width[i] * 1e3:.1f}",
                " ".join(f"{v:+.3f}" for v in tcp),
                " ".join(f"{v:+.2f}" for v in T_world[i, :3, 2]),
                " ".join(f"{v:+.2f}" for v in T_world[i, :3, 0]),
            )
        console.print(t)
    if out is not None:  # before the shake, which takes minutes: nothing is lost if it is cut
        path = gs.save(out)
        console.print(f"  wrote {len(gs)} candidates (both finger orders) to {path}")
    if physics and len(gs):
        from unsnap.robots.sim.grasp_physics import hold_fraction

        kw: dict[str, Any] = {}
        if not no_cache:  # the decomposition is cached beside the grasps
            kw["cache_dir"] = cache_dir or default_cache_dir()
        try:
            frac, trials = hold_fraction(mesh, gs, top=physics, allow_convex_hull=convex_hull, **kw)
        except UnsnapError as e:
            print_error(console, e)
            raise typer.Exit(2) from None
        from unsnap.affordance.grasp_decomposition import convex_pieces, volume_excess

        pieces = [mesh.convex_hull] if convex_hull else convex_pieces(mesh, **kw)  # memoised
        excess = volume_excess(mesh, pieces)
        worst = max((tr.slip_position for tr in trials), default=math.nan)
        shape = "convex hull" if convex_hull else "convex decomposition"
        console.print(
            f"  physics: {sum(tr.held for tr in trials)}/{len(trials)} held "
            f"({frac:.0%}), worst slip {worst * 1e3:.1f} mm (shaken as its {shape}: "
            f"{len(pieces)} convex pieces, {excess:+.1%} volume)"
        )
        if out is not None:
            gs.meta["physics"] = {
                "shape": shape,
                "pieces": len(pieces),
                "volume_excess": excess,
                "held_fraction": frac,
                "trials": [
                    {
                        "rank": i + 1,
                        "held": tr.held,
                        "slip_position_m": tr.slip_position,
                        "slip_angle_rad": tr.slip_angle,
                        "finger_drift_m": tr.finger_drift,
                        "reason": tr.reason,
                    }
                    for i, tr in enumerate(trials)
                ],
            }
            gs.save(out)
            console.print(f"  wrote the physics results into {out}")
