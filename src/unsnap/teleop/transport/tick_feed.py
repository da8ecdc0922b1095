"""The session's Tick records for a viewer on the other machine: `TickFeed` subscribes to the
session and publishes one `TICK` message per 1/`rate` s of session time (at most 30 Hz, the
viewer's own drawing rate: DESIGN §5), at once on a phase change and on the session's end.

A TICK body carries what the viewer draws and nothing it does not: per arm the measured
joints, TCP, mode, gripper width and force setting, wrist wrench and mount force; the part
poses as the session knows them (measured or nominal); the operator's active arm,
selection, hand and clutched target; the release force the affordance expects, the release
time, the failure verdict and the last notes; and, so the station can build its model of the
cell, where each arm stands and the mount's rating; whether the session is paused, each
arm's admittance gains, and which controls the controller handles from the station
(`controls`, and `tuned_arm`: the arm the impedance sliders tune). The candidates and arrows travel apart,
in the AFFORDANCES message (sent when they change and every 0.5 s): they are the bulk of a
view (45 candidates are about 17 kB of JSON) and rarely change. Controller-side commands,
joint velocities and the tuner's state, and the simulator's ground truth, never leave the
controller.

Bandwidth of the built-in session (tests/teleop/transport/test_tick_feed.py prints it; the
`unsnap controller` report's "tick feed to the viewer" row): about 3.5 kB of JSON per
message, 30 messages per second of session time: ~105 kB/s (the AFFORDANCES heartbeat adds
~17 kB twice a second, ~35 kB/s, sent already for the operator's own use).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from unsnap.control.modes import ArmMode
from unsnap.errors import check_range
from unsnap.robots.cell import ArmMount
from unsnap.teleop.monitors import Verdict
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.tick import ArmTick, Selection, Tick
from unsnap.teleop.transport.bus import Bus
from unsnap.teleop.transport.channels import Outbox
from unsnap.teleop.transport.codec import (
    array_in,
    array_out,
    bool_in,
    get,
    list_in,
    mapping_in,
    number_in,
    number_out,
    pose_in,
    pose_out,
    str_in,
)
from unsnap.teleop.transport.config import TOPIC_TICK, topic_key
from unsnap.teleop.transport.errors import MessageError
from unsnap.teleop.transport.schema import Schema
from unsnap.teleop.view import HandCommand, OperatorView

MAX_RATE = 30.0  # [Hz] the viewer draws at most this often
NOTES_SENT = 6  # the last notes of the session that travel with each message


@dataclass(frozen=True)
class RemoteTick:
    """A received TICK: the `Tick` (its view without candidates and arrows, its arms without
    command, dq and tuning, no ground truth), the cell's arm mounts, the mounts' force [N]
    and torque [N m] rating, the controls the controller handles from the station
    (`transport.control`: "pause", "impedance") and the arm the impedance applies to."""

    tick: Tick
    mounts: tuple[ArmMount, ...]
    force_limit: float
    torque_limit: float
    controls: tuple[str, ...] = ()
    tuned_arm: str | None = None


_TK = "unsnap.tick"


def _opt_number_out(v: float | None, *, field: str) -> float | None:
    return None if v is None or not math.isfinite(v) else number_out(v, field=field, schema=_TK)


def _opt_number_in(body: Mapping[str, Any], key: str) -> float | None:
    return None if get(body, key, schema=_TK) is None else number_in(body, key, schema=_TK)


def _opt_index_in(body: Mapping[str, Any], key: str) -> int | None:
    v = get(body, key, schema=_TK)
    if v is None:
        return None
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise MessageError(f"expected an index or null, got {v!r}", schema=_TK, field=key)
    return v


def _arm_out(a: ArmTick) -> dict[str, Any]:
    f = f"arms.{a.name}"
    return {
        "q": array_out(a.q, shape=None, field=f"{f}.q", schema=_TK),
        "T_world_tcp": pose_out(a.T_world_tcp, field=f"{f}.T_world_tcp", schema=_TK),
        "mode": str(a.mode),
        "gripper_width": _opt_number_out(a.gripper_width, field=f"{f}.gripper_width"),
        "gripper_force": _opt_number_out(a.gripper_force, field=f"{f}.gripper_force"),
        "wrench_world": array_out(a.wrench_world, shape=(6,), field=f"{f}.wrench", schema=_TK),
        "mount_force": _opt_number_out(a.mount_force, field=f"{f}.mount_force"),
        "gains": None
        if a.gains is None
        else [array_out(g, shape=(6,), field=f"{f}.gains", schema=_TK) for g in a.gains],
    }


def _arm_in(name: str, a: Any) -> ArmTick:
    f = f"arms.{name}"
    if not isinstance(a, Mapping):
        raise MessageError("expected an object", schema=_TK, field=f)
    mode = str_in(a, "mode", schema=_TK)
    if mode not in {m.value for m in ArmMode}:
        raise MessageError(f"unknown arm mode {mode!r}", schema=_TK, field=f"{f}.mode")
    nan = math.nan
    width, force, mount = (
        _opt_number_in(a, k) for k in ("gripper_width", "gripper_force", "mount_force")
    )
    raw_gains = get(a, "gains", schema=_TK)
    gains = None
    if raw_gains is not None:
        g = array_in(raw_gains, shape=(3, 6), field=f"{f}.gains", schema=_TK)
        gains = (g[0], g[1], g[2])
    return ArmTick(
        name,
        array_in(get(a, "q", schema=_TK), shape=None, field=f"{f}.q", schema=_TK),
        pose_in(get(a, "T_world_tcp", schema=_TK), field=f"{f}.T_world_tcp", schema=_TK),
        ArmMode(mode),
        nan if width is None else width,
        nan if force is None else force,
        array_in(get(a, "wrench_world", schema=_TK), shape=(6,), field=f"{f}.wrench", schema=_TK),
        nan if mount is None else mount,
        None,  # the command, dq and tuning stay with the controller
        gains,
    )


def _tick_out(r: RemoteTick) -> dict[str, Any]:
    t = r.tick
    hand = t.hand
    v = t.verdict
    return {
        "t": number_out(t.t, field="t", schema=_TK),
        "phase": t.phase.value,
        "active_arm": t.view.active_arm,
        "arms": {name: _arm_out(a) for name, a in t.arms.items()},
        "part_poses": {
            str(k): pose_out(T, field=f"part_poses.{k}", schema=_TK)
            for k, T in t.part_poses.items()
        },
        "parts_measured": bool(t.parts_measured),
        "in_reach": t.selection.in_reach,
        "chosen": t.selection.chosen,
        "hand": None
        if hand is None
        else {
            "t": number_out(hand.t, field="hand.t", schema=_TK),
            "T_world_target": pose_out(hand.T_world_target, field="hand.T", schema=_TK)
            if hand.valid
            else None,
            "grip_closed": bool(hand.grip_closed),
        },
        "hand_target": None
        if t.hand_target is None
        else pose_out(t.hand_target, field="hand_target", schema=_TK),
        "release_force": _opt_number_out(t.release_force, field="release_force"),
        "released_at": _opt_number_out(t.released_at, field="released_at"),
        "verdict": None if v is None else {"failure": v.failure.name, "note": v.note},
        "notes": list(t.notes[-NOTES_SENT:]),
        "mounts": {
            m.name: [*(number_out(x, field="mounts", schema=_TK) for x in m.base_pos), m.base_yaw]
            for m in r.mounts
        },
        "limits": [
            number_out(r.force_limit, field="limits", schema=_TK),
            number_out(r.torque_limit, field="limits", schema=_TK),
        ],
        "paused": bool(t.paused),
        "controls": [str(c) for c in r.controls],
        "tuned_arm": r.tuned_arm,
    }


def _verdict_in(raw: Any) -> Verdict | None:
    if raw is None:
        return None
    if not isinstance(raw, Mapping):
        raise MessageError("expected an object or null", schema=_TK, field="verdict")
    name = str_in(raw, "failure", schema=_TK)
    if name not in Failure.__members__:
        raise MessageError(f"unknown failure {name!r}", schema=_TK, field="verdict.failure")
    return Verdict(Failure[name], str_in(raw, "note", schema=_TK))


def _tick_in(body: dict[str, Any], version: int) -> RemoteTick:
    t = number_in(body, "t", schema=_TK)
    raw_phase = str_in(body, "phase", schema=_TK)
    try:
        phase = Phase(raw_phase)
    except ValueError:
        raise MessageError(f"unknown phase {raw_phase!r}", schema=_TK, field="phase") from None
    arms = {str(k): _arm_in(str(k), a) for k, a in mapping_in(body, "arms", schema=_TK).items()}
    active = str_in(body, "active_arm", schema=_TK)
    hand = None
    raw_hand = get(body, "hand", schema=_TK)
    if raw_hand is not None:
        if not isinstance(raw_hand, Mapping):
            raise MessageError("expected an object or null", schema=_TK, field="hand")
        T = get(raw_hand, "T_world_target", schema=_TK)
        hand = HandCommand(
            number_in(raw_hand, "t", schema=_TK),
            None if T is None else pose_in(T, field="hand.T", schema=_TK),
            bool_in(raw_hand, "grip_closed", schema=_TK),
            arm=active,
        )
    raw_target = get(body, "hand_target", schema=_TK)
    release = _opt_number_in(body, "release_force")
    view = OperatorView(t, phase, active, {n: a.T_world_tcp for n, a in arms.items()})
    tick = Tick(
        t,
        phase,
        arms,
        {
            str(k): pose_in(T, field=f"part_poses.{k}", schema=_TK)
            for k, T in mapping_in(body, "part_poses", schema=_TK).items()
        },
        bool_in(body, "parts_measured", schema=_TK),
        view,
        Selection(_opt_index_in(body, "in_reach"), _opt_index_in(body, "chosen")),
        hand,
        None if raw_target is None else pose_in(raw_target, field="hand_target", schema=_TK),
        math.nan if release is None else release,
        _opt_number_in(body, "released_at"),
        _verdict_in(get(body, "verdict", schema=_TK)),
        tuple(str(n) for n in list_in(body, "notes", schema=_TK)),
        paused=bool_in(body, "paused", schema=_TK),
    )
    mounts = []
    for name, m in mapping_in(body, "mounts", schema=_TK).items():
        a = array_in(m, shape=(4,), field=f"mounts.{name}", schema=_TK)
        mounts.append(ArmMount(str(name), (float(a[0]), float(a[1]), float(a[2])), float(a[3])))
    lim = array_in(get(body, "limits", schema=_TK), shape=(2,), field="limits", schema=_TK)
    tuned = get(body, "tuned_arm", schema=_TK)
    if tuned is not None and tuned not in arms:
        raise MessageError(f"unknown arm {tuned!r}", schema=_TK, field="tuned_arm")
    controls = tuple(str(c) for c in list_in(body, "controls", schema=_TK))
    return RemoteTick(tick, tuple(mounts), float(lim[0]), float(lim[1]), controls, tuned)


TICK: Schema[RemoteTick] = Schema(_TK, 1, _tick_out, _tick_in)


class TickFeed:
    """A session subscriber (`session.subscribe(feed)`) that publishes its Ticks as TICK
    messages on `<namespace>/tick`, one per 1/`rate` [s] of session time (rate <= 30 Hz),
    at once when the phase changes. mounts: where the arms stand; force_limit [N] and
    torque_limit [N m]: the mounts' rating (the viewer's gauges); controls and tuned_arm:
    what the controller handles from the station (`RemoteTick`). A pause or resume is sent
    at once too; while the session is paused (its time stands still) one Tick goes per
    1/`rate` s of `clock` time, so the station sees the held joints and new gains.

    messages, bytes: what it sent; `bandwidth(seconds)` [B/s] over that much session time.
    """

    def __init__(
        self,
        bus: Bus,
        namespace: str,
        *,
        mounts: Sequence[ArmMount],
        force_limit: float,
        torque_limit: float,
        rate: float = MAX_RATE,
        controls: Sequence[str] = (),
        tuned_arm: str | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        self._clock = clock
        self._last_wall = -math.inf
        self.controls = tuple(controls)
        self.tuned_arm = tuned_arm
        self.period = 1.0 / check_range(rate, field="tick_rate", low=0.1, high=MAX_RATE, unit="Hz")
        self.out: Outbox[RemoteTick] = Outbox(bus, topic_key(namespace, TOPIC_TICK), TICK)
        self.mounts = tuple(mounts)
        self.force_limit = float(force_limit)
        self.torque_limit = float(torque_limit)
        self._last_t = -math.inf
        self._last_phase: Phase | None = None
        self._last_paused = False
        self.messages = 0
        self.bytes = 0
        self.paused_messages = 0  # sent while the session was paused (of `messages`)
        self.paused_bytes = 0
        self.first_t: float | None = None
        self.last_t: float | None = None

    def __call__(self, tick: Tick) -> None:
        changed = tick.phase is not self._last_phase or tick.paused != self._last_paused
        if tick.paused and not changed:
            if self._clock() - self._last_wall < self.period:
                return
        elif not changed and tick.t - self._last_t < self.period - 1e-9:
            return
        self.publish(tick)

    def publish(self, tick: Tick) -> None:
        """Send `tick` now."""
        self._last_t, self._last_phase, self._last_paused = tick.t, tick.phase, tick.paused
        self._last_wall = self._clock()
        self.out.send(
            RemoteTick(
                tick,
                self.mounts,
                self.force_limit,
                self.torque_limit,
                self.controls,
                self.tuned_arm,
            )
        )
        self.messages += 1
        if tick.paused:
            self.paused_messages += 1
            self.paused_bytes += self.out.bytes_sent - self.bytes
        self.bytes = self.out.bytes_sent
        if self.first_t is None:
            self.first_t = tick.t
        self.last_t = tick.t

    def report(self) -> dict[str, Any]:
        """Messages and bytes sent, and the rate and bandwidth per second of session time
        (of the running session: the messages sent while it was paused, when its time stood
        still, are counted apart)."""
        span = (self.last_t or 0.0) - (self.first_t or 0.0)
        running = self.messages - self.paused_messages
        running_bytes = self.bytes - self.paused_bytes
        return {
            "messages": self.messages,
            "bytes": self.bytes,
            "paused_messages": self.paused_messages,
            "bytes_per_message": self.bytes / self.messages if self.messages else 0.0,
            "messages_per_s": running / span if span > 0 else 0.0,
            "bytes_per_s": running_bytes / span if span > 0 else 0.0,
        }
