"""The operator station's session controls, over the link like its E-STOP (estop.py): the
station's page sends a `CONTROL` message on `<namespace>/control` (only the operators may
put there: `credentials.command_acl`) with the state the operator asks for: paused or
running, and the impedance the sliders give (None: not touched). The controller's
`ControlListener`, a session subscriber, brings the session to it at the end of the tick it
sees it in: `Session.pause` / `resume` (session time stops, every arm keeps being commanded
to hold) and `teleop.impedance.apply_impedance` (clamped to the tested range, kept in
`changes` for the episode's metadata, noted). A state, not a command, travels: a message
lost or repeated changes nothing, the newest one is what the operator wants.

Which controls the controller handles travels the other way, in its TICKs (tick_feed.py:
`controls`, `tuned_arm`), so the station's page shows only those.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from unsnap.teleop.impedance import (
    IMPEDANCE_RANGE,
    ImpedanceChange,
    ImpedanceParams,
    apply_impedance,
)
from unsnap.teleop.transport.bus import Bus
from unsnap.teleop.transport.channels import Inbox, Received
from unsnap.teleop.transport.codec import bool_in, get, number_in, number_out
from unsnap.teleop.transport.config import TOPIC_CONTROL, topic_key
from unsnap.teleop.transport.errors import MessageError
from unsnap.teleop.transport.schema import Schema

# The controls a controller may offer the station (the viewer's control groups' names).
PAUSE, IMPEDANCE = "pause", "impedance"


@dataclass(frozen=True)
class ControlRequest:
    """What the operator at the station asks for, at session time `t` [s] of the last Tick
    the station drew: `paused` or running, and the admittance `impedance` (None: as the
    controller runs it)."""

    t: float
    paused: bool = False
    impedance: ImpedanceParams | None = None


_CT = "unsnap.control"


def _out(c: ControlRequest) -> dict[str, Any]:
    imp = c.impedance
    return {
        "t": number_out(c.t, field="t", schema=_CT),
        "paused": bool(c.paused),
        "impedance": None
        if imp is None
        else {
            k: number_out(getattr(imp, k), field=f"impedance.{k}", schema=_CT)
            for k in IMPEDANCE_RANGE
        },
    }


def _in(body: dict[str, Any], version: int) -> ControlRequest:
    raw = get(body, "impedance", schema=_CT)
    imp = None
    if raw is not None:
        if not isinstance(raw, Mapping):
            raise MessageError("expected an object or null", schema=_CT, field="impedance")
        try:
            imp = ImpedanceParams(**{k: number_in(raw, k, schema=_CT) for k in IMPEDANCE_RANGE})
        except ValueError as e:  # a non-positive gain
            raise MessageError(str(e), schema=_CT, field="impedance") from None
    return ControlRequest(
        number_in(body, "t", schema=_CT), bool_in(body, "paused", schema=_CT), imp
    )


CONTROL: Schema[ControlRequest] = Schema(_CT, 1, _out, _in)


class ControlListener:
    """Subscribe it to the controller's session (`session.subscribe(ControlListener(bus,
    ns, session, tunable=...))`): the newest CONTROL message pauses or resumes `session`
    and, when `tunable`, gives its pulling arm the asked impedance; `changes` keeps every
    impedance change applied, `requests` counts what arrived."""

    def __init__(self, bus: Bus, namespace: str, session: Any, *, tunable: bool):
        self.inbox: Inbox[ControlRequest] = Inbox(bus, topic_key(namespace, TOPIC_CONTROL), CONTROL)
        self.session = session
        self.tunable = tunable
        self.changes: list[ImpedanceChange] = []
        self._seen: Received[ControlRequest] | None = None
        self._impedance: ImpedanceParams | None = None

    @property
    def requests(self) -> int:
        return self.inbox.count

    @property
    def controls(self) -> tuple[str, ...]:
        """The controls this listener handles (what the station's page may show)."""
        return (PAUSE, IMPEDANCE) if self.tunable else (PAUSE,)

    def __call__(self, tick: Any) -> None:
        got = self.inbox.latest()
        if got is None or got is self._seen:
            return
        self._seen = got
        s = self.session
        if tick.phase.terminal:
            return
        want = got.value
        if want.paused and not s.paused:
            s.pause()
            s.notes.append(f"t={tick.t:.3f} s: paused from the operator station")
        elif not want.paused and s.paused:
            s.resume()
            s.notes.append(f"t={tick.t:.3f} s: resumed from the operator station")
        imp = want.impedance
        if self.tunable and imp is not None and imp != self._impedance:
            self._impedance = imp
            change = apply_impedance(s, imp)
            self.changes.append(change)
            clamped = f" ({'; '.join(change.notes)})" if change.notes else ""
            s.notes.append(
                f"t={change.t:.3f} s: {change.arm} impedance from the operator station: "
                f"K {change.stiffness[0]:.0f} N/m, D {change.damping[0]:.0f} N s/m, "
                f"M {change.mass[0]:.1f} kg{clamped}"
            )
