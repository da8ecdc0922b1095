"""`Session.pause` / `resume` (the Pause of a driver paced by the wall clock: `unsnap teleop`,
`unsnap controller`): session time stops, the arms hold, the Ticks say paused and nothing is
recorded; on Resume the time goes on from where it stopped and the hand is re-anchored
where the arm holds, so a hand moved meanwhile moves nothing. An e-stop still ends a paused
session. (The hardware's pause: tests/teleop/test_hardware_session.py.)"""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.session_config import SessionConfig
from unsnap.teleop.view import HandCommand


class _Shifted:
    """An operator source whose hand is moved by `offset` [m] (world) from when it is set."""

    def __init__(self, inner):
        self.inner = inner
        self.offset = np.zeros(3)

    def act(self, view):
        cmd = self.inner.act(view)
        if not cmd.valid:
            return cmd
        T = cmd.T_world_target.copy()
        T[:3, 3] += self.offset
        return HandCommand(cmd.t, T, cmd.grip_closed, arm=cmd.arm)


@pytest.fixture
def session():
    s = build_session(SessionConfig(timeout=25.0), seed=1, record=True)
    s.operator = _Shifted(s.operator)
    return s


def test_a_paused_session_stands_still_and_goes_on_from_there(session) -> None:
    s = session
    for _ in range(150):  # the fixation arm is reaching
        before_tick = s.tick()
    assert s.phase is Phase.FIXATION_APPROACH
    s.pause()
    assert s.paused
    t, q = s.t, s.cell.data.qpos.copy()
    recorded = s.recorder.episode({}).n
    ticks = [s.tick() for _ in range(25)]
    assert all(tk is not None and tk.paused and tk.t == t for tk in ticks)
    assert s.t == t
    np.testing.assert_array_equal(s.cell.data.qpos, q)  # the simulator is not stepped
    assert s.recorder.episode({}).n == recorded  # nothing recorded while paused
    arm = s.config.fixation_arm
    held = ticks[-1].arms[arm].command
    assert held is not None

    # The hand moves 0.2 m meanwhile; on resume the clutch pairs it with the target the
    # hand had set when the pause began: the 0.2 m move moves nothing, and the arm goes on
    # toward the same target (not toward its held command, which lags the reaching hand).
    assert before_tick is not None
    before = before_tick.hand_target
    assert before is not None
    lag = float(np.linalg.norm(before[:3, 3] - held.T_world_cmd[:3, 3]))
    assert lag > 0.005  # [m] mid-reach: the command lags the hand's target
    s.operator.offset = np.array([0.2, 0.0, 0.0])
    s.resume()
    first = s.tick()
    assert first is not None and not first.paused and first.t == t
    assert first.hand_target is not None
    np.testing.assert_allclose(first.hand_target[:3, 3], before[:3, 3], atol=1e-9)
    for _ in range(50):
        last = s.tick()
    assert last is not None and last.t > t and not last.paused
    assert s.recorder.episode({}).n > recorded
    assert s.phase is Phase.FIXATION_APPROACH or s.phase is Phase.FIXATION_GRASP


def test_a_pause_mid_reach_changes_nothing_of_the_operators_motion() -> None:
    """Paused mid-reach and resumed, the session goes on as if it had not been paused: the
    same fixation grasp, the cover released (with the simulated operator, which holds its
    hand still while paused). Re-anchoring at the arm's lagging command instead left every
    later target offset by the lag (a remote station's session wandered for 30 s and broke
    the mount against the housing)."""
    s = build_session(SessionConfig(timeout=25.0), seed=1)
    for _ in range(780):  # 1.56 s: the fixation arm reaching fast
        s.tick()
    assert s.phase is Phase.FIXATION_APPROACH
    s.pause()
    for _ in range(100):
        s.tick()
    s.resume()
    r = s.run()
    assert r.success, r.failure
    assert r.phase_log.time_of(Phase.FIXATION_GRASP) < 6.0


def test_an_estop_ends_a_paused_session(session) -> None:
    s = session
    for _ in range(20):
        s.tick()
    s.pause()
    s.tick()
    s.estop()
    tick = s.tick()
    assert tick is not None and tick.phase is Phase.FAILED and not tick.paused
    assert s.log.failure is Failure.ESTOP and not s.paused
