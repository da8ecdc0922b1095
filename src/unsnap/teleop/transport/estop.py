"""E-STOP from the operator station: the station's page sends an `ESTOP` message on
`<namespace>/estop` (only the operators may put there: `credentials.command_acl`), and the
controller's `EStopListener`, a session subscriber, e-stops the session at the end of the
tick it sees it in (every arm holds; the session fails as "operator e-stop").

The message is sent a few times (zenoh over TCP is reliable; the repeats cover a station
that reconnects); the controller acts on the first and counts the rest.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from unsnap.teleop.transport.bus import Bus
from unsnap.teleop.transport.channels import Inbox, Received
from unsnap.teleop.transport.codec import number_in, number_out, str_in
from unsnap.teleop.transport.config import TOPIC_ESTOP, topic_key
from unsnap.teleop.transport.schema import Schema


@dataclass(frozen=True)
class EStopRequest:
    """An operator's E-STOP at session time `t` [s] (of the last Tick the station drew), and
    why ("operator station E-STOP")."""

    t: float
    reason: str = "operator station E-STOP"


_ES = "unsnap.estop"


def _out(e: EStopRequest) -> dict[str, Any]:
    return {"t": number_out(e.t, field="t", schema=_ES), "reason": str(e.reason)}


def _in(body: dict[str, Any], version: int) -> EStopRequest:
    return EStopRequest(number_in(body, "t", schema=_ES), str_in(body, "reason", schema=_ES))


ESTOP: Schema[EStopRequest] = Schema(_ES, 1, _out, _in)


class EStopListener:
    """Subscribe it to the controller's session (`session.subscribe(EStopListener(bus, ns,
    session))`): the first ESTOP that arrives e-stops `session` and adds a note with the
    station's reason and time; `requests` counts what arrived."""

    def __init__(self, bus: Bus, namespace: str, session: Any):
        self.inbox: Inbox[EStopRequest] = Inbox(bus, topic_key(namespace, TOPIC_ESTOP), ESTOP)
        self.session = session
        self._seen: Received[EStopRequest] | None = None
        self.stopped = False

    @property
    def requests(self) -> int:
        return self.inbox.count

    def __call__(self, tick: Any) -> None:
        got = self.inbox.latest()
        if got is None or got is self._seen:
            return
        self._seen = got
        if self.stopped or tick.phase.terminal:
            return
        self.stopped = True
        self.session.notes.append(
            f"t={tick.t:.3f} s: {got.value.reason} (sent at t={got.value.t:.3f} s)"
        )
        self.session.estop()
