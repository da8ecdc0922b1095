"""`unsnap teleop`: live teleoperation from a camera (or a recorded camera sequence) of the
simulated cell or of the hardware cell of a cell file (`--robot iiwa --gripper hande
--cell FILE`: iiwa over FRI, Hand-E over Modbus), with the browser viewer by default.

The session is paced to the wall clock (a human hand drives it); a finite recording that
runs out, or a camera that fails, ends the session as "operator stream lost".

The viewer draws from the session's Tick records only (viz/session_viewer.py): the arms at
the joint angles the arms report, posed by the viewer's own model of the cell (on hardware
built from the cell file's mounts and the assembly, `viz.scene_model.cell_model`), the
parts where the session knows them (nominal on hardware: nothing tracks them). The hardware
devices are built (and pyFRI looked for) before the camera is opened, and connected only
once the camera has delivered its first frame, so the session's clock starts with the
operator.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import typer

from unsnap.errors import ConfigError, UnsnapError, check_output_file
from unsnap.teleop.pacing import RealTimePacer
from unsnap.teleop.phases import Failure, Phase

if TYPE_CHECKING:  # heavy (MuJoCo, MediaPipe's deps): imported when the command runs
    from unsnap.perception.camera import CameraSource
    from unsnap.perception.hand_tracker import Status
    from unsnap.teleop.camera_operator import CameraOperator
    from unsnap.teleop.hardware import HardwareCell
    from unsnap.teleop.session import Session, SessionResult

EXIT_SUCCESS = 0
EXIT_FAILED = 1  # the session ran and failed (timeout, e-stop, overload, stream lost, ...)
EXIT_USAGE = 2  # bad option, camera, calibration or cell file unusable, backend not available,
# or a camera none of whose frames gave a hand pose (the input, not the session, failed)

FIRST_FRAME_TIMEOUT_S = 15.0
"""Give up when the camera delivers no tracked frame this long after starting [s]."""
VIEWER_LINGER_S = 3.0
"""Keep the viewer up this long after the session ends, so its last state can be seen [s]."""

_LIVE_KINDS = ("realsense", "orbbec", "webcam")
_HARDWARE = {"robot": ("sim", "iiwa"), "gripper": ("sim", "hande")}


def open_teleop_camera(spec: str) -> CameraSource:
    """The camera for `--camera`: ``realsense[:SERIAL]``, ``orbbec``, ``webcam[:N|:VIDEO]``,
    or a folder written by `unsnap record-camera` (optionally as ``recorded:DIR``), which
    is played back at its recorded pace."""
    from unsnap.perception.sources import open_camera
    from unsnap.perception.sources.recorded import RecordedCamera

    kind = spec.partition(":")[0].strip().lower()
    if kind in _LIVE_KINDS:
        return open_camera(spec)
    folder = Path(spec.removeprefix("recorded:"))
    if folder.is_dir():
        return RecordedCamera(folder, realtime=True)
    raise ConfigError(
        f"{spec!r} is neither realsense, orbbec, webcam[:N] nor a recording folder",
        field="--camera",
    )


def run_realtime(
    session: Session,
    operator: CameraOperator,
    *,
    clock: Callable[[], float] = time.monotonic,
    max_wall_s: float = math.inf,
) -> SessionResult:
    """Tick `session` until it ends, never ahead of the wall clock (it may fall behind when
    the simulation is slower than real time: then it runs flat out; a pause's wall time is
    not caught up on: the schedule starts again after it). Ends the session as
    OPERATOR_LOST when the camera stream ends (unless the part is already released and the
    session is about to finish), and as ESTOP on Ctrl-C or after `max_wall_s` [s]."""
    wall0 = clock()
    t0 = session.t
    pacer = RealTimePacer(clock=clock)
    try:
        while not session.phase.terminal:
            session.tick()
            if operator.ended and session.phase not in (Phase.RELEASED, Phase.DONE, Phase.FAILED):
                why = (
                    f"the camera failed: {operator.error}"
                    if operator.error is not None
                    else "the camera stream ended (end of the recording)"
                )
                session.abort(Failure.OPERATOR_LOST, why)
            elapsed = clock() - wall0
            if elapsed > max_wall_s:
                session.abort(Failure.ESTOP, f"stopped after {max_wall_s:g} s wall time")
            if session.paused:
                pacer.restart()
            else:
                pacer.wait(session.t - t0)
    except KeyboardInterrupt:
        session.abort(Failure.ESTOP, "interrupted (Ctrl-C)")
    return session.result(clock() - wall0)


def viewer_model(session: Session, assembly: Any) -> Any:
    """The model the viewer draws `session`'s cell from: the simulated cell's, or (on
    hardware) one built from the arms' mounts and `assembly` (never stepped)."""
    from unsnap.teleop.backend import SimBackend

    if isinstance(session.backend, SimBackend):
        return session.backend.cell.model
    from unsnap.viz.scene_model import cell_model

    return cell_model(session.backend.mounts, assembly)


