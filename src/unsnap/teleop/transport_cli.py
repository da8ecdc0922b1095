"""`unsnap operator` and `unsnap controller`: the two sides of a teleoperation session on two
processes or machines, linked by zenoh; `unsnap link make-credentials DIR`: the credentials
that let only the configured operator drive. The command functions are registered on the
main `unsnap` app; `python -m unsnap.teleop.transport_cli operator|controller|link` runs
them alone.

Exit codes: 0 the session succeeded (controller) / ended (operator); 1 the session failed;
2 bad arguments; 3 the link could not be made or was lost.
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.console import Console
from rich.table import Table

from unsnap.assembly.cli import AssemblyFile
from unsnap.console import print_error
from unsnap.errors import ConfigError, UnsnapError, check_output_file

if TYPE_CHECKING:
    from unsnap.teleop.transport.config import LinkConfig

EXIT_FAILED, EXIT_USAGE, EXIT_LINK = 1, 2, 3

# The link options both sides take, declared once.
_Listen = Annotated[
    list[str] | None,
    typer.Option(
        "--listen",
        "-l",
        help="Endpoint to accept the other side on, PROTO/HOST:PORT (repeat for several).",
    ),
]
_Connect = Annotated[
    list[str] | None,
    typer.Option(
        "--connect",
        "-c",
        help="Endpoint of the other side to connect to, PROTO/HOST:PORT (repeat).",
    ),
]
_Namespace = Annotated[str, typer.Option(help="Key prefix of the topics; the same on both sides.")]
_ConnectTimeout = Annotated[
    float, typer.Option(min=0.05, max=600.0, help="Seconds to keep trying --connect.")
]
_Credentials = Annotated[
    Path | None,
    typer.Option(
        "--credentials",
        help="This station's credentials file (from `unsnap link make-credentials DIR`).",
    ),
]


def _link(
    listen: list[str] | None,
    connect: list[str] | None,
    namespace: str,
    timeout: float,
    credentials: Path | None = None,
) -> LinkConfig:
    from unsnap.teleop.transport.config import LinkConfig
    from unsnap.teleop.transport.credentials import LinkAuth

    return LinkConfig(
        listen=tuple(listen or ()),
        connect=tuple(connect or ()),
        namespace=namespace,
        connect_timeout=timeout,
        auth=None if credentials is None else LinkAuth.load(credentials),
    )


def _check_authenticated(link: LinkConfig, insecure: bool) -> None:
    """Refuse an open controller that other machines can reach, unless told --insecure."""
    if link.auth is not None or insecure or link.loopback_only:
        return
    raise ConfigError(
        f"the controller would apply hand commands from anyone who reaches "
        f"{', '.join((*link.listen, *link.connect))}: give --credentials FILE (make them "
        "with `unsnap link make-credentials DIR`), or --insecure to run without "
        "authentication, or use a loopback endpoint (tcp/127.0.0.1:PORT)",
        field="--credentials",
    )


def _fail(console: Console, e: Exception, code: int) -> typer.Exit:
    print_error(console, e)
    return typer.Exit(code=code)


def operator(
    connect: _Connect = None,
    listen: _Listen = None,
    namespace: _Namespace = "unsnap/cell0",
    source: Annotated[
        str, typer.Option(help="Where the hand comes from: sim (the simulated operator).")
    ] = "sim",
    seed: Annotated[int, typer.Option(help="Seed of the simulated operator.")] = 0,
    connect_timeout: _ConnectTimeout = 5.0,
    first_view_timeout: Annotated[
        float, typer.Option(min=0.0, max=3600.0, help="Seconds to wait for the first view.")
    ] = 30.0,
    lost_timeout: Annotated[
        float,
        typer.Option(min=0.01, max=3600.0, help="Give up after this long without a view (s)."),
    ] = 5.0,
    credentials: _Credentials = None,
    viewer: Annotated[
        bool,
        typer.Option(
            "--viewer",
            help="Serve the browser viewer of the controller's session on --port, drawn "
            "from the Ticks it sends (<= 30 Hz, about 105 kB/s).",
        ),
    ] = False,
    port: Annotated[int, typer.Option(min=1, max=65535, help="Viewer port (loopback).")] = 8080,
    linger: Annotated[
        float,
        typer.Option(min=0.0, max=3600.0, help="Keep the viewer up this long after the end (s)."),
    ] = 5.0,
    assembly: AssemblyFile = None,
    cell: Annotated[
        Path | None,
        typer.Option(
            help="With --viewer: the controller's hardware cell file (where its arms stand); "
            "default: the simulated cell's arms."
        ),
    ] = None,
    wait_viewer: Annotated[
        float,
        typer.Option(
            min=0.0,
            max=3600.0,
            help="With --viewer: wait up to this long (s) for a browser to open the page "
            "before answering the controller (the operator then starts with the scene in view).",
        ),
    ] = 0.0,
) -> None:
    """Run the operator station: receive the controller's views, turn the operator's hand
    into hand commands (target pose of the active gripper, grip) and send them back, until
    the session ends. With --viewer the station also serves the browser viewer: the
    controller's arms, parts, grasp candidates and release arrows, from the Tick records
    the controller publishes (give the controller's --assembly here too); its E-STOP stops the
    controller's session (every arm holds), its Pause / Resume hold the controller's session
    (session time stops, the arms keep being commanded where they are) and its impedance
    sliders set the pulling arm's admittance within the tested range (where the controller's
    method lets the operator tune it; the changes are in the controller's report).

    With no endpoint given it connects to tcp/127.0.0.1:7447 (a controller on this machine).

    Example: unsnap operator --connect tcp/192.168.1.20:7447 --credentials cell/operator.json

    Example: unsnap operator --viewer --port 8080
    """
    from unsnap.teleop.transport.bus import ZenohBus
    from unsnap.teleop.transport.station import OperatorStation

    err = Console(stderr=True)
    if not connect and not listen:
        connect = ["tcp/127.0.0.1:7447"]
    try:
        link = _link(listen, connect, namespace, connect_timeout, credentials)
        src = _operator_source(source, seed)
        asm = mounts = None
        if viewer:
            from unsnap.assembly.builtin import load_assembly_or_builtin

            asm = load_assembly_or_builtin(assembly)
            mounts = _station_mounts(cell)
    except ConfigError as e:
        raise _fail(err, e, EXIT_USAGE) from None
    try:
        bus = ZenohBus(link)
    except UnsnapError as e:
        raise _fail(err, e, EXIT_LINK) from None
    err.print(f"operator station ({source}, seed {seed}) {link.describe()}")
    remote = None
    if asm is not None:
        from unsnap.viz.remote_viewer import RemoteViewer

        remote = RemoteViewer(
            bus,
            link.namespace,
            assembly=asm,
            port=port,
            on_ready=lambda url: err.print(f"viewer: {url}"),
            mounts=mounts,
            estop=True,
            controls=True,
        ).start()
        if wait_viewer > 0:
            err.print(f"waiting up to {wait_viewer:g} s for a browser on the viewer")
            end = time.monotonic() + wait_viewer
            while remote.viewer.clients() == 0 and time.monotonic() < end:
                time.sleep(0.05)
            seen = remote.viewer.clients() > 0
            err.print("a browser opened the viewer" if seen else "no browser came; going on")
    try:
        station = OperatorStation(bus, src, namespace=link.namespace)
        rep = station.run(first_view_timeout=first_view_timeout, lost_timeout=lost_timeout)
        if remote is not None:
            if remote.error is not None:
                err.print(f"viewer stopped: {remote.error}")
            elif linger > 0:
                err.print(f"the viewer stays up {linger:g} s")
                time.sleep(linger)
    except UnsnapError as e:
        raise _fail(err, e, EXIT_LINK) from None
    except KeyboardInterrupt:
        rep = None
    finally:
        if remote is not None:
            remote.close()
        bus.close()
    if rep is None:
        err.print("stopped")
        return
    Console().print(
        f"operator station ended: {rep.ended} (last phase {rep.last_phase!r}); "
        f"{rep.views} views in, {rep.commands} commands out, {rep.rejected} rejected, "
        f"{rep.duration_s:.1f} s"
    )
    if rep.ended == "controller lost":
        raise typer.Exit(code=EXIT_LINK)


def _station_mounts(cell: Path | None) -> Any:
    """Where the controller's arms stand: the cell file's, or the simulated cell's."""
    if cell is None:
        from unsnap.robots.sim.cell import CellConfig

        return CellConfig().arms
    from unsnap.robots.cell_config import load_cell_file, sim_mounts

    return sim_mounts(load_cell_file(cell))


def _operator_source(source: str, seed: int) -> Any:
    if source == "sim":
        from unsnap.teleop.operator import SimulatedOperator

        return SimulatedOperator(seed=seed)
    raise ConfigError(f"unknown operator source {source!r}; available: sim", field="source")


def controller(
    listen: _Listen = None,
    connect: _Connect = None,
    namespace: _Namespace = "unsnap/cell0",
    seed: Annotated[int, typer.Option(help="Seed of the simulation's sensor noise.")] = 0,
    timeout: Annotated[
        float, typer.Option(min=0.1, max=3600.0, help="Session time limit (s).")
    ] = 40.0,
    wait_operator: Annotated[
        float,
        typer.Option(min=0.0, max=3600.0, help="Seconds to wait for the operator before starting."),
    ] = 30.0,
    lost_timeout: Annotated[
        float,
        typer.Option(
            min=0.1,
            max=3600.0,
            help="End the session as operator_lost (robot holding) after the operator is gone "
            "this long (s of session time: a loaded machine runs the simulation slower than "
            "real time).",
        ),
    ] = 10.0,
    max_age: Annotated[
        float,
        typer.Option(min=0.001, max=10.0, help="Hold when no command came for this long (s)."),
    ] = 0.25,
    max_lag: Annotated[
        float,
        typer.Option(
            min=0.001, max=10.0, help="Hold when commands answer views older than this (s)."
        ),
    ] = 0.3,
    view_rate: Annotated[
        float, typer.Option(min=1.0, max=1000.0, help="Views sent per second of session time.")
    ] = 60.0,
    state_rate: Annotated[
        float, typer.Option(min=0.1, max=1000.0, help="Robot-state messages per second.")
    ] = 20.0,
    connect_timeout: _ConnectTimeout = 5.0,
    record: Annotated[
        Path | None, typer.Option(help="Save the episode here (.npz + .json).")
    ] = None,
    json_out: Annotated[
        Path | None, typer.Option("--json", help="Write the result and link report as JSON.")
    ] = None,
    credentials: _Credentials = None,
    insecure: Annotated[
        bool,
        typer.Option(
            "--insecure",
            help="Run without --credentials on an endpoint other machines can reach: anyone "
            "there can move the arms.",
        ),
    ] = False,
    assembly: AssemblyFile = None,
    pace: Annotated[
        float,
        typer.Option(
            min=0.01,
            max=1.0,
            help="Session seconds per second of wall time: 1 real time, below 1 slow motion "
            "(a viewer on a slow machine keeps up).",
        ),
    ] = 1.0,
    tick_rate: Annotated[
        float,
        typer.Option(
            min=0.1,
            max=30.0,
            help="Tick records sent per second of session time to a viewer on the operator "
            "station (`unsnap operator --viewer`).",
        ),
    ] = 30.0,
    robot: Annotated[
        str,
        typer.Option(
            help="Arm backend: sim (the simulated cell) or iiwa (KUKA iiwa over FRI; needs "
            "--cell and the pyFRI bindings, as `unsnap teleop`)."
        ),
    ] = "sim",
    gripper: Annotated[
        str,
        typer.Option(help="Gripper backend: sim, or hande (Robotiq Hand-E over Modbus)."),
    ] = "sim",
    cell: Annotated[
        Path | None,
        typer.Option(
            help="The hardware cell file (each arm's base pose, FRI and Modbus settings), "
            "for --robot iiwa --gripper hande."
        ),
    ] = None,
) -> None:
    """Run the robot side: the simulated cell (or, with --robot iiwa --gripper hande --cell
    FILE, the real arms and grippers of a cell file, as `unsnap teleop` drives them) and the
    session, driven by the hand commands of a remote `unsnap operator`. The robot holds
    whenever the hand stream is stale or lost and follows again when it returns; each loss,
    resume and phase is printed when it happens, and a stream gone for --lost-timeout ends
    the session as operator_lost. On hardware nothing tracks the parts (their poses are
    nominal: --record writes no ground truth) and there is no robot-state topic (the Tick
    feed carries the joints). The station page's E-STOP, Pause/Resume (session time stops,
    every arm keeps being commanded where it holds) and impedance sliders act on the session;
    the impedance changes are in the report and the episode.

    With no endpoint given it listens on tcp/0.0.0.0:7447. Only a station that presents the
    operator's credentials may command (--credentials); without them the controller starts
    on a loopback endpoint only, or when told --insecure.

    Example: unsnap controller --credentials cell/controller.json --record runs/ep0 --json runs/ep0.report.json

    Example (hardware): unsnap controller --robot iiwa --gripper hande --cell cell.yaml
    --credentials cell/controller.json
    """
    from unsnap.assembly.builtin import load_assembly_or_builtin
    from unsnap.teleop.transport.bus import ZenohBus
    from unsnap.teleop.transport.config import FreshnessConfig
    from unsnap.teleop.transport.control import ControlListener
    from unsnap.teleop.transport.errors import PeerUnreachableError
    from unsnap.teleop.transport.estop import EStopListener
    from unsnap.teleop.transport.remote_operator import RemoteOperator
    from unsnap.teleop.transport.tick_feed import TickFeed

    err = Console(stderr=True)
    if not connect and not listen:
        listen = ["tcp/0.0.0.0:7447"]
    try:
        link = _link(listen, connect, namespace, connect_timeout, credentials)
        fresh = FreshnessConfig(max_age=max_age, max_lag=max_lag)
        # before the session: a bad destination must not fail after the whole run
        if record is not None:
            check_output_file(record.with_suffix(".npz"), field="--record")
        if json_out is not None:
            check_output_file(json_out, field="--json")
        _check_authenticated(link, insecure)
        asm = load_assembly_or_builtin(assembly)
        hw = _controller_hardware(robot, gripper, cell)
    except UnsnapError as e:  # a bad option, cell file or a missing pyFRI: nothing connected
        raise _fail(err, e, EXIT_USAGE) from None
    try:
        bus = ZenohBus(link)
    except UnsnapError as e:
        raise _fail(err, e, EXIT_LINK) from None
    try:
        remote = RemoteOperator(
            bus,
            namespace=link.namespace,
            freshness=fresh,
            view_rate=view_rate,
            # on hardware the wait comes before the session's clock starts (below)
            wait_first=wait_operator if hw is None else None,
            pace=pace,
        )
        if hw is None:
            session = _build_session(
                remote, seed=seed, timeout=timeout, record=record is not None, assembly=asm
            )
            remote.feed.state_period = 1.0 / state_rate
            remote.feed.attach(session.cell)
        else:
            from unsnap.teleop.hardware import build_hardware_session, hardware_recorder
            from unsnap.teleop.session_config import SessionConfig

            cfg = SessionConfig(timeout=timeout)
            recorder = None if record is None else hardware_recorder(cfg, seed=seed, assembly=asm)
            # connects every device or none and waits for the FRI sessions to command
            session = build_hardware_session(
                hw, cfg, remote, seed=seed, assembly=asm, recorder=recorder
            )
            # The hardware's session time is the wall clock's: it starts with the operator
            # (the simulator's stands still while the first tick waits).
            err.print(f"controller (seed {seed}) {link.describe()}; waiting for the operator")
            session.start_clock()  # the view sent meanwhile says t = 0
            remote.await_operator(session.view(), wait_operator)
            session.start_clock()
        c = session.config
        tunable = c.hybrid and not c.autotune  # the impedance tuner sets the gains itself
        control = ControlListener(bus, link.namespace, session, tunable=tunable)
        ticks = session.subscribe(
            TickFeed(
                bus,
                link.namespace,
                mounts=session.backend.mounts,
                force_limit=c.monitors.mount_force_limit,
                torque_limit=c.monitors.mount_torque_limit,
                rate=tick_rate,
                controls=control.controls,
                tuned_arm=c.disassembly_arm if tunable else None,
            )
        )
        session.subscribe(_LinkWatch(session, remote, lost_timeout, err))
        session.subscribe(EStopListener(bus, link.namespace, session))
        session.subscribe(control)
        if hw is None:
            err.print(f"controller (seed {seed}) {link.describe()}; waiting for the operator")
        result = session.run()
        _announce_end(remote, session, ticks)
    except KeyboardInterrupt:
        bus.close()
        err.print("stopped")
        raise typer.Exit(code=EXIT_FAILED) from None
    except PeerUnreachableError as e:
        bus.close()
        raise _fail(err, e, EXIT_LINK) from None
    except UnsnapError as e:
        bus.close()
        raise _fail(err, e, EXIT_USAGE) from None
    finally:
        if hw is not None:
            hw.disconnect()
    bus.close()
    link_report = {**remote.report(), "tick_feed": ticks.report()}
    report: dict[str, Any] = {
        **result.summary(),
        "notes": result.notes,
        "link": link_report,
        "impedance_changes": [ch.as_dict() for ch in control.changes],
    }
    if record is not None and session.recorder is not None:
        meta = {**session.record_meta(), **report}
        report["episode"] = str(session.recorder.save(record, meta))
    if json_out is not None:
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(report, indent=2, default=str))
    _print_report(report)
    if not result.success:
        raise typer.Exit(code=EXIT_FAILED)


