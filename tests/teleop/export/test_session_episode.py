"""What a real (short) session records exports and reloads unchanged."""

import h5py
import numpy as np
import pytest

from unsnap.teleop.export import export_episodes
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
            if k.startswith("obs/"):
                np.testing.assert_array_equal(g["obs"][flat_name(k)][()], v)
        assert g["actions"].shape[0] == ep.n and g["states"].shape[0] == ep.n