def camera_session_viewer(
    session: Session,
    viewer: Any,
    operator: CameraOperator,
    *,
    rebuild: Callable[[], Session] | None = None,
) -> Any:
    """A `SessionViewer` whose frames also carry the camera image with the landmarks and
    the hand's 3D keypoints. Its Pause holds the arms through `Session.pause` (the session
    is paced by the wall clock; on hardware the arms keep being commanded); Reset (with
    `rebuild`) runs a new session on the same cell with the same camera."""
    from unsnap.viz.frame import CameraView, HandView
    from unsnap.viz.session_viewer import SessionViewer

    class CameraSessionViewer(SessionViewer):
        _seq = -1
        _camera: CameraView | None = None

        def frame_of(self, tick: Any) -> Any:
            f = super().frame_of(tick)
            snap = operator.snapshot
            if snap is None:
                return f
            if snap.seq != self._seq:  # a new object only for a new image (the viewer
                self._seq = snap.seq  # re-sends the image on identity change)
                self._camera = CameraView(snap.color, snap.landmarks_uv)
            hand = f.hand or HandView()
            hand = replace(hand, landmarks_world=snap.keypoints_world, grip=snap.grip)
            return replace(f, camera=self._camera, hand=hand)

    return CameraSessionViewer(session, viewer, pausable=True, holds=True, rebuild=rebuild)


def no_pose_reasons(counts: dict[Status, int]) -> str:
    """Why frames gave no hand pose, by count, most frequent first: "12 no hand in view,
    3 moved implausibly fast (outlier)"; empty when every frame gave one."""
    from unsnap.perception.hand_tracker import STATUS_TEXT

    ranked = sorted(((n, s) for s, n in counts.items() if s != "ok" and n > 0), reverse=True)
    return ", ".join(f"{n} {STATUS_TEXT[s]}" for n, s in ranked)


def tracking_summary(frames: int, counts: dict[Status, int]) -> str:
    """How many of `frames` gave a hand pose and, by count, why the others gave none:
    "60 frames: 0 gave a hand pose; no pose: 60 no hand in view"."""
    text = f"{frames} frames: {counts.get('ok', 0)} gave a hand pose"
    reasons = no_pose_reasons(counts)
    return f"{text}; no pose: {reasons}" if reasons else text


def _report(result: SessionResult, operator: CameraOperator, echo: Callable[[str], None]) -> None:
    verdict = "SUCCESS" if result.success else "FAILED"
    speed = result.duration / max(result.wall_time, 1e-9)
    echo(
        f"{result.method}: {verdict} after {result.duration:.2f} s session time "
        f"({speed:.2f}x real time)"
    )
    for tr in result.phase_log.transitions:
        echo(f"  {tr.t:7.2f} s  {tr.dst.value:<22} {tr.note}")
    if result.failure is not None:
        echo(f"failure: {result.failure.name.lower()} ({result.failure.value})")
    proc = sorted(operator.process_seconds)
    med = f"{proc[len(proc) // 2] * 1000:.1f} ms" if proc else "n/a"
    echo(f"camera: {operator.frames} frames tracked, {med} per frame (median)")
    echo(f"hand: {tracking_summary(operator.frames, operator.status_counts())}")
    for arm, f in result.peak_mount_force.items():
        echo(f"peak mount force, {arm}: {f:.1f} N")


def hardware_cell(robot: str, gripper: str, cell: Path | None) -> HardwareCell:
    """The devices of `--cell` for `--robot iiwa --gripper hande`, built, not connected;
    ConfigError / FRIBindingsMissingError name the option or field that is wrong."""
    from unsnap.teleop.hardware import HardwareCell, check_backends

    problems = []
    try:
        check_backends(robot, gripper)
    except ConfigError as e:
        problems.append(f"--robot {robot} --gripper {gripper}: {e}")
    if cell is None:
        problems.append(
            "the hardware needs --cell FILE, the hardware cell file (an example: "
            "EXAMPLE_CELL_YAML in src/unsnap/robots/cell_config.py)"
        )
    if problems or cell is None:
        raise ConfigError("; ".join(problems))
    return HardwareCell.from_cell(cell, robot=robot, gripper=gripper)


