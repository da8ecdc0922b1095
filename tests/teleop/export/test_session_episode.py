"""What a real (short) session records exports and reloads: the observations (N, k) and
finite, the lost hand masked, and at 20 Hz with ee_delta actions (N, 10) per arm."""

import h5py
import numpy as np
import pytest

from unsnap.teleop.export import ActionSpace, export_episodes
from unsnap.teleop.export.layout import flat_name
from unsnap.teleop.recorder import load_episode


@pytest.mark.slow
def test_a_recorded_session_exports_and_reloads(tmp_path):
    from unsnap.teleop.build import build_session

    s = build_session(seed=0, record=True)
    result = s.run(max_ticks=300)  # 0.6 s of the fixation approach
    assert s.recorder is not None
    path = s.recorder.save(tmp_path / "ep", {**s.record_meta(), **result.summary()})
    out = tmp_path / "ds"
    export_episodes([path], out=out)
    ep = load_episode(path)
    with h5py.File(out / "demos.hdf5", "r") as f:
        g = f["data/demo_0"]
        assert g.attrs["num_samples"] == ep.n > 10
        for k, v in ep.series.items():
            if k.startswith("obs/") and not k.rsplit("/", 1)[-1].startswith("T_"):
                np.testing.assert_array_equal(g["obs"][flat_name(k)][()], v.reshape(ep.n, -1))
        for o in g["obs"].values():
            assert o.ndim == 2 and o.shape[0] == ep.n and np.all(np.isfinite(o[()]))
        assert g["obs/hand_T_world_target_valid"].dtype == np.bool_
        assert g["actions"].shape[0] == ep.n and g["states"].shape[0] == ep.n

    out20 = tmp_path / "ds20"
    arm = ep.meta["arms"][0]
    export_episodes([path], out=out20, rate=20.0, action_space=ActionSpace("ee_delta", arms=(arm,)))
    with h5py.File(out20 / "demos.hdf5", "r") as f:
        g = f["data/demo_0"]
        n = g.attrs["num_samples"]
        assert n == int(np.floor((ep.series["t"][-1] - ep.series["t"][0]) * 20 + 1e-6)) + 1
        assert g["actions"].shape == (n, 10)
        np.testing.assert_allclose(np.diff(g["timestamps"][()]), 0.05)
