"""`unsnap` command-line entry point. Sub-commands import their modules lazily so that
`unsnap --help` stays fast."""

from __future__ import annotations

import importlib
import math
from pathlib import Path
from typing import Any

import typer
from rich.console import Console
from rich.table import Table

from unsnap.console import print_error

app = typer.Typer(
    name="unsnap",
    help="Affordance-guided, dual-arm teleoperated disassembly of snap-fit parts.",
    no_args_is_help=True,
    add_completion=False,
)
console = Console()

# (module, attribute, command name or None for a sub-app merged at the top level)
_SUBAPPS = (
    ("unsnap.affordance.cli", "app", "affordance"),
    ("unsnap.perception.cli", "app", None),
    ("unsnap.teleop.transport_cli", "link_app", "link"),
    ("unsnap.assembly.cli", "app", "assembly"),
)
_COMMANDS = (
    ("unsnap.affordance.grasp_cli", "grasps", "affordance:grasps"),
    ("unsnap.viz.cli", "view", "view"),
    ("unsnap.teleop.transport_cli", "operator", "operator"),
    ("unsnap.teleop.transport_cli", "controller", "controller"),
    ("unsnap.teleop.export_cli", "export", "export"),
    ("unsnap.experiments.cli", "experiment", "experiment"),
    ("unsnap.teleop.teleop_cli", "teleop", "teleop"),
)
_mounted = False


def _load(module: str, attr: str) -> Any:
    try:
        return getattr(importlib.import_module(module), attr)
    except ModuleNotFoundError as e:
        if e.name and module.startswith(e.name):
            return None
        raise
    except AttributeError:
        return None


def _mount_subapps() -> None:
    global _mounted
    if _mounted:
        return
    _mounted = True
    subs = {}
    for module, attr, name in _SUBAPPS:
        sub = _load(module, attr)
        if sub is None:
            continue
        subs[name] = sub
    for module, attr, name in _COMMANDS:
        fn = _load(module, attr)
        if fn is None:
            continue
        if name.startswith("affordance:") and "affordance" in subs:
            subs["affordance"].command(name.split(":", 1)[1])(fn)
        else:
            app.command(name)(fn)
    for name, sub in subs.items():
        if name is None:
            app.add_typer(sub)
        else:
            app.add_typer(sub, name=name)


