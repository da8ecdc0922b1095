"""The controller's remote operator source over an in-process bus with a fake clock: fresh
commands drive the robot, stale or lost ones make it hold (grip kept), fresh ones resume."""

import numpy as np
import pytest

from unsnap.teleop.pacing import RealTimePacer
from unsnap.teleop.phases import Phase
from unsnap.teleop.transport.bus import MemoryBus
from unsnap.teleop.transport.channels import Inbox, Outbox
from unsnap.teleop.transport.config import FreshnessConfig
from unsnap.teleop.transport.freshness import HoldReason
from unsnap.teleop.transport.messages import HAND_COMMAND, OPERATOR_VIEW, PHASE
from unsnap.teleop.transport.remote_operator import RemoteOperator
from unsnap.teleop.view import HandCommand

from .helpers import pose, view

NS = "unsnap/test"


class Clock:
    def __init__(self):
        self.now = 100.0

    def __call__(self):
        return self.now


@pytest.fixture
def rig():
    bus, clock = MemoryBus(), Clock()
    remote = RemoteOperator(
        bus,
        namespace=NS,
        freshness=FreshnessConfig(max_age=0.2, max_lag=0.5),
        view_rate=50.0,
        realtime=False,
        clock=clock,
    )
    hand = Outbox(bus, f"{NS}/hand", HAND_COMMAND, clock=clock)
    views = Inbox(bus, f"{NS}/view", OPERATOR_VIEW, clock=clock)
    return bus, clock, remote, hand, views


T = pose(np.random.default_rng(3))


def test_no_operator_yet_means_hold(rig):
    _, _, remote, _, views = rig
    cmd = remote.act(view(0.0))
    assert cmd.T_world_target is None and not cmd.grip_closed and cmd.arm == "right"
    assert remote.holding and remote.hold_reason is HoldReason.NO_OPERATOR
    assert views.latest().value.t == 0.0  # the view went out all the same
    assert remote.events == []


def _send_fresh(remote, hand, clock, t0, n, T_hand, dt=0.02):
    """n new commands at `T_hand`, one per 20 ms tick from session time t0; the outputs."""
    out = []
    for k in range(n):
        t = t0 + dt * k
        hand.send(HandCommand(t, T_hand, True, "right"))
        out.append(remote.act(view(t)))
        clock.now += dt
    return out


def test_fresh_command_passes_through_then_stale_holds_with_grip_then_resumes(rig):
    _, clock, remote, hand, _ = rig
    hand.send(HandCommand(0.0, T, True, "right"))
    cmd = remote.act(view(0.0))
    assert np.array_equal(cmd.T_world_target, T) and cmd.grip_closed
    assert not remote.holding
    # Nothing arrives for longer than max_age on the receiver's clock: hold, grip kept closed.
    clock.now += 0.25
    cmd = remote.act(view(0.25))
    assert cmd.T_world_target is None and cmd.grip_closed and cmd.t == 0.25
    assert remote.hold_reason is HoldReason.LOST
    clock.now += 0.5
    assert remote.act(view(0.75)).T_world_target is None
    # Fresh data comes back (from a hand somewhere else): the robot goes on holding until
    # the stream has been fresh for 0.25 s and 10 commands (debounce)...
    T2 = pose(np.random.default_rng(4))
    out = _send_fresh(remote, hand, clock, 0.76, 14, T2)
    held = [c.T_world_target is None for c in out]
    assert held == [True] * 13 + [False]  # the 14th: 0.26 s and 14 commands after the first
    assert remote.hold_reason is None
    # ...then follows it, re-anchored: the first command is the pose held before the loss.
    assert np.allclose(out[-1].T_world_target, T)
    kinds = [(e.kind, round(e.t, 3)) for e in remote.events]
    assert kinds == [("connected", 0.0), ("lost", 0.25), ("resumed", 1.02)]
    assert remote.events[1].reason == HoldReason.LOST.value
    assert remote.events[1].age == pytest.approx(0.25)
    assert remote.events[2].age == pytest.approx(0.26)  # fresh that long before it counted
    assert remote.report()["held_for_stale_s"] == pytest.approx(1.02 - 0.25)
    (r,) = remote.report()["resumes"]
    assert r["t"] == pytest.approx(1.02)
    assert r["hand_to_held_m"] == pytest.approx(np.linalg.norm(T2[:3, 3] - T[:3, 3]))


def test_a_flapping_stream_does_not_resume_until_it_stays(rig):
    """Bursts of fresh commands shorter than the debounce, with gaps over max_age: one loss,
    the robot held throughout, no resume; the first steady stream resumes it once."""
    _, clock, remote, hand, _ = rig
    _send_fresh(remote, hand, clock, 0.0, 3, T)
    t = 0.06
    for _ in range(3):
        clock.now += 0.3  # a gap longer than max_age
        t += 0.3
        assert remote.act(view(t)).T_world_target is None
        out = _send_fresh(remote, hand, clock, t, 5, T)  # a 0.1 s burst
        t += 0.1
        assert all(c.T_world_target is None for c in out)
    assert [e.kind for e in remote.events] == ["connected", "lost"]
    out = _send_fresh(remote, hand, clock, t, 20, T)
    assert [e.kind for e in remote.events] == ["connected", "lost", "resumed"]
    assert out[-1].T_world_target is not None


