"""The operator side of the two-machine link: `OperatorStation` subscribes to the controller's
views, asks a local operator source (`SimulatedOperator`, later a camera hand tracker: any
object with `act(view) -> HandCommand`) for a command on each new view, and publishes it.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

from unsnap.errors import check_range
from unsnap.teleop.transport.bus import Bus
from unsnap.teleop.transport.channels import Inbox, Outbox, Received
from unsnap.teleop.transport.config import TOPIC_HAND, TOPIC_VIEW, topic_key
from unsnap.teleop.transport.errors import PeerUnreachableError
from unsnap.teleop.transport.messages import HAND_COMMAND, OPERATOR_VIEW
from unsnap.teleop.view import HandCommand, OperatorView


class OperatorSource(Protocol):
    def act(self, view: OperatorView) -> HandCommand: ...


@dataclass(frozen=True)
class StationReport:
    """How a station run ended: `ended` is "done", "failed" (the session's phases), "controller
    lost" (no view for `lost_timeout`), or "stopped"."""

    ended: str
    views: int
    commands: int
    rejected: int
    last_phase: str
    duration_s: float


class OperatorStation:
    def __init__(
        self,
        bus: Bus,
        source: OperatorSource,
        *,
        namespace: str = "unsnap/cell0",
        clock: Callable[[], float] = time.monotonic,
    ):
        self.source = source
        self.namespace = namespace
        self.views: Inbox[OperatorView] = Inbox(
            bus, topic_key(namespace, TOPIC_VIEW), OPERATOR_VIEW, clock=clock
        )
        self.commands: Outbox[HandCommand] = Outbox(
            bus, topic_key(namespace, TOPIC_HAND), HAND_COMMAND, clock=clock
        )
        self._last: Received[OperatorView] | None = None

    def step(self, timeout: float) -> Received[OperatorView] | None:
        """Wait up to `timeout` [s] for a view newer than the last answered; answer it.
        Returns the view answered, or None on timeout."""
        got = self.views.wait_newer(self._last, timeout)
        if got is None:
            return None
        self._last = got
        cmd = self.source.act(got.value)
        self.commands.send(cmd, reply_to=got.envelope.seq)
        return got

    def run(
        self,
        *,
        first_view_timeout: float = 10.0,
        lost_timeout: float = 2.0,
        stop: threading.Event | None = None,
        max_duration: float | None = None,
    ) -> StationReport:
        """Answer views until the session ends (a terminal phase), the controller goes quiet
        for `lost_timeout` [s], `stop` is set, or `max_duration` [s] passes.

        Raises `PeerUnreachableError` when no view arrives within `first_view_timeout` [s].
        """
        check_range(first_view_timeout, field="first_view_timeout", low=0.0, high=3600.0, unit="s")
        check_range(lost_timeout, field="lost_timeout", low=0.01, high=3600.0, unit="s")
        t0 = time.monotonic()
        ended = "stopped"
        waited_since = t0
        while True:
            if stop is not None and stop.is_set():
                break
            if max_duration is not None and time.monotonic() - t0 >= max_duration:
                break
            got = self.step(0.05)
            now = time.monotonic()
            if got is None:
                if self._last is None and now - t0 > first_view_timeout:
                    raise PeerUnreachableError(
                        f"no view from the controller on {self.views.key} within "
                        f"{first_view_timeout:g} s; is `unsnap controller` running, linked to "
                        "this side, with the same namespace?"
                    )
                if self._last is not None and now - waited_since > lost_timeout:
                    ended = "controller lost"
                    break
                continue
            waited_since = now
            if got.value.phase.terminal:
                ended = got.value.phase.name.lower()
                break
        return StationReport(
            ended=ended,
            views=self.views.count,
            commands=self.commands.seq + 1,
            rejected=self.views.rejected,
            last_phase="" if self._last is None else self._last.value.phase.value,
            duration_s=time.monotonic() - t0,
        )
