"""`unsnap collect`: seeded demonstrations on local workers and on Ray give the same
episodes, and `unsnap export` reads them."""

import importlib.util
import sys
import textwrap

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from unsnap.cli import _mount_subapps, app
from unsnap.teleop.recorder import load_episode

runner = CliRunner()

# A stand-in for the parts of Ray's API that `collect` uses, as Ray documents them:
# ray.init(address=None) connects to a cluster or starts a local one, ray.remote(f) (or
# @ray.remote(max_retries=...)) makes a remote function whose .remote(*args) returns an
# ObjectRef at once, ray.get(ref | [refs]) blocks for the values, ray.shutdown()
# disconnects. The tasks run in spawned processes, so arguments and results must pickle
# as they must on Ray.
RAY_STANDIN = textwrap.dedent(
    """
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    calls = []
    _pool = None

    class ObjectRef:
        def __init__(self, future):
            self._future = future

    class RemoteFunction:
        def __init__(self, fn, options):
            self._fn = fn
            self.options = options

        def remote(self, *args, **kwargs):
            if _pool is None:
                raise RuntimeError("ray.init() was not called")
            calls.append(("remote", self._fn.__name__))
            return ObjectRef(_pool.submit(self._fn, *args, **kwargs))

    def init(address=None, **kwargs):
        global _pool
        calls.append(("init", address))
        _pool = ProcessPoolExecutor(2, mp_context=mp.get_context("spawn"))

    def remote(*args, **options):
        if len(args) == 1 and callable(args[0]) and not options:
            return RemoteFunction(args[0], {})
        return lambda fn: RemoteFunction(fn, options)

    def get(refs):
        if isinstance(refs, list):
            return [r._future.result() for r in refs]
        return refs._future.result()

    def shutdown():
        global _pool
        calls.append(("shutdown",))
        if _pool is not None:
            _pool.shutdown()
            _pool = None
    """
)

SHORT = ["--episodes", "2", "--seed", "3", "--timeout", "0.4"]


@pytest.fixture
def ray_standin(tmp_path, monkeypatch):
    """The stand-in `ray` on sys.path (its tasks' spawned processes need only unsnap).

    Follows the Ray documentation read for it (docs.ray.io, not fetched by anything here):
    the Ray Core API index, ray-core/api/core (ray.init, ray.remote, ray.get,
    ray.shutdown); core/api/doc/ray.remote (on a function, or with options such as
    max_retries); ray-core/api/doc/ray.shutdown (disconnects; stops what ray.init
    started)."""
    d = tmp_path / "standin"
    d.mkdir()
    (d / "ray.py").write_text(RAY_STANDIN)
    monkeypatch.syspath_prepend(str(d))
    monkeypatch.delitem(sys.modules, "ray", raising=False)
    yield d
    sys.modules.pop("ray", None)


def _series(folder):
    files = sorted(folder.glob("*.npz"))
    return {f.name: load_episode(f) for f in files}


@pytest.mark.slow
def test_local_and_ray_give_identical_episodes_that_export_reads(tmp_path, ray_standin):
    local, remote = tmp_path / "local", tmp_path / "ray"
    r = runner.invoke(app, ["collect", *SHORT, "--workers", "2", "--out", str(local)])
    assert r.exit_code == 0, r.output
    r = runner.invoke(app, ["collect", *SHORT, "--executor", "ray", "--out", str(remote)])
    assert r.exit_code == 0, r.output
    import ray  # the stand-in, as collect imported it

    assert ray.calls[0] == ("init", None) and ray.calls[-1] == ("shutdown",)
    assert [c for c in ray.calls if c[0] == "remote"] == [("remote", "record_episode")] * 2

    a, b = _series(local), _series(remote)
    assert list(a) == list(b) == ["episode_000003.npz", "episode_000004.npz"]
    for name in a:
        ea, eb = a[name], b[name]
        assert ea.meta == eb.meta
        assert ea.n > 100
        assert sorted(ea.series) == sorted(eb.series)
        for k in ea.series:
            assert ea.series[k].dtype == eb.series[k].dtype, k
            assert ea.series[k].tobytes() == eb.series[k].tobytes(), k
    assert [a[n].meta["seed"] for n in a] == [3, 4]
    # different seeds are different sessions (the wrist sensors' noise differs)
    (wrench, *_) = [k for k in a["episode_000003.npz"].series if k.endswith("/wrench_world")]
    assert not np.array_equal(
        a["episode_000003.npz"].series[wrench], a["episode_000004.npz"].series[wrench]
    )

    _mount_subapps()
    ds = tmp_path / "dataset"
    r = runner.invoke(app, ["export", str(remote), "--out", str(ds)])
    assert r.exit_code == 0, r.output
    with h5py.File(ds / "demos.hdf5", "r") as f:
        demos = sorted(f["data"])
        assert len(demos) == 2
        assert [f["data"][d].attrs["num_samples"] for d in demos] == [a[n].n for n in a]