def _controller_hardware(robot: str, gripper: str, cell: Path | None) -> Any:
    """The devices of `--cell` for `--robot iiwa --gripper hande` (built, not connected), or
    None for the simulated cell; UnsnapError names the option that is wrong."""
    if (robot, gripper) == ("sim", "sim"):
        if cell is not None:
            raise ConfigError(
                "--cell is read with --robot iiwa --gripper hande only; the simulated cell "
                "stands at its built-in base poses",
                field="--cell",
            )
        return None
    from unsnap.teleop.teleop_cli import hardware_cell

    return hardware_cell(robot, gripper, cell)


def _build_session(
    remote: Any, *, seed: int, timeout: float, record: bool, assembly: Any = None
) -> Any:
    from dataclasses import replace

    from unsnap.teleop.build import build_session

    session = build_session(seed=seed, operator=remote, record=record, assembly=assembly)
    session.config = replace(session.config, timeout=timeout)
    return session


def _event_text(kind: str, reason: str) -> str:
    """'lost: hand commands answer views that are too old', or the reason alone when it
    already says the kind ('hand-command stream lost', not 'lost hand-command stream lost')."""
    if not reason:
        return kind
    return reason if kind in reason.split() else f"{kind}: {reason}"


class _LinkWatch:
    """A session's Tick subscriber: print the link's losses and recoveries, and each phase
    the session enters, when they happen (one line each, with the session time) and copy
    the link's into the session's notes; end the session as OPERATOR_LOST (every arm holds)
    once the operator is gone `lost_timeout` (s of session time)."""

    def __init__(
        self, session: Any, remote: Any, lost_timeout: float, console: Console | None = None
    ):
        self.session = session
        self.remote = remote
        self.lost_timeout = lost_timeout
        self.console = console
        self._seen = 0
        self._lost_at: float | None = None

    def _say(self, session: Any, line: str, *, note: bool = True) -> None:
        if note:
            session.notes.append(line)
        if self.console is not None:
            self.console.print(line, markup=False, highlight=False)

    def __call__(self, tick: Any) -> None:
        session = self.session
        for tr in tick.transitions:
            # (printed only: the transitions are in the report already)
            note = f" ({tr.note})" if tr.note else ""
            self._say(session, f"t={tr.t:.3f} s: phase {tr.dst.value}{note}", note=False)
        events = self.remote.events
        for e in events[self._seen :]:
            what = f"operator link {e.kind}" + (f": {e.reason}" if e.reason else "")
            self._say(session, f"t={e.t:.3f} s, phase {tick.phase.value}: {what}")
            self._lost_at = e.t if e.kind == "lost" else None
        self._seen = len(events)
        if self._lost_at is not None and tick.t - self._lost_at > self.lost_timeout:
            from unsnap.teleop.phases import Failure

            why = (
                f"operator gone for {self.lost_timeout:g} s (since t={self._lost_at:.3f} s); "
                "session stopped with the robot holding"
            )
            self._say(session, f"t={tick.t:.3f} s: {why}")
            session.abort(Failure.OPERATOR_LOST, why)
            self._lost_at = None


