"""What the controller publishes for the operator and for viewers: the operator's view at a
fixed rate, the phase and the affordances when they change (and as a slow heartbeat), and
the robot state read from the cell at its own rate."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from unsnap.errors import check_range
from unsnap.teleop.transport.bus import Bus
from unsnap.teleop.transport.channels import Outbox
from unsnap.teleop.transport.config import (
    TOPIC_AFFORDANCES,
    TOPIC_PHASE,
    TOPIC_STATE,
    TOPIC_VIEW,
    topic_key,
)
from unsnap.teleop.transport.messages import (
    AFFORDANCES,
    OPERATOR_VIEW,
    PHASE,
    ROBOT_STATE,
    RobotState,
    affordances,
    phase_status,
)
from unsnap.teleop.view import OperatorView

HEARTBEAT_S = 0.5  # [s] session time between repeats of unchanged phase/affordance messages


class ControllerFeed:
    """Publishes views at most every 1/`view_rate` [s] of session time (at once when the phase
    or the active arm changes), phase and affordances on change or every `HEARTBEAT_S`, and
    robot state at `state_rate` [Hz] once `attach`ed to a cell."""

    def __init__(
        self,
        bus: Bus,
        namespace: str,
        *,
        view_rate: float = 50.0,
        state_rate: float = 20.0,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.view_period = 1.0 / check_range(
            view_rate, field="transport.view_rate", low=1.0, high=1000.0, unit="Hz"
        )
        self.state_period = 1.0 / check_range(
            state_rate, field="transport.state_rate", low=0.1, high=1000.0, unit="Hz"
        )
        self.views = Outbox(bus, topic_key(namespace, TOPIC_VIEW), OPERATOR_VIEW, clock=clock)
        self.phases = Outbox(bus, topic_key(namespace, TOPIC_PHASE), PHASE, clock=clock)
        self.affordances = Outbox(
            bus, topic_key(namespace, TOPIC_AFFORDANCES), AFFORDANCES, clock=clock
        )
        self.states = Outbox(bus, topic_key(namespace, TOPIC_STATE), ROBOT_STATE, clock=clock)
        self._last_view_t = -1e18
        self._last_state_t = -1e18
        self._last_slow_t = -1e18
        self._last_key: tuple[Any, ...] | None = None

    def publish_view(self, view: OperatorView, *, force: bool = False) -> int | None:
        """Send `view` if it is due (or `force`); returns its seq, or None when not sent."""
        key = (
            view.phase,
            view.active_arm,
            view.part_released,
            len(view.candidates),
            len(view.arrows),
        )
        changed = key != self._last_key
        if changed or view.t - self._last_slow_t >= HEARTBEAT_S:
            self.phases.send(phase_status(view))
            self.affordances.send(affordances(view))
            self._last_slow_t = view.t
            self._last_key = key
        if not (force or changed) and view.t - self._last_view_t < self.view_period - 1e-9:
            return None
        self._last_view_t = view.t
        return self.views.send(view)

    def publish_state(self, state: RobotState) -> int:
        self._last_state_t = state.t
        return self.states.send(state)

    def state_due(self, t: float) -> bool:
        return t - self._last_state_t >= self.state_period - 1e-9

    def attach(self, cell: Any) -> None:
        """Publish `robot_state(cell)` at `state_rate` from a step hook of a `SimCell`."""

        def hook(c: Any) -> None:
            if self.state_due(c.t):
                self.publish_state(robot_state(c))

        cell.add_step_hook(hook)


def robot_state(cell: Any) -> RobotState:
    """Read a `SimCell` (or anything with `t`, `arms`, `grippers`, `T_world_site`) into a
    `RobotState`."""
    arms = {name: arm.read_state() for name, arm in cell.arms.items()}
    tcp = {name: cell.T_world_site(arm.tcp_site) for name, arm in cell.arms.items()}
    grippers = {name: g.read_state() for name, g in cell.grippers.items()}
    return RobotState(float(cell.t), arms, tcp, grippers)