def _report_pacing(session: Session, echo: Callable[[str], None]) -> None:
    stats = getattr(session.backend, "stats", None)
    if stats is not None:
        period_ms = session.backend.control_period * 1000
        echo(
            f"pacing: {stats.ticks} ticks of {period_ms:g} ms, {stats.overruns} late by more "
            f"than a period (worst {stats.worst_lateness * 1000:.1f} ms)"
        )


def teleop(
    camera: str = typer.Option(
        ...,
        help="realsense | orbbec | webcam[:N] | DIR (a sequence from unsnap record-camera)",
    ),
    calibration: Path | None = typer.Option(
        None,
        help="T_world_cam YAML from `unsnap calibrate`; default: a camera on the operator's "
        "side of the cell looking at it (see teleop/camera_operator.py).",
    ),
    method: str = typer.Option(
        "proposed",
        help="proposed (dual arm, hybrid), comparison (single arm, hybrid), baseline "
        "(single arm, position) or autotune (proposed with the impedance tuner).",
    ),
    headless: bool = typer.Option(False, "--headless", help="Run without the browser viewer."),
    port: int = typer.Option(8080, help="Viewer port (loopback)."),
    seed: int = typer.Option(
        0, min=0, help="Seed of the simulated cell's sensor noise (0 or more)."
    ),
    timeout: float = typer.Option(
        120.0, min=1.0, max=3600.0, help="Give up after this much session time, in seconds."
    ),
    robot: str = typer.Option(
        "sim",
        help="Arm backend: sim (the simulated cell) or iiwa (KUKA iiwa over FRI, needs --cell "
        "and the pyFRI bindings, built by you: see README).",
    ),
    gripper: str = typer.Option(
        "sim",
        help="Gripper backend: sim, or hande (Robotiq Hand-E over Modbus, needs --cell). "
        "A simulated gripper needs simulated arms; Hand-Es on simulated arms are not "
        "supported yet.",
    ),
    cell: Path | None = typer.Option(
        None,
        help="The hardware cell file (YAML: each arm's base pose, FRI and Modbus settings; "
        "example in src/unsnap/robots/cell_config.py). Required for --robot iiwa "
        "--gripper hande, not used with sim.",
    ),
    assembly: Path | None = typer.Option(
        None,
        "--assembly",
        help="Assembly YAML to take apart (default: the built-in condenser unit). On "
        "hardware its parts are taken to stand at their assembled poses.",
    ),
    record: Path | None = typer.Option(
        None,
        help="Save the session as an episode here (.npz + .json; on hardware without ground "
        "truth). A recording is one episode: the viewer then offers no Reset.",
    ),
) -> None:
    """Teleoperate the cell with your hand in front of an RGB-D camera.

    The hand tracker turns each frame into a hand pose in the world (T_world_cam).
    The session clutches hand motion onto the active gripper, fixation arm first.
    Grasps snap to the candidates in reach; a lost hand makes the arm hold still.
    A recording folder plays at its recorded pace; its end ends the session.

    By default the simulated cell runs; --robot iiwa --gripper hande --cell FILE
    drives the real arms and grippers of the cell file instead (tested against a
    fake FRI client and a simulated Hand-E only); the viewer shows either.

    Exit status: 0 the part came off; 1 the session failed (timeout, e-stop,
    overload, camera stream ended); 2 a usage error (option, camera, calibration,
    cell file, missing pyFRI), or no camera frame gave a hand pose (the report
    counts the reasons: no hand in view, no depth at the hand, ...).

    Example: unsnap teleop --camera orbbec --calibration calib/camera.yaml

    Example (recorded): unsnap teleop --camera runs/cam01 --headless --timeout 30

    Example (an episode): unsnap teleop --camera realsense --record runs/teleop0

    Example (hardware): unsnap teleop --camera realsense --robot iiwa --gripper hande
    --cell cell.yaml
    """
    from unsnap.assembly.builtin import load_assembly_or_builtin
    from unsnap.experiments.methods import resolve_methods
    from unsnap.teleop.build import build_session
    from unsnap.teleop.camera_operator import CameraOperator
    from unsnap.teleop.fit import for_assembly

    def fail(message: str) -> typer.Exit:
        typer.echo(f"error: {message}", err=True)
        return typer.Exit(EXIT_USAGE)

    for name, value in (("robot", robot), ("gripper", gripper)):
        allowed = _HARDWARE[name]
        if value not in allowed:
            raise fail(f"--{name} {value!r}: use one of {', '.join(allowed)}")
    try:
        (spec,) = resolve_methods([method])
    except UnsnapError as e:
        raise fail(f"--method {method!r}: {e}") from None
    hw: HardwareCell | None = None
    if (robot, gripper) == ("sim", "sim"):
        if cell is not None:
            raise fail(
                "--cell is read with --robot iiwa --gripper hande only; the simulated cell "
                "stands at its built-in base poses"
            )
    else:
        try:  # before the camera: fail fast, and before touching any device
            hw = hardware_cell(robot, gripper, cell)
        except UnsnapError as e:
            raise fail(str(e)) from None
    try:  # the assembly before the camera: a file that does not fit fails fast
        if record is not None:  # a bad destination must not fail after the session
            check_output_file(record.with_suffix(".npz"), field="--record")
        asm = load_assembly_or_builtin(assembly)
        cfg = for_assembly(spec.session_config(timeout=timeout), asm)
        cam = open_teleop_camera(camera)
        operator = CameraOperator(cam, calibration=calibration)
        session = (
            None
            if hw is not None
            else build_session(
                cfg,
                seed=seed,
                operator=operator,
                assembly=asm,
                record=record if record is not None else False,
            )
        )
    except UnsnapError as e:
        raise fail(str(e)) from None

    viewer = bridge = None
    try:
        try:
            operator.start()
        except UnsnapError as e:
            raise fail(f"camera {camera!r}: {e}") from None
        if not operator.wait_first_frame(FIRST_FRAME_TIMEOUT_S):
            why = f": {operator.error}" if operator.error is not None else ""
            what = (  # an immediate failure is not a wait that ran out
                "ended before its first frame"
                if operator.ended
                else f"gave no frame within {FIRST_FRAME_TIMEOUT_S:g} s"
            )
            raise fail(f"camera {camera!r} {what}{why}")

        def new_session() -> Session:
            """A session on this cell (the hardware: connected already, or now)."""
            if hw is None:
                return build_session(cfg, seed=seed, operator=operator, assembly=asm)
            from unsnap.teleop.hardware import build_hardware_session, hardware_recorder

            rec = None if record is None else hardware_recorder(cfg, seed=seed, assembly=asm)
            return build_hardware_session(hw, cfg, operator, seed=seed, assembly=asm, recorder=rec)

        if hw is not None:
            try:  # connects every device or none, waits for the FRI sessions to command
                session = new_session()
            except UnsnapError as e:
                raise fail(f"--cell {cell}: {e}") from None
        assert session is not None
        if not headless:
            from unsnap.viz.sources import hooks_from_assembly
            from unsnap.viz.viewer import Viewer

            viewer = Viewer(
                viewer_model(session, asm),
                hooks=hooks_from_assembly(asm),
                translucent=(asm.target,),
                port=port,
            )
            typer.echo(f"viewer: {viewer.url}")
            bridge = camera_session_viewer(
                session, viewer, operator, rebuild=new_session if record is None else None
            )
            bridge.attach()
        where = "the simulated cell" if hw is None else f"the hardware cell {cell}"
        typer.echo(
            f"unsnap teleop: {asm.name}, method {cfg.method} on {where}, camera {camera}, "
            f"T_world_cam from {calibration or 'the default pose'}; show your hand"
        )

        def report(s: Session, result: SessionResult) -> None:
            _report(result, operator, typer.echo)
            if hw is not None:
                _report_pacing(s, typer.echo)

        if bridge is not None:
            # reported at the end; the viewer stays up VIEWER_LINGER_S (a Reset there runs
            # the session again)
            session, result = bridge.run(
                linger=VIEWER_LINGER_S, on_end=report, drive=lambda s: run_realtime(s, operator)
            )
        else:
            result = run_realtime(session, operator)
            report(session, result)
        if record is not None and session.recorder is not None:
            meta = {**session.record_meta(), **result.summary()}
            if bridge is not None:
                meta["impedance_changes"] = [c.as_dict() for c in bridge.impedance_changes]
            typer.echo(f"episode written to {session.recorder.save(record, meta)}")
        if not result.success and operator.frames > 0 and operator.pose_frames == 0:
            reasons = no_pose_reasons(operator.status_counts())
            raise fail(
                f"camera {camera!r}: none of its {operator.frames} frames gave a hand pose: "
                f"{reasons}; the arms never moved"
            )
    finally:
        operator.close()
        if viewer is not None:
            viewer.close()
        if hw is not None:
            hw.disconnect()
    raise typer.Exit(EXIT_SUCCESS if result.success else EXIT_FAILED)
