"""The staleness gate on the controller side: is the newest hand command fresh enough to
drive the robot this tick, and if not, why. It logs each loss and each recovery, and it
debounces the recovery: a lost stream is back only once it has stayed fresh for
`resume_after` seconds and `resume_messages` new commands (FreshnessConfig).

Pure logic on values and times, no I/O: `RemoteOperator` feeds it what arrived and when.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field

from unsnap.teleop.transport.channels import Received
from unsnap.teleop.transport.config import FreshnessConfig
from unsnap.teleop.view import HandCommand, OperatorView


class HoldReason(enum.Enum):
    NO_OPERATOR = "no hand command received yet"
    LOST = "hand-command stream lost"
    LAGGING = "hand commands answer views that are too old"
    # Right after an arm switch, until the operator's commands name the new arm.
    OTHER_ARM = "hand commands are for another arm"

    @property
    def stale(self) -> bool:
        """A fault of the stream (it was there and went bad), not a wait."""
        return self in (HoldReason.LOST, HoldReason.LAGGING)


@dataclass(frozen=True)
class LinkEvent:
    """A change of the stream's state at session time `t` [s]: `connected` (the first fresh
    command), `lost` (stale or gone: with the reason and the age [s] of the newest command
    then) or `resumed` (fresh again for the debounce: `age` is then how long [s] it has
    been fresh). Holds that are waits (no operator yet, the other arm's commands
    after a switch) are not link events."""

    t: float
    kind: str
    reason: str = ""
    age: float = 0.0


@dataclass
class CommandGate:
    """`judge(view, latest, now)` -> (command to use, None) or (hold command, reason).

    A hold keeps the grip of the last fresh command for that arm: a lost stream never opens
    a gripper that holds a part. The operator's own holds (target None) pass through as
    they are: the operator knows its hand is lost. After a loss the stream goes on holding
    (reason still LOST or LAGGING) while it recovers, until it has been fresh for the
    debounce; `resumed` is then True for the one call that let it through.
    """

    config: FreshnessConfig = field(default_factory=FreshnessConfig)
    events: list[LinkEvent] = field(default_factory=list)
    reason: HoldReason | None = HoldReason.NO_OPERATOR
    held_s: float = 0.0  # total session time spent holding for a stale or lost stream [s]
    _grip: dict[str, bool] = field(default_factory=dict)
    _last_t: float | None = None
    _ever_fresh: bool = False
    resumed: bool = False  # this call ended a loss (the caller re-anchors the hand)
    _recovering_since: float | None = None  # [s] session time the stream came back
    _recovered_n: int = 0  # new fresh commands since then
    _recovered_last: tuple[str, int] | None = None  # (sender, seq) of the last counted

    @property
    def holding(self) -> bool:
        return self.reason is not None

    def judge(
        self, view: OperatorView, latest: Received[HandCommand] | None, now: float
    ) -> tuple[HandCommand, HoldReason | None]:
        """`now` [s] is the receiver's monotonic clock (the one `latest.arrived` is on)."""
        reason: HoldReason | None
        cmd: HandCommand | None = None
        age = 0.0
        if latest is None:
            reason = HoldReason.NO_OPERATOR
        else:
            cmd = latest.value
            age = now - latest.arrived
            if age > self.config.max_age:
                reason = HoldReason.LOST
            elif view.t - cmd.t > self.config.max_lag:
                reason = HoldReason.LAGGING
            elif cmd.arm and cmd.arm != view.active_arm:
                reason = HoldReason.OTHER_ARM
            else:
                reason = None
        reason = self._debounce(view.t, latest, reason)
        if self._last_t is not None and self.reason is not None and self.reason.stale:
            self.held_s += max(0.0, view.t - self._last_t)
        self._last_t = view.t
        self._log(view.t, reason, age)
        if reason is None and cmd is not None:
            self._grip[view.active_arm] = cmd.grip_closed
            return cmd, None
        hold = HandCommand(
            view.t, None, grip_closed=self._grip.get(view.active_arm, False), arm=view.active_arm
        )
        return hold, reason

    def _debounce(
        self, t: float, latest: Received[HandCommand] | None, reason: HoldReason | None
    ) -> HoldReason | None:
        """The reason to use this tick: while a lost stream recovers, the loss's reason."""
        was_bad = self.reason is not None and self.reason.stale
        if latest is None or not was_bad or (reason is not None and reason.stale):
            self._recovering_since, self._recovered_n, self._recovered_last = None, 0, None
            return reason
        if self._recovering_since is None:
            self._recovering_since = t
        key = (latest.envelope.sender, latest.envelope.seq)
        if key != self._recovered_last:
            self._recovered_last = key
            self._recovered_n += 1
        c = self.config
        if self._recovered_n >= c.resume_messages and t - self._recovering_since >= c.resume_after:
            return reason
        return self.reason

    def _log(self, t: float, reason: HoldReason | None, age: float) -> None:
        prev, self.reason = self.reason, reason
        self.resumed = False
        if reason is None and not self._ever_fresh:
            self.events.append(LinkEvent(t, "connected"))
            self._ever_fresh = True
            return
        was_bad = prev is not None and prev.stale
        bad = reason is not None and reason.stale
        if bad and not was_bad:
            self.events.append(LinkEvent(t, "lost", reason.value if reason else "", age))
        elif was_bad and not bad:
            since = self._recovering_since if self._recovering_since is not None else t
            self.events.append(LinkEvent(t, "resumed", "", t - since))
            self.resumed = True
            self._recovering_since, self._recovered_n, self._recovered_last = None, 0, None