def _announce_end(remote: Any, session: Any, ticks: Any = None) -> None:
    """Send the final (terminal) view a few times so that the operator station stops, and
    the final Tick once more (a viewer that missed it shows the end)."""
    view = session.view()
    for _ in range(3):
        remote.feed.publish_view(view, force=True)
        time.sleep(0.02)
    if ticks is not None and session.last_tick is not None:
        ticks.publish(session.last_tick)


def _print_report(report: dict[str, Any]) -> None:
    console = Console()
    t = Table(title=f"session {'succeeded' if report['success'] else 'failed'}")
    t.add_column("what")
    t.add_column("value")
    t.add_row("failure", str(report.get("failure_reason") or "-"))
    t.add_row("duration (s)", f"{report['duration_s']:.2f}")
    for tr in report["transitions"]:
        t.add_row(f"  t={tr['t']:.2f} s", f"{tr['from']} -> {tr['to']} {tr['note']}")
    link = report["link"]
    rt = link["round_trip"]
    if rt.get("n"):
        t.add_row(
            "view->command round trip [ms]",
            f"median {rt['median_ms']:.2f}, p95 {rt['p95_ms']:.2f}, max {rt['max_ms']:.2f} (n={rt['n']})",
        )
    t.add_row(
        "views sent / commands received", f"{link['views_sent']} / {link['commands_received']}"
    )
    t.add_row("held for a stale link [s]", f"{link['held_for_stale_s']:.2f}")
    tf = link.get("tick_feed")
    if tf and tf["messages"]:
        t.add_row(
            "tick feed to the viewer",
            f"{tf['messages']} messages, {tf['bytes_per_message'] / 1000:.1f} kB each, "
            f"{tf['messages_per_s']:.0f}/s, {tf['bytes_per_s'] / 1000:.0f} kB/s",
        )
    for e in link["events"]:
        t.add_row(f"  link t={e['t']:.2f} s", _event_text(e["kind"], e["reason"]))
    if "episode" in report:
        t.add_row("episode", report["episode"])
    console.print(t)


