"""`unsnap` command-line entry point. Sub-commands import their modules lazily so that
`unsnap --help` stays fast."""

from __future__ import annotations

import importlib
import time

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    name="unsnap",
    help="Affordance-guided, dual-arm teleoperated disassembly of snap-fit parts.",
    no_args_is_help=True,
    add_completion=False,
)
console = Console()

# Sub-apps owned by other modules, mounted when their module is present.
_SUBAPPS = {
    "affordance": ("unsnap.affordance.cli", "Grasp candidates and disassembly directions."),
}
_COMMANDS: dict[str, str] = {}


def _mount_subapps() -> None:
    for name, (module, help_text) in _SUBAPPS.items():
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError as e:
            if e.name != module:
                raise
            continue
        app.add_typer(mod.app, name=name, help=help_text)


@app.command()
def demo(
    headless: bool = typer.Option(True, help="Run without the browser viewer."),
    seconds: float = typer.Option(3.0, min=0.5, max=120.0, help="Simulated time [s]."),
    seed: int = typer.Option(0, help="Seed of the simulation's sensor noise."),
) -> None:
    """Run the simulated work cell and report what happened.

    Example: unsnap demo --headless --seconds 3
    """
    import numpy as np

    from unsnap.robots.sim.cell import CellConfig
    from unsnap.robots.sim.sim import SimCell

    cell = SimCell(CellConfig(seed=seed))
    console.print(
        f"[bold]unsnap[/] simulated cell: {cell.model.nbody - 1} bodies, {cell.model.nv} DoF, "
        f"timestep {cell.timestep * 1000:g} ms, arms {', '.join(cell.arms)}"
    )
    # A short scripted motion: both arms swing toward the appliance, grippers close.
    targets = {}
    for name, arm in cell.arms.items():
        q = arm.read_state().q
        targets[name] = q + np.radians([10.0, 15.0, 0.0, 10.0, 0.0, -10.0, 30.0])
        arm.send_joint_command(targets[name])
    n = round(seconds / cell.timestep)
    t0 = time.perf_counter()
    cell.step(n // 2)
    for g in cell.grippers.values():
        g.close(speed=0.1, force=40.0)
    cell.step(n - n // 2)
    wall = time.perf_counter() - t0

    table = Table(title=f"after {cell.t:.2f} s simulated ({cell.t / wall:.1f}x real time)")
    for col in ("arm", "joint error [deg]", "TCP position [m]", "mount force [N]", "gripper [mm]"):
        table.add_column(col)
    for name, arm in cell.arms.items():
        s = arm.read_state()
        tcp = cell.T_world_site(arm.tcp_site)[:3, 3]
        gs = cell.grippers[name].read_state()
        table.add_row(
            name,
            f"{np.degrees(np.abs(s.q - targets[name])).max():.3f}",
            np.array2string(tcp, precision=3),
            f"{np.linalg.norm(s.wrench_mount[:3]):.1f}",
            f"{gs.width * 1000:.1f}",
        )
    console.print(table)
    for body in ("housing", "cover"):
        try:
            p, q = cell.body_pose(body)
        except KeyError:
            continue
        console.print(
            f"{body}: position {np.array2string(p, precision=4)} m, quat {np.array2string(q, precision=4)}"
        )


@app.command()
def cell(
    seed: int = typer.Option(0, help="Seed of the sensor noise."),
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
    for spec in c.config.bodies:
        b.add_row(spec.name, f"{c.model.body(spec.name).mass[0]:.2f}")
    console.print(b)


def main() -> None:
    _mount_subapps()
    app()


if __name__ == "__main__":
    main()
