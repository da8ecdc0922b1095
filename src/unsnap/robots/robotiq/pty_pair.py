"""A virtual null-modem cable in pure Python (POSIX): two pseudo-terminals whose masters a
thread cross-connects, so two programs can open `device_a` and `device_b` as serial ports
(what `socat pty,raw pty,raw` gives, without socat). Used to put the simulated Hand-E on a
serial line."""

from __future__ import annotations

import contextlib
import os
import select
import threading
import tty
from types import TracebackType


class PtyPair:
    """Bytes written to `device_a` come out of `device_b` and back. Baud rate settings are
    accepted and ignored (a pty has no line speed)."""

    def __init__(self) -> None:
        self._fds: list[int] = []
        self._stop_r, self._stop_w = -1, -1
        self._thread: threading.Thread | None = None
        self.device_a = ""
        self.device_b = ""
        self.bytes_a_to_b = 0
        self.bytes_b_to_a = 0

    def open(self) -> PtyPair:
        ma, sa = os.openpty()
        mb, sb = os.openpty()
        for fd in (sa, sb):
            tty.setraw(fd)  # no echo, no line editing, no CR/LF translation
        self._fds = [ma, sa, mb, sb]
        self.device_a, self.device_b = os.ttyname(sa), os.ttyname(sb)
        self._stop_r, self._stop_w = os.pipe()
        self._thread = threading.Thread(
            target=self._pump, args=(ma, mb), name="pty-pair", daemon=True
        )
        self._thread.start()
        return self

    def close(self) -> None:
        if self._thread is not None:
            os.write(self._stop_w, b"x")
            self._thread.join(timeout=2.0)
            self._thread = None
        for fd in [*self._fds, self._stop_r, self._stop_w]:
            if fd >= 0:
                with contextlib.suppress(OSError):
                    os.close(fd)
        self._fds, self._stop_r, self._stop_w = [], -1, -1

    def __enter__(self) -> PtyPair:
        return self.open()

    def __exit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def _pump(self, ma: int, mb: int) -> None:
        # The slave fds stay open in this object, so a master never reads EIO when one side
        # closes its port; the other side simply stops hearing anything.
        while True:
            ready, _, _ = select.select([ma, mb, self._stop_r], [], [])
            if self._stop_r in ready:
                return
            for src, dst in ((ma, mb), (mb, ma)):
                if src in ready:
                    try:
                        data = os.read(src, 4096)
                    except OSError:
                        return
                    if data:
                        os.write(dst, data)
                        if src == ma:
                            self.bytes_a_to_b += len(data)
                        else:
                            self.bytes_b_to_a += len(data)
