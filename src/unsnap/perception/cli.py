"""Command-line tools of the perception package: `record-camera` and `calibrate`
(mounted on the main `unsnap` CLI; also usable as ``python -m unsnap.perception.cli``)."""

from __future__ import annotations

import csv
import time
from pathlib import Path
from typing import Annotated

import cv2
import numpy as np
import typer

from unsnap.errors import ConfigError, UnsnapError, check_output_dir, check_output_file
from unsnap.geometry.se3 import pose_to_transform, quat_normalize
from unsnap.perception.charuco import CharucoBoardConfig
from unsnap.perception.sources import SPEC_HELP
from unsnap.perception.validation import validate_model

app = typer.Typer(help="Camera recording and camera-to-world calibration.", no_args_is_help=True)
calibrate_app = typer.Typer(
    help="Calibrate T_world_cam (the camera's pose in the world) and write it as YAML.",
    no_args_is_help=True,
)
app.add_typer(calibrate_app, name="calibrate")

DEFAULT_BOARD_POSE = "0,0,0,0,1,0,0"
"""Board lying face up on the table, its top-left corner at the world origin, its x along
world x (board z, into the board, points down): x,y,z [m], qw,qx,qy,qz."""


def _fail(e: Exception) -> typer.Exit:
    typer.echo(f"error: {e}", err=True)
    return typer.Exit(code=2)


@app.command("record-camera")
def record_camera(
    out: Annotated[Path, typer.Option("--out", "-o", help="Recording folder to create.")],
    source: Annotated[
        str, typer.Option("--source", "-s", help=f"Camera: {SPEC_HELP}.")
    ] = "realsense",
    frames: Annotated[
        int, typer.Option(help="Stop after this many frames (0 = no limit).", min=0)
    ] = 300,
    seconds: Annotated[
        float, typer.Option(help="Stop after this many seconds (0 = no limit).", min=0)
    ] = 0.0,
    width: Annotated[int, typer.Option(help="Image width [px].", min=16)] = 640,
    height: Annotated[int, typer.Option(help="Image height [px].", min=16)] = 480,
    fps: Annotated[int, typer.Option(help="Frame rate [Hz].", min=1)] = 30,
    jpeg: Annotated[
        bool, typer.Option("--jpeg", help="Store colour as JPEG (lossy) instead of PNG.")
    ] = False,
    overwrite: Annotated[bool, typer.Option(help="Write into a non-empty folder.")] = False,
) -> None:
    """Record colour + aligned depth (16-bit PNG, mm) + intrinsics from any camera source.

    Example: unsnap record-camera --source orbbec --out runs/cam01 --frames 600
    """
    from unsnap.perception.sources import open_camera
    from unsnap.perception.sources.recorded import RecordingWriter

    if frames == 0 and seconds == 0:
        raise _fail(ConfigError("give --frames or --seconds (or both)", field="frames"))
    try:
        check_output_dir(out, field="--out")  # before the camera starts
        cam = open_camera(source, width=width, height=height, fps=fps)
        with cam:
            writer = RecordingWriter(
                out,
                cam.intrinsics,
                has_depth=cam.has_depth,
                color_encoding="jpg" if jpeg else "png",
                overwrite=overwrite,
            )
            t0 = time.monotonic()
            with writer:
                for frame in cam.frames(frames or None):
                    writer.write(frame)
                    if seconds and time.monotonic() - t0 >= seconds:
                        break
        typer.echo(f"recorded {writer.count} frames from {source} to {out}")
    except UnsnapError as e:
        raise _fail(e) from None


MAX_RMS_MM = 10.0
"""Default largest residual rms of a calibration fit [mm]; above it the points disagree."""


