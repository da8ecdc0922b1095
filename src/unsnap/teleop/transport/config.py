"""Where the two sides meet: explicit zenoh endpoints, the key namespace, timeouts, and the
staleness limits that make the robot hold.

Peer mode with multicast and gossip scouting off: nothing is discovered, every link is an
endpoint written in the configuration, so the set-up works on networks that block multicast
and never joins a stranger's session. One side listens (by default the controller, on
`tcp/0.0.0.0:7447`), the other connects to it. With `auth` (transport/credentials.py) each
side authenticates the other (zenoh usrpwd) and the controller lets only the operator
publish hand commands (zenoh access control).
"""

from __future__ import annotations

import ipaddress
import json
import re
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from unsnap.errors import ConfigError, check_range

if TYPE_CHECKING:
    from unsnap.teleop.transport.credentials import LinkAuth

DEFAULT_PORT = 7447
_ENDPOINT = re.compile(
    r"^(?P<proto>tcp|udp|tls|quic)/(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.\-]*):(?P<port>\d{1,5})$"
)
_NAMESPACE = re.compile(r"^[A-Za-z0-9_\-.]+(/[A-Za-z0-9_\-.]+)*$")

# Topics under the namespace (zenoh key expressions `<namespace>/<topic>`).
TOPIC_HAND = "hand"  # operator -> controller: HandCommand
TOPIC_VIEW = "view"  # controller -> operator: OperatorView
TOPIC_STATE = "state"  # controller -> viewers: RobotState
TOPIC_PHASE = "phase"  # controller -> viewers: PhaseStatus
TOPIC_AFFORDANCES = "affordances"  # controller -> viewers: Affordances
TOPIC_TICK = "tick"  # controller -> viewers: the session's Ticks, decimated (tick_feed.py)
TOPIC_ESTOP = "estop"  # operator -> controller: the station page's E-STOP (estop.py)
TOPIC_CONTROL = "control"  # operator -> controller: the page's pause and impedance (control.py)


def topic_key(namespace: str, topic: str) -> str:
    """The zenoh key expression of `topic` under `namespace`."""
    return f"{namespace}/{topic}"


def check_endpoint(endpoint: str, *, field: str) -> str:
    """`endpoint` if it reads PROTO/HOST:PORT (tcp, udp, tls, quic; port 1-65535)."""
    m = _ENDPOINT.match(endpoint.strip()) if isinstance(endpoint, str) else None
    if m is None or not 1 <= int(m["port"]) <= 65535:
        raise ConfigError(
            f"{endpoint!r} is not a zenoh endpoint; expected PROTO/HOST:PORT with PROTO one of "
            "tcp, udp, tls, quic and PORT in 1-65535, e.g. tcp/192.168.1.20:7447",
            field=field,
        )
    return endpoint.strip()


def is_loopback(endpoint: str) -> bool:
    """True when `endpoint` (already checked) names this machine only: 127.x.x.x, ::1 or
    localhost. 0.0.0.0 (every interface) is not loopback."""
    m = _ENDPOINT.match(endpoint.strip())
    host = m["host"].strip("[]").lower() if m else ""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:  # a host name: it may resolve anywhere
        return False


@dataclass(frozen=True)
class LinkConfig:
    """One side's zenoh session.

    listen: endpoints this side accepts links on, e.g. ("tcp/0.0.0.0:7447",).
    connect: endpoints of the other side, e.g. ("tcp/192.168.1.20:7447",).
    namespace: key-expression prefix of every topic; two cells on one network use two.
    connect_timeout [s]: how long opening keeps trying the `connect` endpoints before it
        fails with `PeerUnreachableError`.
    auth: this side's credentials (`LinkAuth.load(path)`), or None for an open link.
    """

    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    namespace: str = "unsnap/cell0"
    connect_timeout: float = 5.0
    auth: LinkAuth | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "listen", tuple(self.listen))
        object.__setattr__(self, "connect", tuple(self.connect))
        for i, e in enumerate(self.listen):
            check_endpoint(e, field=f"transport.listen[{i}]")
        for i, e in enumerate(self.connect):
            check_endpoint(e, field=f"transport.connect[{i}]")
        if not self.listen and not self.connect:
            raise ConfigError(
                "give at least one listen or connect endpoint (scouting is off, so a side "
                "with neither can never meet the other)",
                field="transport",
            )
        if not isinstance(self.namespace, str) or not _NAMESPACE.match(self.namespace):
            raise ConfigError(
                f"{self.namespace!r} is not a plain key expression: use letters, digits, "
                "'_', '-', '.' in '/'-separated chunks, no wildcards, e.g. unsnap/cell0",
                field="transport.namespace",
            )
        check_range(
            self.connect_timeout,
            field="transport.connect_timeout",
            low=0.05,
            high=600.0,
            unit="s",
        )

    def key(self, topic: str) -> str:
        return topic_key(self.namespace, topic)

    @property
    def loopback_only(self) -> bool:
        """True when every endpoint is on this machine (nobody else can reach the link)."""
        return all(is_loopback(e) for e in (*self.listen, *self.connect))

    def zenoh_settings(self) -> dict[str, Any]:
        """The zenoh configuration entries (path -> value) this side is opened with."""
        return {
            "mode": "peer",
            "scouting/multicast/enabled": False,
            "scouting/gossip/enabled": False,
            "listen/endpoints": list(self.listen),
            "connect/endpoints": list(self.connect),
            "connect/timeout_ms": round(self.connect_timeout * 1000),
            # Fail opening (rather than return a session with no peer) when nothing answers.
            "connect/exit_on_failure": bool(self.connect),
            "listen/exit_on_failure": True,
            **({} if self.auth is None else self.auth.zenoh_settings(self.namespace)),
        }

    def describe(self) -> str:
        parts = []
        if self.listen:
            parts.append("listening on " + ", ".join(self.listen))
        if self.connect:
            parts.append("connecting to " + ", ".join(self.connect))
        if self.auth is not None:
            who = f"as {self.auth.user!r}"
            if self.auth.operators:
                who += f", hand commands from {', '.join(map(repr, self.auth.operators))} only"
            parts.append(f"authenticated {who}")
        return "; ".join(parts)