@pytest.mark.slow
def test_a_real_local_ray_instance_gives_the_same_files_as_local_workers(tmp_path):
    """The `ray` extra (in `test`, so CI runs this): `unsnap collect --executor ray` starts a
    local Ray instance, and its folder is bit-identical to the local workers' one."""
    import os
    import subprocess

    if importlib.util.find_spec("ray") is None:
        if os.environ.get("CI"):
            pytest.fail("ray missing: CI installs the test extra, which has it")
        pytest.skip("ray not installed (pip install 'unsnap[ray]')")
    folders = {}
    for executor in ("ray", "local"):
        out = tmp_path / executor
        r = subprocess.run(
            [sys.executable, "-m", "unsnap.cli", "collect", *SHORT]
            + ["--executor", executor, "--out", str(out)],
            capture_output=True,
            text=True,
            timeout=300,
            env={**os.environ, "COLUMNS": "200", "RAY_USAGE_STATS_ENABLED": "0"},
        )
        assert r.returncode == 0, r.stdout + r.stderr
        assert "Traceback" not in r.stdout + r.stderr
        assert "2 episodes" in r.stdout
        folders[executor] = _files(out)
    assert list(folders["ray"]) == [
        f"episode_00000{s}.{x}" for s in (3, 4) for x in ("json", "npz")
    ]
    assert folders["ray"] == folders["local"]


