"""Many simulated demonstrations at once: seeded simulated-operator sessions recorded as
episodes in one folder that `unsnap export` reads, on local worker processes or on Ray.

A session is deterministic given its seed, and each worker returns its episode to this
process, which writes it: so the folder is the same, bit for bit, whichever executor ran
it and in whatever order the episodes finished. Lives in `experiments/` because it draws
the perturbed physics (`experiments.perturb`) and names methods (`experiments.methods`).
"""

from __future__ import annotations

import multiprocessing as mp
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import Any

from unsnap.errors import ConfigError, MissingDependencyError, check_range
from unsnap.teleop.recorder import Episode, save_episode

EXECUTORS = ("local", "ray")


@dataclass(frozen=True)
class EpisodeSpec:
    """One demonstration: `method` (a name `resolve_methods` knows) with operator and sensor
    seed `seed`; timeout [s] of the session; camera_rate [Hz] of the recorded camera (0:
    off); perturb: the cell's physics drawn from the seed (`experiments.perturb`)."""

    seed: int
    method: str = "proposed"
    timeout: float = 30.0
    camera_rate: float = 0.0
    perturb: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"expected a seed of 0 or more, got {self.seed!r}", field="seed")
        check_range(self.timeout, field="timeout", low=0.0, low_inclusive=False, unit="s")
        check_range(self.camera_rate, field="camera_rate", low=0.0, unit="Hz")

    @property
    def name(self) -> str:
        """The episode's file stem in the output folder (sorted by seed)."""
        return f"episode_{self.seed:06d}"


def episode_specs(
    episodes: int,
    *,
    seed: int = 0,
    method: str = "proposed",
    timeout: float = 30.0,
    camera_rate: float = 0.0,
    perturb: bool = False,
) -> list[EpisodeSpec]:
    """`episodes` specs with seeds seed, seed + 1, ..."""
    if not isinstance(episodes, int) or episodes < 1:
        raise ConfigError(f"expected a positive integer, got {episodes!r}", field="episodes")
    return [
        EpisodeSpec(seed + i, method, timeout=timeout, camera_rate=camera_rate, perturb=perturb)
        for i in range(episodes)
    ]


def record_episode(spec: EpisodeSpec) -> Episode:
    """Run one seeded simulated session to its end and return it as an episode (series and
    metadata, outcome included); writes nothing."""
    from unsnap.experiments.methods import resolve_methods
    from unsnap.teleop.build import build_session

    (method,) = resolve_methods([spec.method])
    variation = None
    if spec.perturb:
        from unsnap.assembly.builtin import load_builtin
        from unsnap.experiments.perturb import draw_variation

        variation = draw_variation(spec.seed, list(load_builtin().parts))
    session = build_session(
        method.session_config(timeout=spec.timeout),
        seed=spec.seed,
        record=True,
        camera_rate=spec.camera_rate,
        variation=variation,
    )
    result = session.run()
    recorder = session.recorder
    if recorder is None:  # build_session(record=True) always makes one
        raise ConfigError("the session recorded nothing", field="record")
    recorder.close()
    meta: dict[str, Any] = {**session.record_meta(), **result.summary()}
    if variation is not None:
        meta["perturbation"] = variation.as_dict()
    return recorder.episode(meta)


def collect(
    specs: Sequence[EpisodeSpec],
    out: str | Path,
    *,
    executor: str = "local",
    workers: int = 2,
    address: str | None = None,
    on_saved: Callable[[EpisodeSpec, Path, Episode], None] | None = None,
) -> list[Path]:
    """Record every spec and write it as `out/<spec.name>.npz` (+ `.json`); returns the
    paths in the order of `specs`. executor "local": `workers` spawned processes (1: in
    this process); "ray": Ray tasks (`address`: a cluster to join, None: start a local one).

    Raises:
        ConfigError: an unknown executor, a bad worker count, or a seed given twice.
        MissingDependencyError: executor "ray" without the `ray` package.
    """
    if executor not in EXECUTORS:
        raise ConfigError(
            f"unknown executor {executor!r}; expected one of {', '.join(EXECUTORS)}",
            field="executor",
        )
    if not isinstance(workers, int) or workers < 1:
        raise ConfigError(
            f"expected a positive number of workers, got {workers!r}", field="workers"
        )
    if len({s.name for s in specs}) != len(specs):
        raise ConfigError("a seed is listed twice", field="seed")
    out = Path(out)
    paths: list[Path | None] = [None] * len(specs)

    def save(i: int, ep: Episode) -> None:
        paths[i] = p = save_episode(ep, out / specs[i].name)
        if on_saved is not None:
            on_saved(specs[i], p, ep)

    if executor == "ray":
        _collect_ray(specs, save, address=address)
    elif workers == 1 or len(specs) <= 1:
        for i, spec in enumerate(specs):
            save(i, record_episode(spec))
    else:
        # spawn, as experiments.runner: a fresh interpreter per worker (no forked GL or
        # MuJoCo state), the same on every platform.
        ctx = mp.get_context("spawn")
        with ctx.Pool(min(workers, len(specs))) as pool:
            for i, ep in pool.imap_unordered(_indexed, list(enumerate(specs)), chunksize=1):
                save(i, ep)
    return [p for p in paths if p is not None]


def _indexed(item: tuple[int, EpisodeSpec]) -> tuple[int, Episode]:
    i, spec = item
    return i, record_episode(spec)


def import_ray() -> ModuleType:
    """The `ray` module, imported only when asked for (it is an optional, heavy package)."""
    try:
        import ray
    except ModuleNotFoundError as e:
        if e.name != "ray":
            raise
        raise MissingDependencyError(
            "ray", "ray", "unsnap collect --executor ray", hint="Install it with: pip install ray"
        ) from None
    return ray


def _collect_ray(
    specs: Sequence[EpisodeSpec], save: Callable[[int, Episode], None], *, address: str | None
) -> None:
    ray = import_ray()
    ray.init(address=address)
    try:
        # Ray retries a task whose worker process died (max_retries, 3 by default), so a
        # lost worker costs only its own episode's time.
        task = ray.remote(record_episode)
        refs = [task.remote(spec) for spec in specs]
        for i, ref in enumerate(refs):
            save(i, ray.get(ref))
    finally:
        ray.shutdown()
