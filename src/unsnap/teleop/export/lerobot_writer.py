"""Writes a LeRobot dataset from a frame plan that unsnap's exporter made; runs in the LeRobot
environment, by path (`python -I lerobot_writer.py PLAN ROOT`), so it imports nothing of unsnap.

LeRobot (>= 0.5) needs Python >= 3.12 and numpy >= 2, unsnap needs numpy < 2 (MediaPipe), so
the two live in separate environments and meet only through files: the plan is a folder with
`plan.json` (format, version, repo_id, fps, robot_type, features, and per episode its file,
task and frame count) and one `.npz` per episode holding, for every feature, an array
(frames, *shape) already in the dtype and shape the feature declares. Only the standard
library and numpy are imported at the top; lerobot is imported when writing.

Exit status: 0 written; 2 the plan is unusable or LeRobot refused it; 3 lerobot is not
installed in this interpreter. The last line on stderr says why.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

PLAN_FORMAT = "unsnap-lerobot-plan"
PLAN_VERSION = 1
EXIT_BAD_PLAN = 2
EXIT_NO_LEROBOT = 3


class PlanError(ValueError):
    """The plan folder is missing, malformed or of another version."""


@dataclass(frozen=True)
class PlanEpisode:
    file: str
    task: str
    frames: int


@dataclass(frozen=True)
class Plan:
    """What `plan.json` says; `features` is the dict handed to `LeRobotDataset.create`."""

    folder: Path
    repo_id: str
    fps: int
    robot_type: str
    features: dict[str, Any]
    episodes: list[PlanEpisode]


def save_plan(plan: Plan) -> None:
    """Write `plan.json` into `plan.folder` (the episode arrays are written by the caller)."""
    doc = {
        "format": PLAN_FORMAT,
        "version": PLAN_VERSION,
        "repo_id": plan.repo_id,
        "fps": plan.fps,
        "robot_type": plan.robot_type,
        "features": plan.features,
        "episodes": [{"file": e.file, "task": e.task, "frames": e.frames} for e in plan.episodes],
    }
    (plan.folder / "plan.json").write_text(json.dumps(doc, indent=1))


def load_plan(folder: Path) -> Plan:
    """Read and check `folder/plan.json`."""
    path = Path(folder) / "plan.json"
    try:
        doc = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise PlanError(f"{path}: cannot read the plan: {e}") from None
    if doc.get("format") != PLAN_FORMAT or doc.get("version") != PLAN_VERSION:
        raise PlanError(
            f"{path}: not a version-{PLAN_VERSION} {PLAN_FORMAT} (format {doc.get('format')!r}, "
            f"version {doc.get('version')!r}); use the writer of the unsnap that made it"
        )
    features = {
        k: {**v, "shape": tuple(v["shape"])} for k, v in dict(doc["features"]).items()
    }  # JSON gives lists; LeRobot compares shapes as tuples
    return Plan(
        folder=Path(folder),
        repo_id=str(doc["repo_id"]),
        fps=int(doc["fps"]),
        robot_type=str(doc["robot_type"]),
        features=features,
        episodes=[
            PlanEpisode(str(e["file"]), str(e["task"]), int(e["frames"])) for e in doc["episodes"]
        ],
    )


def episode_arrays(plan: Plan, ep: PlanEpisode) -> dict[str, np.ndarray]:
    """The episode's per-feature arrays (frames, *shape), checked against the features."""
    with np.load(plan.folder / ep.file) as z:
        arrays = {k: z[k] for k in z.files}
    if set(arrays) != set(plan.features):
        raise PlanError(
            f"{ep.file}: holds {sorted(arrays)}, the plan's features are {sorted(plan.features)}"
        )
    for k, a in arrays.items():
        want = (ep.frames, *plan.features[k]["shape"])
        if a.shape != want:
            raise PlanError(f"{ep.file}: {k} has shape {a.shape}, the plan says {want}")
    return arrays


def import_lerobot_dataset() -> Any:
    """`LeRobotDataset` (the v3 dataset API of lerobot 0.4 and later)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset


def write_dataset(plan: Plan, root: Path) -> None:
    """Create the dataset at `root` (which must not exist) and add every planned episode."""
    LeRobotDataset = import_lerobot_dataset()
    ds = LeRobotDataset.create(
        repo_id=plan.repo_id,
        fps=plan.fps,
        features=plan.features,
        root=root,
        robot_type=plan.robot_type,
        use_videos=False,
    )
    for ep in plan.episodes:
        arrays = episode_arrays(plan, ep)
        for i in range(ep.frames):
            frame: dict[str, Any] = {k: a[i] for k, a in arrays.items()}
            frame["task"] = ep.task
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()  # without it the parquet footers are missing and the dataset is unreadable


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        print("usage: python -I lerobot_writer.py PLAN_FOLDER DATASET_ROOT", file=sys.stderr)
        return EXIT_BAD_PLAN
    try:
        write_dataset(load_plan(Path(args[0])), Path(args[1]))
    except ModuleNotFoundError as e:
        if (e.name or "").split(".")[0] != "lerobot":
            raise
        print(f"lerobot is not installed in {sys.executable}", file=sys.stderr)
        return EXIT_NO_LEROBOT
    except (PlanError, ValueError, NotImplementedError, FileExistsError) as e:
        # LeRobot reports a frame it refuses as ValueError / NotImplementedError.
        print(f"{type(e).__name__}: {e}".replace("\n", " "), file=sys.stderr)
        return EXIT_BAD_PLAN
    return 0


if __name__ == "__main__":
    sys.exit(main())
