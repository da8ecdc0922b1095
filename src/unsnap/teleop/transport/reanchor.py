"""Re-anchoring the operator's hand after a lost link comes back: the first command after
the resume is the pose the arm was held at, and the hand's motion from there is ramped in.

Why. While the link is lost the robot holds at the last commanded pose. The operator (or a
restarted operator station) comes back with its hand somewhere else: a restarted station's
hand starts where it sees the gripper (the measured TCP, which a compliant pulling arm keeps
centimetres behind its command), a person has moved in the meantime. The session's clutch
and pull guide still pair the old hand with the arm, so taking the new hand as it is would
jump the target by that difference; in a pull, with the part still on its hooks, the arm
then drives into the hooks at its speed limit (the restart trials ended "object slipped"
and "gripper mount overloaded" at 156 N). Re-pairing here, on the hand-command side, keeps
the session's clutch and pull guide seeing one continuous hand, so they need no change.

How. `ResumeAnchor.apply(cmd, t, resumed)` is called once a tick with the command the
staleness gate let through. On the first valid hand pose after a resume it pairs that pose
with the last pose it passed before the loss (a `Clutch`: position offset and rotation
re-paired), then passes clutched poses from then on. Over `ramp` [s] (session time) the
gain on the hand's motion rises from 0 to 1 by a smoothstep: each tick the command moves
that fraction of the hand's motion since the last tick, and the rest is dropped (the
clutch re-paired), so the command is never faster than the hand, starts with no step in
velocity, and reaches at most 1.5 v / ramp acceleration for a hand moving at v. The
operator loses v * ramp / 2 of travel (10 mm for a 40 mm/s pull over 0.5 s): like a
clutch, that offset is harmless, the operator steers by what the gripper does. A resume that finds the other arm
active (a phase change during the loss: the session re-clutches itself then) just passes
the hand through.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from unsnap.geometry.se3 import F64, make_transform, matrix_to_quat, quat_slerp, quat_to_matrix
from unsnap.teleop.mapping import Clutch
from unsnap.teleop.view import HandCommand


def smoothstep(s: float) -> float:
    """3 s^2 - 2 s^3 on [0, 1]: 0 and 1 at the ends with zero slope there."""
    s = min(1.0, max(0.0, s))
    return s * s * (3.0 - 2.0 * s)


def blend(T_a: F64, T_b: F64, s: float) -> F64:
    """(4, 4) pose a fraction `s` of the way from `T_a` to `T_b` (position lerp, slerp)."""
    q = quat_slerp(matrix_to_quat(T_a[:3, :3]), matrix_to_quat(T_b[:3, :3]), s)
    return make_transform(quat_to_matrix(q), T_a[:3, 3] + s * (T_b[:3, 3] - T_a[:3, 3]))


@dataclass(frozen=True)
class Resume:
    """One re-anchoring: at session time `t` [s], the hand pose `T_hand` (as the operator
    sent it) paired with `T_held` (the last pose passed before the loss) for `arm`."""

    t: float
    arm: str
    T_hand: F64
    T_held: F64


class ResumeAnchor:
    """ramp [s]: how long the hand's motion after a resume takes to count fully."""

    def __init__(self, ramp: float = 0.5):
        self.ramp = ramp
        self._clutch = Clutch()
        self._arm = ""  # the arm the clutch (and the last passed pose) belong to
        self._last: F64 | None = None  # the last pose passed on, for that arm
        self._pending = False  # a resume happened; waiting for the first valid hand pose
        self._ramp_t0: float | None = None  # [s] when the ramp began, while ramping
        self.resumes: list[Resume] = []

    def apply(self, cmd: HandCommand, t: float, resumed: bool) -> HandCommand:
        """The command to hand to the session at session time `t` [s]; `resumed`: the gate
        has just ended a loss."""
        if resumed:
            self._pending = True
        T_in = cmd.T_world_target
        if T_in is None:
            return cmd
        T_in = np.asarray(T_in, dtype=float)
        if self._pending:
            self._pending = False
            if self._last is not None and cmd.arm == self._arm:
                self._clutch.engage(T_in, self._last)
                self._ramp_t0 = t if self.ramp > 0 else None
                self.resumes.append(Resume(t, cmd.arm, T_in.copy(), self._last.copy()))
            else:
                self._clutch.release()
                self._ramp_t0 = None
        if cmd.arm != self._arm:
            # Another arm: the session re-clutches at the switch; our pairing was the old arm's.
            self._clutch.release()
            self._ramp_t0 = None
            self._arm = cmd.arm
        T_out = self._clutch.map(T_in)
        if self._ramp_t0 is not None and self._last is not None:
            s = (t - self._ramp_t0) / self.ramp
            if s >= 1.0:
                self._ramp_t0 = None
            else:
                # This tick's share of the hand's motion; the rest is dropped by re-pairing.
                T_out = blend(self._last, T_out, smoothstep(s))
                self._clutch.engage(T_in, T_out)
        self._last = T_out.copy()
        return replace(cmd, T_world_target=T_out)
