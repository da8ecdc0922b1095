"""The recorder is a Tick subscriber: every sample of a session's episode is the sample of
one of the Ticks the session published (nothing read from the session or the simulator
besides), at the recorder's period; a Tick from over the link cannot be recorded."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.geometry.se3 import matrix_to_quat
from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Phase
from unsnap.teleop.session_config import SessionConfig
from unsnap.teleop.tick import Tick
from unsnap.teleop.tick_recorder import TickRecorder, tick_sample


def test_every_recorded_sample_is_the_sample_of_a_published_tick() -> None:
    s = build_session(SessionConfig(timeout=25.0), seed=1, record=True)
    assert s.recorder is not None
    assert isinstance(s.subscribers[0], TickRecorder)  # first: it sees every Tick
    ticks: list[Tick] = []
    s.subscribe(ticks.append)
    s.run(max_ticks=400)  # under way: the fixation arm reaches, the gripper pre-shapes
    ep = s.recorder.episode({})
    by_t = {tk.t: tk for tk in ticks}
    assert ep.n >= 40 and len(ticks) == 400
    period = s.recorder.period
    np.testing.assert_allclose(np.diff(ep.series["t"]), period, atol=1e-6)
    for i, t in enumerate(ep.series["t"]):
        tick = by_t[float(t)]
        want = tick_sample(tick)
        assert set(want) | {"t"} == set(ep.series)
        for k, v in want.items():
            np.testing.assert_array_equal(ep.series[k][i], np.asarray(v, float), err_msg=k)
    # what the samples say is what the cell did at the tick's start
    last = by_t[float(ep.series["t"][-1])]
    arm = s.config.fixation_arm
    np.testing.assert_array_equal(ep.series[f"obs/{arm}/q"][-1], last.arms[arm].q)
    assert last.truth is not None
    T = last.truth.part_poses["front_cover"]
    np.testing.assert_array_equal(
        ep.series["truth/front_cover/pose"][-1],
        np.concatenate([T[:3, 3], matrix_to_quat(T[:3, :3])]),
    )
    assert ep.series["obs/phase"][-1] == list(Phase).index(last.phase)


def test_a_tick_from_over_the_link_is_not_recorded() -> None:
    s = build_session(SessionConfig(timeout=25.0), seed=1)
    tick = s.tick()
    assert tick is not None
    arm = s.config.fixation_arm
    remote = tick._replace(
        arms={**tick.arms, arm: tick.arms[arm]._replace(command=None, dq=None)}, truth=None
    )
    with pytest.raises(ValueError, match=arm):
        tick_sample(remote)