def test_ray_missing_exits_2_naming_the_ray_extra(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # import ray -> ModuleNotFoundError
    out = tmp_path / "demos"
    r = runner.invoke(app, ["collect", *SHORT, "--executor", "ray", "--out", str(out)])
    assert r.exit_code == 2, r.output
    assert "pip install 'unsnap[ray]'" in " ".join(r.output.split())
    assert not out.exists()


@pytest.mark.parametrize(
    ("args", "says"),
    [
        (["--executor", "dask"], "unknown executor"),
        (["--method", "nope"], "nope"),
    ],
)
def test_bad_options_exit_2_before_any_session(tmp_path, args, says):
    r = runner.invoke(app, ["collect", *SHORT, *args, "--out", str(tmp_path / "o")])
    assert r.exit_code == 2, r.output
    assert says in r.output


def test_refuses_a_non_empty_out(tmp_path):
    (tmp_path / "old.npz").write_bytes(b"")
    r = runner.invoke(app, ["collect", *SHORT, "--out", str(tmp_path)])
    assert r.exit_code == 2, r.output
    assert "not empty" in r.output


def test_help_has_an_example():
    r = runner.invoke(app, ["collect", "--help"])
    assert r.exit_code == 0, r.output
    assert "Example: unsnap collect" in r.output


def _files(folder):
    return {f.name: f.read_bytes() for f in sorted(folder.iterdir())}


@pytest.mark.slow
def test_a_worker_killed_mid_episode_loses_only_that_episode_which_is_retried(tmp_path):
    """kill -9 of one local worker while it records: its episode runs again on a fresh
    worker, the others are kept, and the folder is the same as an undisturbed run's."""
    import multiprocessing as mp
    import os
    import signal
    import threading
    import time

    args = ["collect", "--episodes", "3", "--seed", "3", "--timeout", "0.4"]
    killed = []

    def kill_one_worker():
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and not killed:
            kids = mp.active_children()
            if kids:
                time.sleep(1.0)  # both workers hold an episode from the start
                os.kill(kids[0].pid, signal.SIGKILL)
                killed.append(kids[0].pid)
            time.sleep(0.05)

    killer = threading.Thread(target=kill_one_worker, daemon=True)
    killer.start()
    r = runner.invoke(app, [*args, "--workers", "2", "--out", str(tmp_path / "hit")])
    killer.join(5)
    assert killed, "no worker process was seen"
    assert r.exit_code == 0, r.output
    out = " ".join(r.output.split())
    assert out.count("its worker process died; recording it again (try 2)") == 1
    assert "3 episodes" in out
    r = runner.invoke(app, [*args, "--workers", "1", "--out", str(tmp_path / "calm")])
    assert r.exit_code == 0, r.output
    hit, calm = _files(tmp_path / "hit"), _files(tmp_path / "calm")
    assert list(hit) == [f"episode_00000{s}.{x}" for s in (3, 4, 5) for x in ("json", "npz")]
    assert hit == calm  # bit for bit


def _always_dies_on_seed_4(spec):
    """A record function whose process is killed mid-episode, every time, for seed 4."""
    import os
    import signal
    import threading

    from unsnap.experiments.collect import record_episode

    if spec.seed == 4:
        threading.Timer(0.2, os.kill, (os.getpid(), signal.SIGKILL)).start()
    return record_episode(spec)


@pytest.mark.slow
def test_an_episode_whose_worker_dies_twice_is_given_up_and_the_others_are_kept(tmp_path):
    from unsnap.experiments.collect import EpisodesLostError, collect, episode_specs

    retried = []
    specs = episode_specs(3, seed=3, timeout=0.4)
    with pytest.raises(EpisodesLostError, match=r"seed\(s\) 4 died 2 times") as e:
        collect(
            specs,
            tmp_path,
            workers=2,
            record=_always_dies_on_seed_4,
            on_retry=lambda spec, n: retried.append((spec.seed, n)),
        )
    assert e.value.seeds == [4] and retried == [(4, 2)]
    assert sorted(p.name for p in tmp_path.glob("*.npz")) == [
        "episode_000003.npz",
        "episode_000005.npz",
    ]


@pytest.mark.slow
def test_on_real_ray_an_episode_whose_worker_dies_twice_is_given_up(tmp_path):
    """Ray retries a task whose worker died once (max_retries=1), then that episode alone is
    lost: the others are written and EpisodesLostError names the seed."""
    import os
    import subprocess
    from pathlib import Path

    if importlib.util.find_spec("ray") is None:
        if os.environ.get("CI"):
            pytest.fail("ray missing: CI installs the test extra, which has it")
        pytest.skip("ray not installed (pip install 'unsnap[ray]')")
    script = textwrap.dedent(
        f"""
        from tests.teleop.test_collect import _always_dies_on_seed_4
        from unsnap.experiments.collect import EpisodesLostError, collect, episode_specs
        try:
            collect(episode_specs(3, seed=3, timeout=0.4), {str(tmp_path)!r}, executor="ray",
                    record=_always_dies_on_seed_4)
        except EpisodesLostError as e:
            print("lost", e.seeds)
        """
    )
    root = Path(__file__).resolve().parents[2]  # `tests` importable, as in Ray's workers
    r = subprocess.run(
        [sys.executable, "-c", script],
        cwd=root,
        capture_output=True,
        text=True,
        timeout=300,
        env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0"},
    )
    assert r.returncode == 0, r.stdout + r.stderr
    assert "lost [4]" in r.stdout, r.stdout + r.stderr
    assert "1 retries remaining, so the task will be retried" in r.stdout + r.stderr
    assert sorted(p.name for p in tmp_path.glob("*.npz")) == [
        "episode_000003.npz",
        "episode_000005.npz",
    ]
