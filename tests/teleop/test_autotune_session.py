"""The autotune session: the pulling arm's admittance gains come from the impedance tuner
and are recorded every tick; the fixed-gain methods record none."""

import numpy as np
import pytest

from unsnap.control.impedance_tuner import target_gains
from unsnap.teleop.build import EPISODE_UNITS, build_session
from unsnap.teleop.phases import Phase
from unsnap.teleop.session_config import SessionConfig
from unsnap.viz.hud import arm_text
from unsnap.viz.tick_frames import TickFrames


@pytest.mark.slow
def test_autotune_records_the_tuned_gains_and_the_budget_per_tick():
    s = build_session(SessionConfig(autotune=True, timeout=30.0), seed=1, record=True)
    assert s.controllers["right"].tuner is not None and s.controllers["left"].tuner is None
    # what the viewer shows of the pull's Ticks
    frames = TickFrames(target_part="front_cover", force_limit=150.0, torque_limit=15.0)
    shown = []
    s.subscribe(lambda tk: shown.append(frames.frame(tk)) if tk.phase is Phase.PULL else None)
    r = s.run()
    assert r.success, r.phase_log.transitions[-1]
    ep = s.recorder.episode({})
    G = ep.series["action/right/admittance_gains"]  # (n, 3, 6): M, D, K per axis
    budget = ep.series["action/right/force_budget"]
    frame = ep.series["action/right/admittance_frame"]
    assert G.shape == (ep.n, 3, 6) and frame.shape == (ep.n, 3, 3)
    assert "action/left/admittance_gains" not in ep.series
    for key in ("admittance_gains", "admittance_frame", "force_budget"):
        assert f"action/{{arm}}/{key}" in EPISODE_UNITS
    phase = ep.series["obs/phase"].astype(int)
    pull = phase == list(Phase).index(Phase.PULL)
    # the budget of the built-in cover: min(0.6 x 150 N, 1.5 x the predicted release force)
    predicted = s.affordances["front_cover"].peak_force
    assert budget[pull] == pytest.approx(min(90.0, 1.5 * predicted))
    # by the release: K = budget / lead along (across_ratio 1: the same across), and M, D
    # the closed forms of the stiffness the tuner measured in the first millimetres
    tuner = s.controllers["right"].tuner
    K = G[pull][-1][2]
    assert K[0] == K[1] == K[2] == pytest.approx(budget[pull][-1] / tuner.config.lead)
    assert tuner.estimated
    want = target_gains(
        budget=float(budget[pull][-1]),
        stiffness_along=tuner.estimate[0],
        stiffness_across=tuner.estimate[1],
        base=s.controllers["right"].config.admittance,
        config=tuner.config,
    )
    np.testing.assert_allclose(G[pull][-1], want.as_array(), rtol=1e-9)
    # the hooks resist the pull along the release direction more than across it
    assert tuner.estimate[0] > tuner.estimate[1]
    # the viewer shows the pulling arm's K and budget as the tuner has them, none for the
    # locked fixing arm
    arms = {a.name: a for a in shown[-1].arms}
    assert arms["right"].force_budget == pytest.approx(budget[pull][-1])
    np.testing.assert_allclose(arms["right"].stiffness, K[:3])
    assert arms["left"].stiffness is None and arms["left"].force_budget is None
    assert f"budget {budget[pull][-1]:.0f} N" in arm_text(arms["right"])
    # the gains moved within the rate limit, tick to tick
    ratio = np.abs(np.log(G[pull][1:] / G[pull][:-1]))
    rate = s.controllers["right"].tuner.config.rate
    assert ratio.max() <= rate * s.backend.control_period + 1e-12


@pytest.mark.slow
def test_fixed_gain_sessions_record_no_gains():
    s = build_session(SessionConfig(), seed=1, record=True)
    s.run(max_ticks=5)
    assert not any("admittance" in k for k in s.recorder.episode({}).series)
