"""`unsnap export`: recorded episodes as an imitation-learning dataset (robomimic HDF5 or
LeRobot). The command function is registered on the main `unsnap` app; `python -m
unsnap.teleop.export_cli` runs it alone."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table

from unsnap.console import print_error
from unsnap.errors import ConfigError, UnsnapError


def export(
    episodes: Annotated[
        list[Path] | None,
        typer.Argument(
            help="Episode files (.npz with their .json beside them), folders of them, or the "
            "path given to `unsnap demo --record` of a run that was killed (its .parts folder "
            "of chunks: one episode, marked interrupted).",
            show_default=False,
        ),
    ] = None,
    check: Annotated[
        Path | None,
        typer.Option(
            "--check",
            help="Check a written robomimic dataset (its folder or demos.hdf5) instead of "
            "exporting: shapes, rate, masks, no NaN, filter keys, stats.json against the data. "
            "Exit 0 if every check passes, 1 naming each that failed.",
        ),
    ] = None,
    format: Annotated[
        str, typer.Option("--format", "-f", help="Dataset format: robomimic or lerobot.")
    ] = "robomimic",
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Output folder (must not exist or be empty).")
    ] = Path("dataset"),
    overwrite: Annotated[
        bool, typer.Option("--overwrite", help="Replace a non-empty --out (atomically).")
    ] = False,
    action: Annotated[
        list[str] | None,
        typer.Option(
            "--action",
            help="--action-space raw: an action/... series to put in the action vector "
            "(repeat; default: all).",
        ),
    ] = None,
    rate: Annotated[
        float | None,
        typer.Option(
            "--rate",
            help="Resample to HZ on the recorded timeline (at most the recorded rate): states "
            "linear, rotations slerp, the gripper command, phase, grip and images held (the "
            "last sample at or before each output time). Default: the recorded rate.",
        ),
    ] = None,
    action_space: Annotated[
        str,
        typer.Option(
            "--action-space",
            help="raw (the recorded action/... series), joint (q_cmd + gripper per arm), "
            "ee_abs (commanded TCP position + 6D rotation, first two columns of R, + gripper: "
            "10 per arm) or ee_delta (per-step change of position and rotation, world frame, "
            "rotation as 6D of R(k+1) R(k)^T, + absolute gripper: 10 per arm).",
        ),
    ] = "raw",
    arm: Annotated[
        list[str] | None,
        typer.Option("--arm", help="joint/ee_*: an arm to include (repeat; default: all)."),
    ] = None,
    normalize: Annotated[
        bool,
        typer.Option(
            "--normalize",
            help="robomimic: scale actions to [-1, 1] per dimension (min-max over all "
            "exported demos; scale and offset in stats.json).",
        ),
    ] = False,
    only_success: Annotated[
        bool, typer.Option("--only-success", help="Drop episodes whose session failed.")
    ] = False,
    next_obs: Annotated[
        bool, typer.Option("--next-obs", help="robomimic: also write next_obs/ (offline RL).")
    ] = False,
    float32: Annotated[
        bool, typer.Option("--float32", help="robomimic: store floats as float32 (half size).")
    ] = False,
    valid_fraction: Annotated[
        float,
        typer.Option(
            "--valid-fraction", min=0.0, max=0.99, help="robomimic: share of demos in mask/valid."
        ),
    ] = 0.0,
    seed: Annotated[int, typer.Option(help="Seed of the train/valid split.")] = 0,
    repo_id: Annotated[
        str, typer.Option("--repo-id", help="lerobot: the dataset's repo id.")
    ] = "unsnap/demos",
) -> None:
    """Export recorded episodes as an imitation-learning dataset: robomimic's HDF5 layout
    (data/demo_N/obs/..., actions, rewards, dones, states, attributes with rates, units and
    frames; written with h5py; per-dimension statistics in stats.json beside it) or a LeRobot
    dataset (written by the LeRobot environment named in UNSNAP_LEROBOT_PYTHON;
    docs/lerobot.md). Every input is checked first and the output appears only when complete.

    Example: unsnap export runs/*.npz --format robomimic --out datasets/cover

    Example: unsnap export runs/ --rate 20 --action-space ee_delta --arm right --normalize
    --out datasets/cover20

    Example: unsnap export --check datasets/cover20
    """
    from unsnap.teleop.export import ActionSpace, RobomimicOptions, export_episodes

    err = Console(stderr=True)
    if check is not None:
        if episodes:
            print_error(err, ConfigError("--check takes no episodes", field="--check"))
            raise typer.Exit(code=2)
        raise typer.Exit(code=_check(check, err))
    if not episodes:
        print_error(err, ConfigError("no episodes given", field="episodes"))
        raise typer.Exit(code=2)
    try:
        space = ActionSpace(action_space, arms=tuple(arm) if arm else None)
        s = export_episodes(
            episodes,
            out=out,
            format=format,
            overwrite=overwrite,
            actions=action or None,
            include_failed=not only_success,
            repo_id=repo_id,
            rate=rate,
            action_space=space,
            robomimic=RobomimicOptions(
                next_obs=next_obs,
                float32=float32,
                valid_fraction=valid_fraction,
                seed=seed,
                normalize=normalize,
            ),
        )
    except UnsnapError as e:
        print_error(err, e)
        raise typer.Exit(code=2) from None
    cut = f", {s.interrupted} interrupted (recording cut off)" if s.interrupted else ""
    Console().print(
        f"wrote {s.format} dataset {s.out}: {s.episodes} episodes ({s.successes} successful{cut}), "
        f"{s.samples} samples, {s.bytes / 1e6:.2f} MB in {s.seconds:.2f} s"
    )


def _check(path: Path, err: Console) -> int:
    """Run `unsnap export --check` on `path`; print the table and every failure; the exit
    code (0 fine, 1 a check failed, 2 not a dataset)."""
    from unsnap.teleop.export.check import KINDS, check_dataset

    try:
        report = check_dataset(path)
    except UnsnapError as e:
        print_error(err, e)
        return 2
    out = Console()
    t = Table(title=f"{report.path}: {report.demos} demos, {report.samples} samples")
    t.add_column("check")
    t.add_column("checked", justify="right")
    t.add_column("failed", justify="right")
    for kind in KINDS:
        if report.checked[kind]:
            bad = report.failed(kind)
            t.add_row(kind, str(report.checked[kind]), f"[red]{bad}[/]" if bad else "0")
    out.print(t)
    for f in report.failures:
        out.print(f"FAILED {f}", markup=False, highlight=False, soft_wrap=True)
    if report.ok:
        out.print("every check passed")
        return 0
    out.print(f"{len(report.failures)} checks failed")
    return 1


def main() -> None:
    app = typer.Typer(add_completion=False)
    app.command()(export)
    app()


if __name__ == "__main__":
    main()
