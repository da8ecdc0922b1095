"""Where the two sides meet: explicit zenoh endpoints, the key namespace, timeouts, and the
staleness limits that make the robot hold.

Peer mode with multicast and gossip scouting off: nothing is discovered, every link is an
endpoint written in the configuration, so the set-up works on networks that block multicast
and never joins a stranger's session. One side listens (by default the controller, on
`tcp/0.0.0.0:7447`), the other connects to it.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from typing import Any

from unsnap.errors import ConfigError, check_range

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


@dataclass(frozen=True)
class LinkConfig:
    """One side's zenoh session.

    listen: endpoints this side accepts links on, e.g. ("tcp/0.0.0.0:7447",).
    connect: endpoints of the other side, e.g. ("tcp/192.168.1.20:7447",).
    namespace: key-expression prefix of every topic; two cells on one network use two.
    connect_timeout [s]: how long opening keeps trying the `connect` endpoints before it
        fails with `PeerUnreachableError`.
    """

    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    namespace: str = "unsnap/cell0"
    connect_timeout: float = 5.0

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
        }

    def describe(self) -> str:
        parts = []
        if self.listen:
            parts.append("listening on " + ", ".join(self.listen))
        if self.connect:
            parts.append("connecting to " + ", ".join(self.connect))
        return "; ".join(parts)


@dataclass(frozen=True)
class FreshnessConfig:
    """When a hand-command stream counts as stale (the robot then holds).

    max_age [s]: longest time since the last command arrived (receiver's monotonic clock).
    max_lag [s]: longest lag of a command's session time `t` behind the view being
        answered; it catches an operator that still sends but answers old views. It must
        cover the operator's own tracking latency (up to about 0.1 s for the simulated
        operator: 60 ms latency plus a 30 Hz frame). The arm controller has its own,
        tighter target watchdog on the same stamp (control.safety target_timeout).
    """

    max_age: float = 0.25
    max_lag: float = 0.3

    def __post_init__(self) -> None:
        check_range(
            self.max_age,
            field="transport.max_age",
            low=0.0,
            low_inclusive=False,
            high=10.0,
            unit="s",
        )
        check_range(
            self.max_lag,
            field="transport.max_lag",
            low=0.0,
            low_inclusive=False,
            high=10.0,
            unit="s",
        )


def zenoh_config_json(link: LinkConfig) -> str:
    """The settings as one JSON5 document (for logs and `zenoh.Config.from_json5`)."""
    tree: dict[str, Any] = {}
    for path, value in link.zenoh_settings().items():
        node = tree
        *parents, leaf = path.split("/")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return json.dumps(tree)
