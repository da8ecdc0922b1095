"""The controller side of the two-machine link: `RemoteOperator` is an operator source
(`act(view) -> HandCommand`) whose hand lives on another process or machine.

Each `act` publishes the view (at the view rate), paces session time to the wall clock, and
returns the newest hand command if it is fresh, else a hold (`T_world_target` None, grip kept)
so the robot stands still. A lost stream that comes back counts as resumed only after it
has stayed fresh for the debounce (`FreshnessConfig.resume_after`, `resume_messages`); the
hand is then re-anchored to the pose the arm was held at and its motion ramped in
(`reanchor.ResumeAnchor`), so the arm neither jumps nor lurches. Every loss and recovery is
logged in `events` with the session time.

Pacing: session time is held back to the wall clock (`RealTimePacer`), never ahead; when the
simulation is slower than real time (a loaded machine) it simply runs behind. The operator
side acts on the views' session time, so its motion stays consistent with the simulation;
staleness (`max_age`) is judged on the wall clock (what a cut link does), the lag of a
command behind its view (`max_lag`) and the debounce and ramp on session time.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable
from typing import Any

import numpy as np

from unsnap.errors import check_range
from unsnap.teleop.pacing import RealTimePacer
from unsnap.teleop.transport.bus import Bus
from unsnap.teleop.transport.channels import Inbox, Received
from unsnap.teleop.transport.config import TOPIC_HAND, FreshnessConfig, topic_key
from unsnap.teleop.transport.errors import PeerUnreachableError
from unsnap.teleop.transport.feed import ControllerFeed
from unsnap.teleop.transport.freshness import CommandGate, HoldReason, LinkEvent
from unsnap.teleop.transport.messages import HAND_COMMAND
from unsnap.teleop.transport.reanchor import ResumeAnchor
from unsnap.teleop.view import HandCommand, OperatorView


class RemoteOperator:
    """An operator source whose commands arrive over `bus`.

    bus: a `ZenohBus` (or `MemoryBus` in one process).
    namespace: the topics' key prefix; both sides must use the same.
    freshness: when the stream counts as stale (see `FreshnessConfig`).
    view_rate [Hz]: views published per second of session time.
    realtime: pace session time to the wall clock (a remote operator lives in real time);
        off only for tests that drive the clock themselves.
    pace: session seconds per second of wall time (1: real time; below 1: slow motion,
        e.g. so that a viewer on a slow machine keeps up).
    wait_first [s]: if given, the first `act` keeps publishing its view until an operator
        answers, and raises `PeerUnreachableError` after this long; the session then starts
        only once someone is linked (and with a view the session built itself, so the
        operator's hand starts from where the grippers really are).
    """

    def __init__(
        self,
        bus: Bus,
        *,
        namespace: str = "unsnap/cell0",
        freshness: FreshnessConfig | None = None,
        view_rate: float = 60.0,
        realtime: bool = True,
        clock: Callable[[], float] = time.monotonic,
        wait_first: float | None = None,
        pace: float = 1.0,
    ):
        self.pace = check_range(pace, field="pace", low=0.01, high=1.0)
        self._clock = clock
        self._wait_first = wait_first
        self.feed = ControllerFeed(bus, namespace, view_rate=view_rate, clock=clock)
        self.commands: Inbox[HandCommand] = Inbox(
            bus, topic_key(namespace, TOPIC_HAND), HAND_COMMAND, clock=clock
        )
        self.gate = CommandGate(freshness or FreshnessConfig())
        self.anchor = ResumeAnchor(self.gate.config.resume_ramp)
        self.pacer = RealTimePacer(clock=clock) if realtime else None
        self.round_trips: deque[float] = deque(maxlen=2000)  # [s]
        self._seen: Received[HandCommand] | None = None
        self.last_view: OperatorView | None = None
        self._held_at = -1e18  # [s] wall clock of the last view sent while paused

    def act(self, view: OperatorView) -> HandCommand:
        if self._wait_first is not None:
            timeout, self._wait_first = self._wait_first, None
            self.await_operator(view, timeout)
        if self.pacer is not None:
            self.pacer.wait(view.t / self.pace)
        self.last_view = view
        self.feed.publish_view(view)
        latest = self.commands.latest()
        self._note_round_trip(latest)
        cmd, _ = self.gate.judge(view, latest, self._clock())
        return self.anchor.apply(cmd, view.t, self.gate.resumed)

    def hold(self, view: OperatorView) -> None:
        """The session is paused (`Session.pause`: session time stands still): send `view`
        again at the view rate of wall time, so the station keeps answering and the link
        stays fresh, and start the pacing again on resume (the pause is not caught up on)."""
        if self.pacer is not None:
            self.pacer.restart()
        now = self._clock()
        if now - self._held_at >= self.feed.view_period:
            self._held_at = now
            self.feed.publish_view(view, force=True)

    def _note_round_trip(self, latest: Received[HandCommand] | None) -> None:
        if latest is None or latest is self._seen:
            return
        self._seen = latest
        sent = self.feed.views.sent_at(latest.envelope.reply_to)
        if sent is not None:
            self.round_trips.append(latest.arrived - sent)

    def await_operator(self, view: OperatorView, timeout: float) -> None:
        """`wait_for_operator`, raising `PeerUnreachableError` when no operator came."""
        if not self.wait_for_operator(view, timeout):
            raise PeerUnreachableError(
                f"no operator sent hand commands on {self.commands.key} within "
                f"{timeout:g} s; start `unsnap operator` linked to this side"
            )

    def wait_for_operator(self, view: OperatorView, timeout: float) -> bool:
        """Publish `view` until a fresh command arrives or `timeout` [s] passes; True if one
        came. (`wait_first` does this with the session's first view.)"""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            self.feed.publish_view(view, force=True)
            got = self.commands.wait_newer(None, min(self.feed.view_period, 0.05))
            if got is not None and self._clock() - got.arrived <= self.gate.config.max_age:
                return True
        return False

    @property
    def holding(self) -> bool:
        """True while the last `act` returned a hold for a stale, lost or absent stream."""
        return self.gate.holding

    @property
    def hold_reason(self) -> HoldReason | None:
        return self.gate.reason

    @property
    def events(self) -> list[LinkEvent]:
        return self.gate.events

    def report(self) -> dict[str, Any]:
        """Counts and timings of the link so far (JSON-safe)."""
        rtt = np.asarray(self.round_trips) * 1000.0
        stats = (
            {
                "n": int(rtt.size),
                "median_ms": float(np.median(rtt)),
                "p95_ms": float(np.percentile(rtt, 95)),
                "max_ms": float(rtt.max()),
            }
            if rtt.size
            else {"n": 0}
        )
        return {
            "views_sent": self.feed.views.seq + 1,
            "commands_received": self.commands.count,
            "commands_rejected": self.commands.rejected,
            "last_rejection": self.commands.last_error,
            "held_for_stale_s": self.gate.held_s,
            "holding": self.holding,
            "hold_reason": None if self.gate.reason is None else self.gate.reason.value,
            "events": [
                {"t": e.t, "kind": e.kind, "reason": e.reason, "age_s": e.age} for e in self.events
            ],
            "resumes": [
                {
                    "t": r.t,
                    "arm": r.arm,
                    "hand_to_held_m": float(np.linalg.norm(r.T_hand[:3, 3] - r.T_held[:3, 3])),
                }
                for r in self.anchor.resumes
            ],
            "round_trip": stats,
            "pacing_lag_s": 0.0 if self.pacer is None else self.pacer.lag,
        }