@app.command()
def demo(
    headless: bool = typer.Option(False, "--headless", help="Run without the browser viewer."),
    method: str = typer.Option(
        "proposed",
        help="proposed (dual arm, hybrid), comparison (single arm, hybrid), baseline (single "
        "arm, position) or autotune (proposed with the impedance tuner).",
    ),
    seed: int = typer.Option(
        0, min=0, help="Seed of the simulated operator and the sensor noise (0 or more)."
    ),
    timeout: float = typer.Option(
        30.0, min=1.0, max=600.0, help="Give up after this much simulated time, in seconds."
    ),
    record: Path | None = typer.Option(
        None,
        help="Record the run as an episode at this path (.npz + .json; written in 1 s chunks while it runs).",
    ),
    camera_rate: float = typer.Option(
        0.0,
        "--camera-rate",
        min=0.0,
        max=500.0,
        help="With --record: also record the cell's camera (128x96 colour + depth) at this "
        "rate, in Hz (0: off). Rendering costs ~10 ms a frame on the CPU; needs EGL.",
    ),
    port: int = typer.Option(8080, min=1, max=65535, help="Viewer port (loopback)."),
    linger: float = typer.Option(
        5.0,
        min=0.0,
        help="Keep the viewer up this long after the end, in seconds (a Reset in the page "
        "meanwhile starts the session again).",
    ),
    assembly: Path | None = typer.Option(
        None,
        "--assembly",
        help="Assembly YAML to take apart (default: the built-in condenser unit); its target "
        "part is pulled off the part its hooks catch on.",
    ),
) -> None:
    """Simulate one teleoperated disassembly: by default the built-in condenser unit's
    cover, or the target part of any assembly file (--assembly).

    A seeded simulated operator drives the cell through fixation, grasp, pull and release;
    the viewer (unless --headless) shows it live in the browser. An assembly that does not
    fit the cell (no grasp within the stroke, out of reach, too heavy or too tight for the
    mount) is refused before the session starts, naming the part and the reason.

    Example: unsnap demo --headless --seed 3
    Example: unsnap demo --headless --assembly examples/assemblies/junction_box.yaml
    Example: unsnap demo --headless --record runs/demo0 --camera-rate 10
    """
    from unsnap.assembly.builtin import load_assembly_or_builtin
    from unsnap.errors import ConfigError, UnsnapError, check_output_file
    from unsnap.experiments.methods import resolve_methods
    from unsnap.teleop.build import build_session

    try:
        if record is not None:  # before the session: a bad path must not fail 20 s in
            check_output_file(record.with_suffix(".npz"), field="--record")
        elif camera_rate > 0:
            raise ConfigError(
                "--camera-rate records into an episode: give --record too", field="--camera-rate"
            )
        (spec,) = resolve_methods([method])
        asm = load_assembly_or_builtin(assembly)
        session = build_session(
            spec.session_config(timeout=timeout),
            seed=seed,
            assembly=asm,
            record=record if record is not None else False,
            camera_rate=camera_rate,
        )
        cfg = session.config
    except UnsnapError as e:
        print_error(console, e)
        raise typer.Exit(2) from None
    viewer = bridge = None
    if not headless:
        from unsnap.teleop.result import SessionResult
        from unsnap.teleop.session import Session
        from unsnap.viz.session_viewer import SessionViewer
        from unsnap.viz.sources import hooks_from_assembly
        from unsnap.viz.viewer import Viewer

        def again() -> Session:
            # Reset: the same cell, method and seed again (the same run as the command
            # line's, so a slider change can be compared with the run without it).
            return build_session(
                spec.session_config(timeout=timeout), seed=seed, assembly=asm, record=False
            )

        viewer = Viewer(
            session.cell.model, hooks=hooks_from_assembly(asm), translucent=(asm.target,), port=port
        )
        console.print(f"viewer: [bold]{viewer.url}[/]")
        # A recording is one episode: no Reset while one runs.
        bridge = SessionViewer(
            session, viewer, pausable=True, rebuild=again if record is None else None
        )
        bridge.attach()
    console.print(
        f"[bold]unsnap demo[/]: {asm.name}, method {cfg.method}, seed {seed}; "
        f"{len(session.affordances[cfg.fixation_part].quality)} {cfg.fixation_part} and "
        f"{len(session.affordances[cfg.target_part].quality)} {cfg.target_part} grasp "
        "candidates in reach"
    )
    if session.recorder is not None and session.recorder.parts_dir is not None:

        def on_first_chunk(chunk: Path, index: int, t: float) -> None:
            if index == 0:  # the session's first tick: what a kill from now on leaves
                console.print(
                    f"recording: first chunk written to {chunk.parent} at t = {t:.3f} s "
                    "(the session's first tick); then one at least every second"
                )

        session.recorder.on_flush.append(on_first_chunk)
    if bridge is None:
        result = session.run()
    else:  # Reset goes on with a new session: report the last one

        def ended(s: Session, r: SessionResult) -> None:
            again = ", or Reset there to run it again" if bridge.rebuild is not None else ""
            console.print(
                f"session ended: {'SUCCESS' if r.success else 'FAILED'} after {r.duration:.2f} s "
                f"simulated; the viewer stays up {linger:g} s{again}"
            )

        session, result = bridge.run(linger=linger, on_end=ended)
    if record is not None and session.recorder is not None:
        meta = {**session.record_meta(), **result.summary()}
        if bridge is not None:
            meta["impedance_changes"] = [c.as_dict() for c in bridge.impedance_changes]
        path = session.recorder.save(record, meta)
        console.print(f"episode written to {path}")
    t = Table(
        title=f"{cfg.method}: {'SUCCESS' if result.success else 'FAILED'} after {result.duration:.2f} s simulated "
        f"({result.duration / max(result.wall_time, 1e-9):.1f}x real time)"
    )
    t.add_column("t (s)", justify="right")
    t.add_column("phase")
    t.add_column("note")
    for tr in result.phase_log.transitions:
        t.add_row(f"{tr.t:.2f}", tr.dst.value, tr.note)
    console.print(t)
    m = Table(title="measured")
    m.add_column("quantity")
    m.add_column("value", justify="right")
    if result.failure is not None:
        m.add_row("failure", result.failure.value)
    if math.isfinite(result.disassembly_time):
        m.add_row("disassembly time (s)", f"{result.disassembly_time:.2f}")
    for arm, f in result.peak_mount_force.items():
        m.add_row(f"peak mount force, {arm} [N]", f"{f:.1f}")
    if math.isfinite(result.peak_hook_force):
        m.add_row("peak snap-fit force [N]", f"{result.peak_hook_force:.1f}")
    if math.isfinite(result.peak_release_force):
        predicted = session.affordances[cfg.target_part].peak_force
        m.add_row(
            "release force: measured / predicted [N]",
            f"{result.peak_release_force:.1f} / {predicted:.1f}",
        )
    if result.deviation.size:
        m.add_row(
            f"{cfg.fixation_part} pose deviation, max [m + rad]", f"{result.deviation.max():.4f}"
        )
    console.print(m)
    if viewer is not None:  # it lingered in bridge.run, open to a Reset
        viewer.close()
    raise typer.Exit(0 if result.success else 1)


