"""Typed ends of one topic: `Outbox` encodes and sends values of one schema with a sequence
number; `Inbox` decodes arrivals, keeps the newest with its arrival time, and counts what it
rejected. Staleness is judged by the caller from `Received.arrived` (monotonic clock)."""

from __future__ import annotations

import threading
import time
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Generic, TypeVar

from unsnap.teleop.transport.bus import Bus
from unsnap.teleop.transport.errors import MessageError
from unsnap.teleop.transport.schema import Envelope, Schema

T = TypeVar("T")
Clock = Callable[[], float]


class Outbox(Generic[T]):
    """Sends values of `schema` on `key`; remembers when each recent `seq` left (for round
    trips measured against replies' `reply_to`); `bytes_sent` counts the encoded bytes."""

    def __init__(
        self,
        bus: Bus,
        key: str,
        schema: Schema[T],
        *,
        clock: Clock = time.monotonic,
        wall: Clock = time.time,
        remember: int = 256,
    ):
        self.key = key
        self.schema = schema
        self._send = bus.publisher(key)
        self._clock = clock
        self._wall = wall
        self.sender = uuid.uuid4().hex[:16]
        self.seq = -1
        self.bytes_sent = 0
        self._sent_at: dict[int, float] = {}
        self._remember = remember

    def send(self, value: T, *, reply_to: int = -1) -> int:
        """Encode and send `value`; returns its sequence number."""
        self.seq += 1
        data = self.schema.encode(
            value, seq=self.seq, stamp=self._wall(), sender=self.sender, reply_to=reply_to
        )
        self._sent_at[self.seq] = self._clock()
        self._sent_at.pop(self.seq - self._remember, None)
        self.bytes_sent += len(data)
        self._send(data)
        return self.seq

    def sent_at(self, seq: int) -> float | None:
        """When message `seq` was sent [s, monotonic], if it is recent enough to be known."""
        return self._sent_at.get(seq)


@dataclass(frozen=True)
class Received(Generic[T]):
    value: T
    envelope: Envelope
    arrived: float  # [s] receiver's monotonic clock


class Inbox(Generic[T]):
    """Subscribes to `key` and keeps the newest valid `schema` value.

    Malformed messages are counted in `rejected` (the last reason in `last_error`) and never
    replace a good one; a message whose `seq` is not newer than the last from the same sender
    is dropped (`dropped`). A new sender id (the other side restarted) is accepted at once.
    """

    def __init__(self, bus: Bus, key: str, schema: Schema[T], *, clock: Clock = time.monotonic):
        self.key = key
        self.schema = schema
        self._clock = clock
        self._cond = threading.Condition()
        self._latest: Received[T] | None = None
        self.count = 0
        self.rejected = 0
        self.dropped = 0
        self.last_error: str = ""
        bus.subscribe(key, self._on_bytes)

    def _on_bytes(self, data: bytes) -> None:
        arrived = self._clock()
        try:
            value, env = self.schema.decode(data)
        except MessageError as e:
            with self._cond:
                self.rejected += 1
                self.last_error = str(e)
            return
        with self._cond:
            last = self._latest
            if (
                last is not None
                and last.envelope.sender == env.sender
                and env.seq <= last.envelope.seq
            ):
                self.dropped += 1
                return
            self._latest = Received(value, env, arrived)
            self.count += 1
            self._cond.notify_all()

    def latest(self) -> Received[T] | None:
        with self._cond:
            return self._latest

    def wait_newer(self, than: Received[T] | None, timeout: float) -> Received[T] | None:
        """Block up to `timeout` [s] for a message other than `than`; returns the newest, or
        None on timeout."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._latest is None or self._latest is than:
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._cond.wait(left)
            return self._latest