def test_commands_answering_old_views_hold(rig):
    _, _, remote, hand, _ = rig
    hand.send(HandCommand(1.0, T, False, "right"))
    assert remote.act(view(1.4)).T_world_target is not None  # lag 0.4 s < 0.5 s
    assert remote.act(view(1.6)).T_world_target is None  # lag 0.6 s
    assert remote.hold_reason is HoldReason.LAGGING


def test_commands_for_the_other_arm_hold(rig):
    _, _, remote, hand, _ = rig
    hand.send(HandCommand(0.0, T, True, "left"))
    assert remote.act(view(0.0, arm="right")).T_world_target is None
    assert remote.hold_reason is HoldReason.OTHER_ARM
    assert remote.act(view(0.0, arm="left")).T_world_target is not None
    # Waiting for the operator to follow an arm switch is not a link fault.
    assert [e.kind for e in remote.events] == ["connected"]
    assert remote.report()["held_for_stale_s"] == 0.0


def test_an_operators_own_hold_passes_through(rig):
    _, _, remote, hand, _ = rig
    hand.send(HandCommand(0.0, None, False, "right"))
    cmd = remote.act(view(0.0))
    assert cmd.T_world_target is None and not remote.holding  # the stream is fine


def test_a_cut_link_holds_and_reconnecting_resumes(rig):
    bus, clock, remote, hand, _ = rig
    for k in range(10):
        t = 0.02 * k
        hand.send(HandCommand(t, T, False, "right"))
        assert remote.act(view(t)).T_world_target is not None
        clock.now += 0.02
    bus.connected = False
    held = []
    for k in range(10, 40):
        t = 0.02 * k
        hand.send(HandCommand(t, T, False, "right"))
        held.append(remote.act(view(t)).T_world_target is None)
        clock.now += 0.02
    # The last command arrived at k=9; it is stale 0.2 s later (k >= 20: t_ = 0.40 s).
    assert held[:10] == [False] * 10 and all(held[11:])
    bus.connected = True
    out = _send_fresh(remote, hand, clock, 0.8, 20, T)
    first = next(i for i, c in enumerate(out) if c.T_world_target is not None)
    assert first == 13 and np.allclose(out[first].T_world_target, T)


def test_views_go_out_at_the_view_rate_and_at_once_on_phase_change(rig):
    bus, _, remote, _, views = rig
    for k in range(100):  # 1 kHz session ticks for 0.1 s
        remote.act(view(k * 0.001, phase=Phase.PULL if k < 55 else Phase.RELEASED))
    # At 0, 20, 40 ms; at once on the phase change at 55 ms; then 75 and 95 ms.
    assert bus.sent[f"{NS}/view"] == 6
    assert views.latest().value.phase is Phase.RELEASED
    assert bus.sent[f"{NS}/phase"] == 2 and bus.sent[f"{NS}/affordances"] == 2


def test_phase_messages_reach_a_viewer(rig):
    bus, _, remote, _, _ = rig
    phases = Inbox(bus, f"{NS}/phase", PHASE)
    remote.act(view(0.0, phase=Phase.FIXATION_APPROACH))
    remote.act(view(0.1, phase=Phase.FIXATION_GRASP))
    assert phases.latest().value.phase is Phase.FIXATION_GRASP and phases.count == 2


def test_round_trips_are_measured_from_reply_to(rig):
    _, clock, remote, hand, views = rig
    remote.act(view(0.0))
    seq = views.latest().envelope.seq
    clock.now += 0.003
    hand.send(HandCommand(0.0, T, False, "right"), reply_to=seq)
    remote.act(view(0.001))
    assert remote.report()["round_trip"]["median_ms"] == pytest.approx(3.0)


def test_rejected_messages_are_counted_and_never_used(rig):
    bus, _, remote, _, _ = rig
    newer = HAND_COMMAND.encode(HandCommand(0.0, T)).replace(b'"version":1', b'"version":9')
    bus.publisher(f"{NS}/hand")(newer)
    bus.publisher(f"{NS}/hand")(b"not json")
    assert remote.act(view(0.0)).T_world_target is None
    rep = remote.report()
    assert rep["commands_rejected"] == 2 and "not a JSON message" in rep["last_rejection"]
    assert remote.commands.latest() is None


def test_duplicates_and_reordering_are_dropped_but_a_restarted_sender_is_accepted(rig):
    bus, clock, remote, hand, _ = rig
    hand.send(HandCommand(0.1, T, False, "right"))
    data_old = HAND_COMMAND.encode(HandCommand(0.0, None), seq=0, sender=hand.sender)
    bus.publisher(f"{NS}/hand")(data_old)
    assert remote.commands.dropped == 1
    assert remote.commands.latest().value.t == 0.1
    restarted = Outbox(bus, f"{NS}/hand", HAND_COMMAND, clock=clock)
    restarted.send(HandCommand(0.05, T, False, "right"))
    assert remote.commands.latest().value.t == 0.05


def test_pacer_sleeps_only_when_ahead_of_the_wall_clock():
    clock = Clock()
    slept = []

    def sleep(s):
        slept.append(s)
        clock.now += s

    p = RealTimePacer(clock=clock, sleep=sleep)
    p.wait(0.0)
    p.wait(0.010)  # 10 ms ahead
    assert slept == [pytest.approx(0.010)]
    clock.now += 0.050
    p.wait(0.020)  # 40 ms behind: no sleep
    assert len(slept) == 1 and p.lag == pytest.approx(0.040)