@app.command()
def collect(
    episodes: int = typer.Option(8, min=1, help="Number of demonstrations to record."),
    out: Path = typer.Option(
        ..., "--out", "-o", help="Folder for the episodes (must not exist or be empty)."
    ),
    seed: int = typer.Option(0, min=0, help="First seed; episodes use seed, seed+1, ..."),
    method: str = typer.Option("proposed", help="proposed, comparison, baseline (as demo)."),
    timeout: float = typer.Option(
        30.0, min=0.1, max=600.0, help="Give up a session after this much simulated time [s]."
    ),
    camera_rate: float = typer.Option(
        0.0,
        "--camera-rate",
        min=0.0,
        max=500.0,
        help="Also record the cell's camera at this rate, in Hz (0: off; needs EGL).",
    ),
    perturb: bool = typer.Option(
        False,
        "--perturb",
        help="Draw each episode's physics from its seed (as `unsnap experiment --perturb`).",
    ),
    executor: str = typer.Option(
        "local",
        help="local (worker processes) or ray (needs the extra: `pip install 'unsnap\\[ray]'`).",
    ),
    workers: int = typer.Option(2, min=1, help="local: worker processes (1: in this process)."),
    address: str | None = typer.Option(
        None, help="ray: the cluster to join (default: start a local Ray instance)."
    ),
) -> None:
    """Record many seeded simulated demonstrations into one folder that `unsnap export`
    reads. The same seeds give the same episodes, bit for bit, with either executor.

    Example: unsnap collect --episodes 8 --out runs/demos

    Example: unsnap collect --episodes 100 --perturb --executor ray --out runs/demos
    """
    from unsnap.errors import ConfigError, UnsnapError, check_output_dir
    from unsnap.experiments.collect import EpisodesLostError, episode_specs, import_ray
    from unsnap.experiments.collect import collect as run_collect
    from unsnap.experiments.methods import resolve_methods

    try:
        check_output_dir(out, field="--out")
        if out.exists() and any(out.iterdir()):
            raise ConfigError(f"{str(out)!r} is not empty", field="--out")
        resolve_methods([method])  # a bad name fails now, not in a worker
        if executor == "ray":
            import_ray()
        specs = episode_specs(
            episodes,
            seed=seed,
            method=method,
            timeout=timeout,
            camera_rate=camera_rate,
            perturb=perturb,
        )
    except UnsnapError as e:
        print_error(console, e)
        raise typer.Exit(2) from None
    done = []

    def on_saved(spec: Any, path: Path, ep: Any) -> None:
        ok = bool(ep.meta.get("success", False))
        done.append(ok)
        console.print(
            f"[{len(done)}/{len(specs)}] seed {spec.seed}: {'success' if ok else 'failed'}, "
            f"{ep.n} samples -> {path}"
        )

    def on_retry(spec: Any, attempt: int) -> None:
        console.print(
            f"seed {spec.seed}: its worker process died; recording it again (try {attempt})"
        )

    try:
        run_collect(
            specs,
            out,
            executor=executor,
            workers=workers,
            address=address,
            on_saved=on_saved,
            on_retry=on_retry,
        )
    except EpisodesLostError as e:
        print_error(console, e)
        console.print(f"{len(done)} episodes ({sum(done)} successful) in {out}")
        raise typer.Exit(1) from None
    except UnsnapError as e:
        print_error(console, e)
        raise typer.Exit(2) from None
    console.print(f"{len(done)} episodes ({sum(done)} successful) in {out}")


@app.command()
def cell(
    seed: int = typer.Option(0, min=0, help="Seed of the sensor noise (0 or more)."),
) -> None:
    """Describe the simulated work cell: arms, joint limits, bodies.

    Example: unsnap cell
    """
    import numpy as np

    from unsnap.robots.sim.cell import CellConfig
    from unsnap.robots.sim.sim import SimCell

    c = SimCell(CellConfig(seed=seed))
    t = Table(title="arms")
    for col in ("arm", "base [m]", "limits [deg]", "speeds [deg/s]"):
        t.add_column(col)
    for mount in c.config.arms:
        lim = c.arms[mount.name].limits
        t.add_row(
            mount.name,
            str(mount.base_pos),
            str(np.round(np.degrees(lim.upper)).astype(int)),
            str(np.round(np.degrees(lim.velocity)).astype(int)),
        )
    console.print(t)
    b = Table(title="free bodies")
    b.add_column("body")
    b.add_column("mass [kg]")
    b.add_column("collision boxes")
    for spec in c.config.bodies:
        b.add_row(spec.name, f"{c.model.body(spec.name).mass[0]:.2f}", str(len(spec.geoms)))
    console.print(b)


def main() -> None:
    _mount_subapps()
    app()


if __name__ == "__main__":
    main()