@dataclass(frozen=True)
class FreshnessConfig:
    """When a hand-command stream counts as stale (the robot then holds), and when and how a
    stale stream counts as back.

    max_age [s]: longest time since the last command arrived (receiver's monotonic clock).
    max_lag [s]: longest lag of a command's session time `t` behind the view being
        answered; it catches an operator that still sends but answers old views. It must
        cover the operator's own tracking latency (up to about 0.1 s for the simulated
        operator: 60 ms latency plus a 30 Hz frame). The arm controller has its own,
        tighter target watchdog on the same stamp (control.safety target_timeout).
    resume_after [s of session time] and resume_messages: a lost stream counts as resumed
        only once it has been fresh without a break for this long and for this many new
        commands (debounce). An operator station that is starting up (a restarted process
        warming up) sends in bursts; without the debounce the link flapped lost/resumed
        three times in 0.16 s and the arm was started and stopped with it. 0.25 s is the
        stale limit `max_age` again, so the link cannot change state faster than about
        twice a second; 10 commands is 1/6 s of views at 60 Hz.
    resume_ramp [s of session time]: after a resume the operator's hand is re-anchored to
        the pose the arm was held at (the first command equals the held pose) and its
        motion from there is blended in from nothing to all over this time (smoothstep).
        0.5 s: longer than the operator's own latency and first frames (about 0.1 s), so a
        hand that is already moving when the stream comes back (a pull at 40 mm/s) asks
        the arm for an acceleration of about 1.5 v / ramp = 0.12 m/s^2, not a step; short
        beside a pull of several seconds. 0 turns the ramp off (re-anchoring stays).
    """

    max_age: float = 0.25
    max_lag: float = 0.3
    resume_after: float = 0.25
    resume_messages: int = 10
    resume_ramp: float = 0.5

    def __post_init__(self) -> None:
        for name in ("max_age", "max_lag"):
            check_range(
                getattr(self, name),
                field=f"transport.{name}",
                low=0.0,
                low_inclusive=False,
                high=10.0,
                unit="s",
            )
        check_range(self.resume_after, field="transport.resume_after", low=0.0, high=10.0, unit="s")
        check_range(self.resume_ramp, field="transport.resume_ramp", low=0.0, high=10.0, unit="s")
        if (
            isinstance(self.resume_messages, bool)
            or not isinstance(self.resume_messages, int)
            or not 1 <= self.resume_messages <= 10000
        ):
            raise ConfigError(
                f"resume_messages must be an integer in 1-10000, got {self.resume_messages!r}",
                field="transport.resume_messages",
            )


def zenoh_config_json(link: LinkConfig, *, redact: bool = True) -> str:
    """The settings as one JSON5 document (for logs and `zenoh.Config.from_json5`); the
    password is written as "***" unless `redact` is False."""
    tree: dict[str, Any] = {}
    settings = link.zenoh_settings()
    usrpwd = settings.get("transport/auth/usrpwd")
    if redact and usrpwd is not None:
        settings["transport/auth/usrpwd"] = {**usrpwd, "password": "***"}
    for path, value in settings.items():
        node = tree
        *parents, leaf = path.split("/")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return json.dumps(tree)
