"""The mailbox between the FRI loop and the `IiwaFRI` front end: one float64 block (shared
memory when the loop runs in its own process) guarded by a lock. The FRI side publishes the
robot state every cycle; the front end posts goals and reads snapshots. Both sides only
copy small arrays under the lock, so neither can stall the other for long.
"""

from __future__ import annotations

import multiprocessing as mp
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from unsnap.geometry.se3 import F64

N = 7

# scalar slots
_SCALARS = (
    "state_seq", "wall", "t_robot", "session", "quality", "sample_time", "cycles", "overruns",
    "cycle_time_last", "cycle_time_max", "cycle_time_sum", "period_max", "goal_seq", "goal_wall",
    "goal_hold", "stop", "exited", "invalid_through", "mode_ok", "ready", "commanding",
    "error_code",
)  # fmt: skip
# vector slots and their lengths
_VECTORS = (("q", N), ("q_cmd", N), ("dq", N), ("tau_ext", N), ("wrench", 6), ("goal", N))
_ERR_BYTES = 512
ERR_BINDINGS_MISSING = 1  # error_code: the FRI bindings could not be imported


def _layout() -> tuple[dict[str, int], dict[str, slice], int]:
    scal = {name: i for i, name in enumerate(_SCALARS)}
    vec, k = {}, len(_SCALARS)
    for name, n in _VECTORS:
        vec[name] = slice(k, k + n)
        k += n
    return scal, vec, k


_SCAL, _VEC, _SIZE = _layout()


@dataclass(frozen=True)
class Snapshot:
    """A consistent copy of the published state. Vectors (7,) [rad], [rad/s], [N m];
    wrench (6,) [N, N m]; times [s]; wall = time.monotonic() when published."""

    seq: int
    wall: float
    t_robot: float
    session: int
    quality: int
    sample_time: float
    commanding: bool
    mode_ok: bool
    ready: bool
    exited: bool
    cycles: int
    overruns: int
    cycle_time_last: float
    cycle_time_max: float
    cycle_time_mean: float
    period_max: float
    goal_seq: int
    q: F64
    q_cmd: F64
    dq: F64
    tau_ext: F64
    wrench: F64


@dataclass(frozen=True)
class Goal:
    seq: int
    wall: float  # time.monotonic() when posted [s]
    hold: bool  # brake to a stop instead of moving
    q: F64


class Exchange:
    """shared=False: plain memory and a threading lock (FRI loop in a thread);
    shared=True: multiprocessing shared memory and lock (FRI loop in a child process)."""

    def __init__(self, *, shared: bool = False, context: Any = None):
        self.shared = shared
        if shared:
            ctx = context or mp.get_context("spawn")
            self._raw: Any = ctx.RawArray("d", _SIZE)
            self._err: Any = ctx.RawArray("c", _ERR_BYTES)
            self._lock: Any = ctx.Lock()
        else:
            self._raw = np.zeros(_SIZE)
            self._err = bytearray(_ERR_BYTES)
            self._lock = threading.Lock()
        self._a: F64 | None = None

    def __getstate__(self) -> dict[str, Any]:
        d = self.__dict__.copy()
        d["_a"] = None  # numpy views are rebuilt in the child
        return d

    @property
    def a(self) -> F64:
        if self._a is None:
            self._a = self._raw if isinstance(self._raw, np.ndarray) else np.frombuffer(self._raw)
        return self._a

    # ------------------------------------------------------------------ FRI side

    def publish(self, *, vectors: dict[str, ArrayLike], **scalars: float) -> None:
        a = self.a
        with self._lock:
            for k, x in scalars.items():
                a[_SCAL[k]] = x
            for k, vec in vectors.items():
                a[_VEC[k]] = vec
            a[_SCAL["state_seq"]] += 1
            a[_SCAL["wall"]] = time.monotonic()

    def set(self, **scalars: float) -> None:
        a = self.a
        with self._lock:
            for k, v in scalars.items():
                a[_SCAL[k]] = v

    def goal(self) -> Goal:
        a = self.a
        with self._lock:
            return Goal(
                int(a[_SCAL["goal_seq"]]),
                float(a[_SCAL["goal_wall"]]),
                bool(a[_SCAL["goal_hold"]]),
                a[_VEC["goal"]].copy(),
            )

    def invalidate_goals(self) -> None:
        """Goals posted so far must never be used again (the session left commanding)."""
        a = self.a
        with self._lock:
            a[_SCAL["invalid_through"]] = a[_SCAL["goal_seq"]]

    def invalid_through(self) -> int:
        with self._lock:
            return int(self.a[_SCAL["invalid_through"]])

    def set_error(self, message: str, code: int = 0) -> None:
        """Record an error; later ones are appended, so the first cause stays visible."""
        with self._lock:
            if code:
                self.a[_SCAL["error_code"]] = code
            old = bytes(self._err[:]).split(b"\0", 1)[0]
            data = ((old + b"; ") if old else b"") + message.encode("utf-8", "replace")
            data = data[: _ERR_BYTES - 1]
            self._err[: len(data)] = data
            self._err[len(data) : len(data) + 1] = b"\0"

    # ------------------------------------------------------------------ front-end side

    def post_goal(self, q: ArrayLike | None) -> int:
        """Post a goal (7,) [rad], or None to brake to a stop. Returns its sequence number."""
        a = self.a
        with self._lock:
            seq = a[_SCAL["goal_seq"]] + 1
            a[_SCAL["goal_seq"]] = seq
            a[_SCAL["goal_wall"]] = time.monotonic()
            a[_SCAL["goal_hold"]] = 1.0 if q is None else 0.0
            if q is not None:
                a[_VEC["goal"]] = q
        return int(seq)

    def request_stop(self) -> None:
        self.set(stop=1.0)

    @property
    def stop_requested(self) -> bool:
        return bool(self.a[_SCAL["stop"]])

    def error_code(self) -> int:
        with self._lock:
            return int(self.a[_SCAL["error_code"]])

    def error(self) -> str:
        with self._lock:
            raw = bytes(self._err[:])
        return raw.split(b"\0", 1)[0].decode("utf-8", "replace")

    def snapshot(self) -> Snapshot:
        a = self.a
        with self._lock:
            c = a.copy()
        s = {k: c[i] for k, i in _SCAL.items()}
        cycles = int(s["cycles"])
        return Snapshot(
            seq=int(s["state_seq"]), wall=s["wall"], t_robot=s["t_robot"],
            session=int(s["session"]), quality=int(s["quality"]), sample_time=s["sample_time"],
            commanding=bool(s["commanding"]), mode_ok=bool(s["mode_ok"]), ready=bool(s["ready"]),
            exited=bool(s["exited"]), cycles=cycles, overruns=int(s["overruns"]),
            cycle_time_last=s["cycle_time_last"], cycle_time_max=s["cycle_time_max"],
            cycle_time_mean=s["cycle_time_sum"] / cycles if cycles else 0.0,
            period_max=s["period_max"], goal_seq=int(s["goal_seq"]),
            q=c[_VEC["q"]], q_cmd=c[_VEC["q_cmd"]], dq=c[_VEC["dq"]],
            tau_ext=c[_VEC["tau_ext"]], wrench=c[_VEC["wrench"]],
        )  # fmt: skip
