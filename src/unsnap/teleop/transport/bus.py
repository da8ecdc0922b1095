"""The byte-level bus both sides talk through: `ZenohBus` (a zenoh session, for two machines)
and `MemoryBus` (one process, synchronous, for tests and single-machine runs).

A bus only moves bytes: `publisher(key)` returns a callable that sends, `subscribe(key, fn)`
calls `fn(bytes)` for each arrival (on a zenoh thread for `ZenohBus`), `peers()` counts the
other sessions linked now. zenoh is imported only when a `ZenohBus` is opened.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from typing import Any, Protocol

from unsnap.errors import MissingDependencyError
from unsnap.teleop.transport.config import LinkConfig
from unsnap.teleop.transport.errors import LinkError, PeerUnreachableError

Send = Callable[[bytes], None]
Receive = Callable[[bytes], None]


class Bus(Protocol):
    def publisher(self, key: str) -> Send: ...

    def subscribe(self, key: str, callback: Receive) -> None: ...

    def peers(self) -> int: ...

    def close(self) -> None: ...


def import_zenoh() -> Any:
    try:
        import zenoh
    except ImportError:
        raise MissingDependencyError(
            "eclipse-zenoh",
            "zenoh",
            "Running the operator and the controller as two processes or machines",
        ) from None
    return zenoh


# zenoh logs a peer it refuses for its credentials at debug level under this target
# ("UsrPwd extension - Recv InitSyn. Expected extension." for a peer without credentials,
# "... Recv OpenSyn. Invalid password."); an authenticated side shows those lines on stderr.
# (zenoh-python has no bridge to Python's logging: its own logger, once per process.)
REFUSALS_LOG = "error,zenoh_transport::unicast::establishment::accept=debug"
_log_started = False


def _log_refusals(zenoh: Any) -> None:
    global _log_started
    if not _log_started:
        _log_started = True
        zenoh.init_log_from_env_or(REFUSALS_LOG)


class ZenohBus:
    """A zenoh peer session opened from a `LinkConfig`.

    Raises `PeerUnreachableError` when `connect` endpoints are given and none answers within
    `connect_timeout` (or none accepts this side's credentials), and `LinkError` when a
    `listen` endpoint cannot be bound. After opening, zenoh keeps re-trying a lost `connect`
    link by itself, so a peer that restarts is linked again without any action here. With
    `link.auth`, peers refused for their credentials are logged to stderr by zenoh (unless
    RUST_LOG says otherwise).
    """

    def __init__(self, link: LinkConfig):
        zenoh = import_zenoh()
        self.link = link
        if link.auth is not None:
            _log_refusals(zenoh)
        cfg = zenoh.Config()
        for path, value in link.zenoh_settings().items():
            cfg.insert_json5(path, _json5(value))
        try:
            self._session = zenoh.open(cfg)
        except zenoh.ZError as e:
            text = str(e).split(" at /")[0]  # drop zenoh's Rust source location
            if "Unable to connect" in text or "Timeout" in text:
                creds = (
                    "without credentials: if the other side requires them, give --credentials"
                    if link.auth is None
                    else f"as {link.auth.user!r}: the other side may have refused them"
                )
                raise PeerUnreachableError(
                    f"no zenoh peer answered at {', '.join(link.connect)} within "
                    f"{link.connect_timeout:g} s; is the other side running and listening "
                    f"there? (this side connected {creds}) ({text})"
                ) from None
            raise LinkError(f"cannot open the zenoh session ({link.describe()}): {text}") from None
        self._zenoh = zenoh
        self._subs: list[Any] = []
        self._pubs: list[Any] = []
        self._closed = False

    def publisher(self, key: str) -> Send:
        z = self._zenoh
        # Express: send at once instead of batching (messages are small, latency matters);
        # DROP: a congested link loses old messages instead of blocking the control loop.
        pub = self._session.declare_publisher(
            key,
            congestion_control=z.CongestionControl.DROP,
            priority=z.Priority.INTERACTIVE_HIGH,
            express=True,
        )
        self._pubs.append(pub)
        return pub.put

    def subscribe(self, key: str, callback: Receive) -> None:
        def on_sample(sample: Any) -> None:
            callback(sample.payload.to_bytes())

        self._subs.append(self._session.declare_subscriber(key, on_sample))

    def peers(self) -> int:
        return len(list(self._session.info.peers_zid()))

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for s in self._subs:
            s.undeclare()
        for p in self._pubs:
            p.undeclare()
        self._session.close()

    def __enter__(self) -> ZenohBus:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _json5(value: Any) -> str:
    return json.dumps(value)


class MemoryBus:
    """An in-process bus: `publisher(key)(data)` calls every subscriber of `key` at once, in the
    caller's thread. Set `connected = False` to drop everything (a cut cable)."""

    def __init__(self) -> None:
        self._subs: dict[str, list[Receive]] = {}
        self._lock = threading.Lock()
        self.connected = True
        self.sent: dict[str, int] = {}

    def publisher(self, key: str) -> Send:
        def send(data: bytes) -> None:
            self.sent[key] = self.sent.get(key, 0) + 1
            if not self.connected:
                return
            with self._lock:
                subs = list(self._subs.get(key, ()))
            for fn in subs:
                fn(bytes(data))

        return send

    def subscribe(self, key: str, callback: Receive) -> None:
        with self._lock:
            self._subs.setdefault(key, []).append(callback)

    def peers(self) -> int:
        return 1 if self.connected else 0

    def close(self) -> None:
        with self._lock:
            self._subs.clear()
