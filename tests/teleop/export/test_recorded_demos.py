"""Two demos recorded through `unsnap demo --record --camera-rate`, exported through
`unsnap export --rate 20 --action-space ee_delta`, read back the way robomimic reads a
dataset (issue 22, must show).

robomimic itself is not a dependency of unsnap, so this test does not import it: it reads
the file with h5py as robomimic 0.3.0's `scripts/get_dataset_info.py` does (demos under
data/, their `actions` lengths and range, the filter keys under mask/, `env_args`) and as
its `SequenceDataset` does (demos sorted by index, `num_samples` per demo, each
`obs/<key>` as (N, k), the demo names of a filter key). `get_dataset_info.py` itself was run
by hand on such an export (it needs only h5py; see commit f6ce404's message)."""

from __future__ import annotations

import json
from pathlib import Path

import h5py
import numpy as np
import pytest
from typer.testing import CliRunner

from unsnap.cli import _mount_subapps, app

SEEDS = (1, 2)
RATE_HZ = 20.0
CAMERA = "overview"  # the cell's simulated camera, 128x96 colour + depth
H, W = 96, 128
LOST_HAND_MASK = "hand_T_world_target_valid"  # False where the hand was lost (no NaN)


def _invoke(*args: str) -> str:
    _mount_subapps()  # `export` is mounted by `unsnap`'s main(); `demo` is on `app` itself
    r = CliRunner().invoke(app, list(args), env={"COLUMNS": "200"})
    assert r.exception is None or isinstance(r.exception, SystemExit), r.output
    assert r.exit_code == 0, r.output
    assert "Traceback" not in r.output
    return r.output


@pytest.fixture(scope="module")
def exported(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two real demos (the single-arm `comparison` method: its right arm does the whole
    disassembly in ~6 s of simulated time) recorded with the camera at 10 Hz and exported
    at 20 Hz as the right arm's ee_delta actions; the output folder."""
    root = tmp_path_factory.mktemp("recorded")
    for seed in SEEDS:
        _invoke(
            "demo", "--headless", "--method", "comparison", "--seed", str(seed),
            "--record", str(root / "runs" / f"demo{seed}"), "--camera-rate", "10",
        )  # fmt: skip
    out = root / "ds"
    _invoke(
        "export", str(root / "runs"), "--format", "robomimic", "--rate", f"{RATE_HZ:g}",
        "--action-space", "ee_delta", "--arm", "right", "--out", str(out),
    )  # fmt: skip
    return out


@pytest.mark.slow
def test_two_recorded_demos_at_20_hz_ee_delta_read_as_robomimic_reads_them(exported):
    with h5py.File(exported / "demos.hdf5", "r") as f:
        # get_dataset_info.py: the demos, their lengths, the filter keys, the env metadata.
        demos = sorted(f["data"].keys(), key=lambda d: int(d[5:]))
        assert demos == ["demo_0", "demo_1"]
        lengths = [f[f"data/{d}/actions"].shape[0] for d in demos]
        assert f["data"].attrs["total"] == sum(lengths)
        assert isinstance(json.loads(f["data"].attrs["env_args"]), dict)
        filters = {k: sorted(x.decode() for x in f[f"mask/{k}"][()]) for k in f["mask"]}
        assert filters["success"] == demos, filters  # both ran to the part's release
        everything = np.concatenate([f[f"data/{d}/actions"][()] for d in demos])
        # get_dataset_info.py refuses actions outside [-1, 1] (rotations' 6D included).
        assert everything.min() >= -1.0 and everything.max() <= 1.0
        # ee_delta of one arm: position change (3) + 6D rotation change (6) + gripper (1),
        # and every one of the 10 dimensions moves over the demos.
        assert everything.shape == (sum(lengths), 10)
        std = everything.std(axis=0)
        assert (std > 0).all(), f"constant action dimensions: {np.flatnonzero(std == 0)}"

        # SequenceDataset: per demo, num_samples, actions and every obs key with N rows.
        for d, n in zip(demos, lengths, strict=True):
            g = f[f"data/{d}"]
            assert g.attrs["num_samples"] == n
            meta = json.loads(g.attrs["meta"])
            assert meta["period_s"] == pytest.approx(1 / RATE_HZ)
            # 20 Hz over a run of several seconds, not the 500 Hz control rate.
            assert n == int(np.floor(meta["duration_s"] * RATE_HZ + 1e-6)) + 1
            assert g["actions"].shape == (n, 10)
            for key in ("rewards", "dones", "timestamps"):
                assert g[key].shape[0] == n, key
            np.testing.assert_allclose(np.diff(g["timestamps"][()]), 1 / RATE_HZ, atol=1e-9)
            obs = g["obs"]
            images = {f"{CAMERA}_image", f"{CAMERA}_depth"}
            assert images <= set(obs)
            for key in set(obs) - images:
                x = obs[key][()]
                assert x.ndim == 2 and x.shape[0] == n, (key, x.shape)
                assert x.dtype == np.bool_ or np.isfinite(x).all(), key  # no NaN for a lost hand
            img = obs[f"{CAMERA}_image"][()]
            assert img.shape == (n, H, W, 3) and img.dtype == np.uint8
            assert img.std() > 5  # a rendered scene, not a blank buffer
            assert obs[f"{CAMERA}_depth"].shape == (n, H, W, 1)
            # The lost hand is a boolean mask, not NaN: the simulated operator's hand is
            # acquired after the first samples, then tracked.
            valid = obs[LOST_HAND_MASK][()]
            assert valid.dtype == np.bool_ and valid.shape == (n, 1)
            assert not valid[0, 0] and valid.mean() > 0.5, valid.ravel().astype(int)


@pytest.mark.slow
def test_the_export_of_recorded_demos_passes_its_own_check(exported):
    out = _invoke("export", "--check", str(exported))
    assert "every check passed" in out
    assert (exported / "stats.json").is_file()
