"""The pull along the disassembly arrows as a virtual fixture: the operator's hand sets how
far the gripper goes, the arrows set which way.

Why. The snap-fits release at the least force when the part is pulled along the arrows
(affordance/directions), and a part whose flanges wrap the part it comes off (a cover on
a housing, a lid in a box) jams like a drawer when it is pulled askew: the sideways hand
error of a teleoperator (several degrees; a hand tracker adds millimetres of jitter)
pushes the flanges against the walls they slide on, and the jam's force and torque go
through the gripper's pads. Projected onto the arrow, the hand's error does not reach the
part; the admittance still yields to whatever the part pushes back with.

How. The guide follows one arrow at a time, from where the commanded point stood when the
arrow was taken up. The commanded position is that point plus the hand's displacement
since then, projected onto the arrow, never behind that point: the operator can ease the
pull off, but a hand that goes back (or a tracking glitch that jumps back) does not push
the part onto its seat, where it would only load the hooks and the mount. An arrow is
done when the gripper itself has come its length along it (a compliant arm lags the hand
while the hooks hold); the last arrow goes on for as long as the hand does.

Glitches. A hand tracker now and then jumps by a decimetre for a few frames (a finger
taken for another, a second hand). During a pull, with the part still held by its hooks,
a jump that the arm followed even at its speed limit loads the mount beyond its rating.
A hand that moves more than `jump` [m] from the last accepted position at once is held
off: the guide holds its point until the hand is back, or, if the hand stays at the new
place for `settle` [s], takes that place as a new clutch position (the gripper does not
jump either). A pulling hand moves a few millimetres between two frames. A hand that comes
back after the tracker lost it (no call for more than `gap` [s]) is taken where it is, as
the session takes it after any loss: the arm's limits bring the gripper there smoothly.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from unsnap.geometry.se3 import F64
from unsnap.teleop.view import Arrow


class ArrowChain:
    """Which arrow of a chain is being followed: the next one is taken up once the gripper
    has come the current one's length along it (the last goes on for ever). directions:
    unit (3,) vectors, lengths [m], p_tcp [m]: the gripper where the first arrow begins.
    The operator model and the pull guide follow arrows by this one rule."""

    def __init__(self, directions: Sequence[F64], lengths: Sequence[float], p_tcp: F64):
        if not directions or len(directions) != len(lengths):
            raise ValueError("an arrow chain needs one length per direction, at least one")
        self.directions = [np.asarray(d, dtype=float) for d in directions]
        self.lengths = [float(x) for x in lengths]
        self.index = 0
        self._tcp0 = np.asarray(p_tcp, dtype=float).copy()  # gripper when this arrow began

    @property
    def direction(self) -> F64:
        """(3,) the arrow being followed."""
        return self.directions[self.index]

    def advance(self, p_tcp: F64) -> bool:
        """Take up the next arrow if the gripper, now at `p_tcp`, has come the current one's
        length along it; True when it did."""
        i = self.index
        if i == len(self.directions) - 1:
            return False
        if float((np.asarray(p_tcp) - self._tcp0) @ self.directions[i]) < self.lengths[i]:
            return False
        self._tcp0 = np.asarray(p_tcp, dtype=float).copy()
        self.index = i + 1
        return True


class PullGuide:
    """arrows: the part's arrows in the world at the pull's start, in order (each (3,)
    direction a unit vector); p_hand [m]: the hand's (clutched) position then; p_tcp [m]:
    the gripper's position then; jump [m] and settle [s]: the glitch filter (see the
    module docstring)."""

    def __init__(
        self,
        arrows: Sequence[Arrow],
        p_hand: F64,
        p_tcp: F64,
        *,
        jump: float = 0.03,
        settle: float = 0.5,
        gap: float = 0.1,
    ):
        if not arrows:
            raise ValueError("a pull guide needs at least one arrow")
        self.chain = ArrowChain([a.direction for a in arrows], [a.length for a in arrows], p_tcp)
        self._hand0 = np.asarray(p_hand, dtype=float).copy()  # hand when this arrow began
        self._point0 = self._hand0.copy()  # the guided point when this arrow began
        self._last = self._point0.copy()
        self.jump, self.settle, self.gap = jump, settle, gap
        self._t_last: float | None = None
        self._accepted = self._hand0.copy()  # the last hand position taken as real
        self._away: tuple[float, F64] | None = None  # (since [s], where) a jump went to
        self.glitches = 0  # jumps held off so far
        self._reanchor = False

    def reanchor(self) -> None:
        """The hand's next position counts as where the guided point is now (after a pause:
        the clutch re-engaged there), so the hand's motion counts from then on."""
        self._reanchor = True

    def point(self, p_hand: F64, p_tcp: F64, t: float) -> F64:
        """(3,) the guided position [m] for the hand at `p_hand` with the gripper at `p_tcp`,
        at time `t` [s]."""
        p_hand = np.asarray(p_hand, dtype=float)
        if self._reanchor:
            self._reanchor = False
            self._hand0, self._point0 = p_hand.copy(), self._last.copy()
            self._accepted, self._away = p_hand.copy(), None
        resumed = self._t_last is not None and t - self._t_last > self.gap
        self._t_last = t
        if not resumed and np.linalg.norm(p_hand - self._accepted) > self.jump:
            if self._away is None or np.linalg.norm(p_hand - self._away[1]) > self.jump:
                self._away = (t, p_hand.copy())
                self.glitches += 1
            if t - self._away[0] < self.settle:
                return self._last.copy()
            # The hand stayed there: a new clutch position, from the point held now.
            self._hand0 = p_hand.copy()
            self._point0 = self._last.copy()
            self.glitches -= 1
        self._away = None
        self._accepted = p_hand.copy()
        if self.chain.advance(p_tcp):
            # The next arrow from here: the hand's motion counts from now on.
            self._point0 = self._last.copy()
            self._hand0 = p_hand.copy()
        d = self.chain.direction
        s = max(0.0, float((p_hand - self._hand0) @ d))
        self._last = self._point0 + s * d
        return self._last.copy()

    @property
    def index(self) -> int:
        """Which arrow is being followed (0: the first)."""
        return self.chain.index