link_app = typer.Typer(
    help="The link between the operator station and the controller.", no_args_is_help=True
)


@link_app.command("make-credentials")
def make_credentials(
    folder: Annotated[Path, typer.Argument(help="Folder to write the credentials into.")],
    operator_user: Annotated[
        str, typer.Option("--operator", help="User name of the operator station.")
    ] = "operator",
    controller_user: Annotated[
        str, typer.Option("--controller", help="User name of the controller.")
    ] = "controller",
    viewer: Annotated[
        list[str] | None,
        typer.Option(help="User name of a station that may watch but not command (repeat)."),
    ] = None,
    force: Annotated[bool, typer.Option(help="Replace credentials already there.")] = False,
) -> None:
    """Make the credentials of a test cell: controller.json and operator.json (and
    viewer-NAME.json), with fresh random passwords and the dictionaries each side checks
    the other against, readable by their owner only. The controller then accepts only
    stations with these credentials, and hand commands only from the operator. Copy
    operator.json and peers-accept.txt to the operator station.

    Example: unsnap link make-credentials cell --viewer lab-screen
    """
    from unsnap.teleop.transport.credentials import make_credentials as make

    err = Console(stderr=True)
    try:
        files = make(
            folder,
            operator=operator_user,
            controller=controller_user,
            viewers=tuple(viewer or ()),
            overwrite=force,
        )
    except ConfigError as e:
        raise _fail(err, e, EXIT_USAGE) from None
    except OSError as e:
        raise _fail(
            err, ConfigError(f"cannot write {str(folder)!r}: {e}", field="DIR"), 2
        ) from None
    out = Console()
    for who, path in files.items():
        out.print(f"{who}: {path}", markup=False, highlight=False)
    out.print(
        f"start the controller with --credentials {files['controller']}, the operator with "
        f"--credentials {files['operator']} (copy it and {folder / 'peers-accept.txt'} there)",
        markup=False,
        highlight=False,
    )


def main() -> None:
    app = typer.Typer(add_completion=False, no_args_is_help=True)
    app.command("operator")(operator)
    app.command("controller")(controller)
    app.add_typer(link_app, name="link")
    app()


if __name__ == "__main__":
    main()
