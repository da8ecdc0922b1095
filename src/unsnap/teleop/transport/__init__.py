"""Operator station and robot controller on two machines (DESIGN §4.9): versioned JSON
messages over zenoh (peer mode, explicit endpoints, no scouting), with staleness checks that
make the robot hold when the hand stream is stale or lost.

- `messages`: the five message schemas (hand command; view, robot state, phase, affordances).
- `config`: `LinkConfig` (endpoints, namespace, timeout), `FreshnessConfig` (staleness).
- `bus`: `ZenohBus` (zenoh imported lazily; extra `unsnap[zenoh]`) and `MemoryBus`.
- `remote_operator`: `RemoteOperator`, the controller's operator source.
- `station`: `OperatorStation`, the operator side that runs a local operator source.

Nothing here imports zenoh until a `ZenohBus` is opened.
"""

from unsnap.teleop.transport.bus import Bus, MemoryBus, ZenohBus
from unsnap.teleop.transport.config import FreshnessConfig, LinkConfig
from unsnap.teleop.transport.errors import LinkError, MessageError, PeerUnreachableError
from unsnap.teleop.transport.freshness import HoldReason, LinkEvent
from unsnap.teleop.transport.messages import (
    AFFORDANCES,
    HAND_COMMAND,
    OPERATOR_VIEW,
    PHASE,
    ROBOT_STATE,
    SCHEMAS,
    Affordances,
    PhaseStatus,
    RobotState,
)
from unsnap.teleop.transport.remote_operator import RemoteOperator
from unsnap.teleop.transport.station import OperatorStation, StationReport

__all__ = [
    "AFFORDANCES",
    "HAND_COMMAND",
    "OPERATOR_VIEW",
    "PHASE",
    "ROBOT_STATE",
    "SCHEMAS",
    "Affordances",
    "Bus",
    "FreshnessConfig",
    "HoldReason",
    "LinkConfig",
    "LinkError",
    "LinkEvent",
    "MemoryBus",
    "MessageError",
    "OperatorStation",
    "PeerUnreachableError",
    "PhaseStatus",
    "RemoteOperator",
    "RobotState",
    "StationReport",
    "ZenohBus",
]