@calibrate_app.command("points")
def calibrate_points(
    points: Annotated[
        Path, typer.Argument(help="CSV with header x_world,y_world,z_world,x_cam,y_cam,z_cam [m].")
    ],
    out: Annotated[Path, typer.Option("--out", "-o", help="Calibration YAML to write.")],
    camera: Annotated[str, typer.Option(help="Free-text camera name stored in the file.")] = "",
    max_rms: Annotated[
        float,
        typer.Option(
            min=0.0,
            help="Refuse a fit whose residual rms is above this [mm]: the points disagree "
            "(a wrong point, a flipped axis, mm for m).",
        ),
    ] = MAX_RMS_MM,
    force: Annotated[
        bool, typer.Option("--force", help="Write the fit even when it is above --max-rms.")
    ] = False,
) -> None:
    """Fit T_world_cam to point correspondences (Kabsch) and report the residual.

    A fit above --max-rms is refused (exit 2, nothing written) naming the CSV lines that
    disagree most.

    Example: unsnap calibrate points tool_tips.csv --out calib/camera.yaml
    """
    from unsnap.perception.calibration import (
        InconsistentCorrespondencesError,
        calibrate_from_correspondences,
        save_calibration,
    )

    try:
        check_output_file(out, field="--out")
        world, cam, lines = _read_points(points)
        try:
            calib = calibrate_from_correspondences(
                world, cam, camera=camera, max_rms_m=max_rms * 1e-3, labels=lines
            )
        except InconsistentCorrespondencesError as e:
            if not force:
                raise ConfigError(
                    f"{e}. Nothing written; fix those points, or raise --max-rms, or pass --force",
                    source=str(points),
                ) from None
            typer.echo(f"warning: {e}; written anyway (--force)", err=True)
            calib = calibrate_from_correspondences(world, cam, camera=camera)
        save_calibration(out, calib)
    except UnsnapError as e:
        raise _fail(e) from None
    typer.echo(
        f"T_world_cam from {calib.observations} points: residual rms {(calib.residual_rms_m or 0) * 1e3:.2f} mm, "
        f"max {(calib.residual_max_m or 0) * 1e3:.2f} mm -> {out}"
    )


@calibrate_app.command("charuco")
def calibrate_charuco(
    out: Annotated[Path, typer.Option("--out", "-o", help="Calibration YAML to write.")],
    source: Annotated[
        str, typer.Option("--source", "-s", help=f"Camera: {SPEC_HELP}.")
    ] = "realsense",
    board_pose: Annotated[
        str,
        typer.Option(
            help="T_world_board as x,y,z,qw,qx,qy,qz [m]; default: face up at the origin."
        ),
    ] = DEFAULT_BOARD_POSE,
    frames: Annotated[int, typer.Option(help="Board views to pool.", min=1)] = 10,
    squares_x: Annotated[int, typer.Option(help="Squares along the board's x.")] = 7,
    squares_y: Annotated[int, typer.Option(help="Squares along the board's y.")] = 5,
    square_length: Annotated[float, typer.Option(help="Printed square side [m].")] = 0.04,
    marker_length: Annotated[float, typer.Option(help="Printed marker side [m].")] = 0.03,
    dictionary: Annotated[str, typer.Option(help="ArUco dictionary.")] = "DICT_5X5_100",
    camera: Annotated[str, typer.Option(help="Free-text camera name stored in the file.")] = "",
) -> None:
    """Estimate T_world_cam from a ChArUco board lying still at a known pose.

    Example: unsnap calibrate charuco --source orbbec --board-pose 0.3,0,0,0,1,0,0 --out calib/camera.yaml
    """
    from unsnap.perception.calibration import calibrate_from_board, save_calibration
    from unsnap.perception.charuco import BoardObservation, detect_board
    from unsnap.perception.sources import open_camera

    try:
        check_output_file(out, field="--out")  # before the camera starts
        board = _board_config(squares_x, squares_y, square_length, marker_length, dictionary)
        T_world_board = _parse_pose(board_pose)
        views: list[BoardObservation] = []
        cam = open_camera(source)
        with cam:
            for frame in cam.frames(frames * 5):
                obs = detect_board(frame.color, frame.intrinsics, board)
                if obs is not None:
                    views.append(obs)
                if len(views) >= frames:
                    break
        calib = calibrate_from_board(views, T_world_board, camera=camera or source)
        save_calibration(out, calib)
    except UnsnapError as e:
        raise _fail(e) from None
    typer.echo(
        f"T_world_cam from {len(views)} board views: reprojection {calib.reprojection_rms_px or 0:.2f} px, "
        f"corner residual rms {(calib.residual_rms_m or 0) * 1e3:.2f} mm -> {out}"
    )


