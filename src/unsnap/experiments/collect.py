"""Many simulated demonstrations at once: seeded simulated-operator sessions recorded as
episodes in one folder that `unsnap export` reads, on local worker processes or on Ray.

A session is deterministic given its seed, and each worker returns its episode to this
process, which writes it: so the folder is the same, bit for bit, whichever executor ran
it and in whatever order the episodes finished. A worker process that dies (killed, out of
memory) loses only the episode it was recording, which is run again, once, on a fresh
worker (Ray: `max_retries=1`); an episode whose worker dies twice is given up, the others
are still written, and `collect` then raises `EpisodesLostError` naming its seeds. An exception
inside a session is not retried (a seeded session would raise it again): it stops the
collection. Lives in `experiments/` because it draws the perturbed physics
(`experiments.perturb`) and names methods (`experiments.methods`).
"""

from __future__ import annotations

import contextlib
import multiprocessing as mp
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from pathlib import Path
from types import ModuleType
from typing import Any

from unsnap.errors import ConfigError, MissingDependencyError, UnsnapError, check_range
from unsnap.teleop.recorder import Episode, save_episode

EXECUTORS = ("local", "ray")
RETRIES = 1  # runs of an episode after the first, when its worker process died


class EpisodesLostError(UnsnapError, RuntimeError):
    """Episodes whose worker died on every try; `seeds` names them. The others were written."""

    def __init__(self, seeds: list[int], tries: int):
        self.seeds = seeds
        super().__init__(
            f"{len(seeds)} episode(s) lost: the worker recording seed(s) "
            f"{', '.join(map(str, seeds))} died {tries} times; the other episodes are written"
        )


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
    on_retry: Callable[[EpisodeSpec, int], None] | None = None,
    record: Callable[[EpisodeSpec], Episode] = record_episode,
) -> list[Path]:
    """Record every spec and write it as `out/<spec.name>.npz` (+ `.json`); returns the
    paths in the order of `specs`. executor "local": `workers` spawned processes (1: in
    this process); "ray": Ray tasks (`address`: a cluster to join, None: start a local one).
    on_retry(spec, try) is called when a spec's worker died and it runs again. record: the
    function that records one spec (module level, so a spawned worker can import it).

    Raises:
        ConfigError: an unknown executor, a bad worker count, or a seed given twice.
        MissingDependencyError: executor "ray" without the `ray` package.
        EpisodesLostError: some episodes' workers died on every try (the others are written).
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
        lost = _collect_ray(specs, save, address=address, record=record)
    elif workers == 1:
        lost = []
        for i, spec in enumerate(specs):
            save(i, record(spec))
    else:
        lost = _collect_local(specs, save, workers=workers, record=record, on_retry=on_retry)
    if lost:
        raise EpisodesLostError(sorted(specs[i].seed for i in lost), RETRIES + 1)
    return [p for p in paths if p is not None]


def _worker(conn: Connection, record: Callable[[EpisodeSpec], Episode]) -> None:
    """A worker process: record each (index, spec) received and send back (index, episode,
    None) or (index, None, the exception); None ends it."""
    while True:
        task = conn.recv()
        if task is None:
            return
        i, spec = task
        try:
            conn.send((i, record(spec), None))
        except Exception as e:
            try:
                conn.send((i, None, e))
            except Exception:  # an exception that does not pickle
                conn.send((i, None, RuntimeError(f"{type(e).__name__}: {e}")))


class _Process:
    """One spawned worker and the task it holds (an index into the specs, or None)."""

    def __init__(self, ctx: Any, record: Callable[[EpisodeSpec], Episode]) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_worker, args=(child, record), daemon=True)
        self.proc.start()
        child.close()
        self.task: int | None = None

    def stop(self) -> None:
        if self.proc.is_alive():
            with contextlib.suppress(OSError):
                self.conn.send(None)
            self.proc.join(5)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def _collect_local(
    specs: Sequence[EpisodeSpec],
    save: Callable[[int, Episode], None],
    *,
    workers: int,
    record: Callable[[EpisodeSpec], Episode],
    on_retry: Callable[[EpisodeSpec, int], None] | None,
) -> list[int]:
    """Run the specs on `workers` long-lived spawned processes (each keeps its cached
    affordances between episodes), a task at a time each, so a process that dies is known
    to have lost exactly its own task. Returns the indices given up."""
    # spawn, as experiments.runner: a fresh interpreter per worker (no forked GL or
    # MuJoCo state), the same on every platform.
    ctx = mp.get_context("spawn")
    todo = deque(range(len(specs)))
    tries = [0] * len(specs)
    lost: list[int] = []
    pool = [_Process(ctx, record) for _ in range(min(workers, len(specs)))]
    try:
        while todo or any(w.task is not None for w in pool):
            for w in pool:
                if w.task is None and todo:
                    w.task = todo.popleft()
                    tries[w.task] += 1
                    with contextlib.suppress(OSError):  # a dead worker is found below
                        w.conn.send((w.task, specs[w.task]))
            busy = [w for w in pool if w.task is not None]
            wait([w.conn for w in busy] + [w.proc.sentinel for w in busy])
            for k, w in enumerate(pool):
                if w.task is None:
                    continue
                try:
                    msg = w.conn.recv() if w.conn.poll() else None
                except (EOFError, OSError):  # it died while sending
                    msg = None
                    w.proc.join(5)
                if msg is not None:
                    i, ep, err = msg
                    w.task = None
                    if err is not None:
                        raise err
                    save(i, ep)
                elif not w.proc.is_alive():  # died holding its task: only that one is lost
                    i, w.task = w.task, None
                    w.stop()
                    if tries[i] <= RETRIES:
                        todo.appendleft(i)
                        if on_retry is not None:
                            on_retry(specs[i], tries[i] + 1)
                    else:
                        lost.append(i)
                    if todo:
                        pool[k] = _Process(ctx, record)
    finally:
        for w in pool:
            w.stop()
    return lost


def import_ray() -> ModuleType:
    """The `ray` module, imported only when asked for (it is an optional, heavy package)."""
    try:
        import ray
    except ModuleNotFoundError as e:
        if e.name != "ray":
            raise
        raise MissingDependencyError("ray", "ray", "unsnap collect --executor ray") from None
    return ray


def _collect_ray(
    specs: Sequence[EpisodeSpec],
    save: Callable[[int, Episode], None],
    *,
    address: str | None,
    record: Callable[[EpisodeSpec], Episode],
) -> list[int]:
    ray = import_ray()
    ray.init(address=address)
    # A task whose worker process died is what Ray retries (max_retries); past that,
    # ray.get raises WorkerCrashedError for that task alone.
    crashed = getattr(getattr(ray, "exceptions", None), "WorkerCrashedError", None)
    died: tuple[type[BaseException], ...] = (crashed,) if isinstance(crashed, type) else ()
    lost: list[int] = []
    try:
        task = ray.remote(max_retries=RETRIES)(record)
        refs = [task.remote(spec) for spec in specs]
        for i, ref in enumerate(refs):
            try:
                ep = ray.get(ref)
            except died:
                lost.append(i)
                continue
            save(i, ep)
    finally:
        ray.shutdown()
    return lost