@calibrate_app.command("board-image")
def board_image(
    out: Annotated[
        Path, typer.Option("--out", "-o", help="PNG to write (print it at 100 % scale).")
    ],
    pixels_per_square: Annotated[int, typer.Option(help="Resolution of the image.", min=10)] = 200,
    margin: Annotated[int, typer.Option(help="White margin [px].", min=0)] = 40,
    squares_x: Annotated[int, typer.Option(help="Squares along the board's x.")] = 7,
    squares_y: Annotated[int, typer.Option(help="Squares along the board's y.")] = 5,
    square_length: Annotated[float, typer.Option(help="Square side as printed [m].")] = 0.04,
    marker_length: Annotated[float, typer.Option(help="Marker side as printed [m].")] = 0.03,
    dictionary: Annotated[str, typer.Option(help="ArUco dictionary.")] = "DICT_5X5_100",
) -> None:
    """Write a ChArUco board image to print (measure the printed square afterwards).

    Example: unsnap calibrate board-image --out board.png
    """
    from unsnap.perception.charuco import render_board

    try:
        check_output_file(out, field="--out")
        board = _board_config(squares_x, squares_y, square_length, marker_length, dictionary)
    except UnsnapError as e:
        raise _fail(e) from None
    img = render_board(board, pixels_per_square=pixels_per_square, margin_px=margin)
    if not cv2.imwrite(str(out), img):
        raise _fail(UnsnapError(f"could not write {out}"))
    w, h = board.size_m
    typer.echo(
        f"board {board.squares_x}x{board.squares_y}, {w * 100:.1f} x {h * 100:.1f} cm printed -> {out}"
    )


# ---------------------------------------------------------------------- helpers


def _board_config(
    squares_x: int, squares_y: int, square: float, marker: float, dictionary: str
) -> CharucoBoardConfig:
    return validate_model(
        CharucoBoardConfig,
        {
            "squares_x": squares_x,
            "squares_y": squares_y,
            "square_length_m": square,
            "marker_length_m": marker,
            "dictionary": dictionary,
        },
        source="command line",
    )


def _parse_pose(text: str) -> np.ndarray:
    try:
        v = [float(x) for x in text.replace(" ", "").split(",")]
    except ValueError:
        raise ConfigError(
            f"expected 7 numbers x,y,z,qw,qx,qy,qz, got {text!r}", field="--board-pose"
        ) from None
    if len(v) != 7 or not np.all(np.isfinite(v)):
        raise ConfigError(
            f"expected 7 finite numbers x,y,z,qw,qx,qy,qz, got {text!r}", field="--board-pose"
        )
    try:
        q = quat_normalize(v[3:])
    except ValueError:
        raise ConfigError("quaternion has zero length", field="--board-pose") from None
    return pose_to_transform(v[:3], q)


_POINT_COLUMNS = ["x_world", "y_world", "z_world", "x_cam", "y_cam", "z_cam"]


def _read_points(path: Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(world (n, 3), camera (n, 3) [m], each row's "line N" in the file)."""
    src = str(path)
    try:
        with open(path, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            missing = [c for c in _POINT_COLUMNS if c not in (reader.fieldnames or [])]
            if missing:
                raise ConfigError(
                    f"missing columns {missing}; expected {','.join(_POINT_COLUMNS)}", source=src
                )
            rows, lines = [], []
            for row in reader:
                line = f"line {reader.line_num}"
                try:
                    rows.append([float(row[c]) for c in _POINT_COLUMNS])
                except (TypeError, ValueError):
                    raise ConfigError("not a number", source=src, field=line) from None
                lines.append(line)
    except FileNotFoundError:
        raise ConfigError("file not found", source=src) from None
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise ConfigError(f"cannot read it as a CSV text file ({e})", source=src) from None
    arr = np.asarray(rows, dtype=float).reshape(-1, 6)
    return arr[:, :3], arr[:, 3:], lines


if __name__ == "__main__":
    app()
