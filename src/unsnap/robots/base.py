"""The Robot/Gripper contract every backend implements (simulation and hardware alike).

Narrow on purpose (lerobot-style): connect, read the state, send a command and get back
what was actually sent after the backend's own limits, disconnect. Units are SI: joint
positions [rad], widths [m], forces [N]. A wrench is (force [N], torque [N m]).
"""

from __future__ import annotations

import abc
from dataclasses import dataclass, field
from types import TracebackType

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class ArmState:
    """One reading of an arm.

    t: time [s] of the reading on the backend's clock.
    q, dq: (n,) joint positions [rad] and velocities [rad/s].
    q_cmd: (n,) the joint position setpoint the servo is tracking now [rad].
    wrench_mount: (6,) wrench the tool side applies to the flange (the gripper mount),
        in the F/T sensor frame, about the sensor origin, untared [N, N m].
    """

    t: float
    q: F64
    dq: F64
    q_cmd: F64
    wrench_mount: F64


@dataclass(frozen=True)
class JointCommandResult:
    """What a joint command became after the backend's limits.

    requested: (n,) what the caller asked for [rad].
    sent: (n,) the goal actually accepted, after clipping to the joint limits [rad].
    clipped: (n,) True where the joint limit changed the request.
    rate_limited: True when the goal is farther than one cycle at the joint speed limits,
        so the backend approaches it at bounded speed instead of jumping.
    rejected: True when the request was refused outright (non-finite values); the arm holds.
    """

    requested: F64
    sent: F64
    clipped: NDArray[np.bool_]
    rate_limited: bool = False
    rejected: bool = False
    reason: str = ""

    @property
    def any_clipped(self) -> bool:
        return bool(np.any(self.clipped))


@dataclass(frozen=True)
class GripperState:
    """One reading of a parallel gripper.

    width: current opening between the finger pads [m].
    target_width: the opening it is moving toward [m].
    force_limit: grip force setting [N].
    object_detected: the fingers stopped on something before reaching the target.
    moving: the fingers are still travelling.
    fault: empty when healthy, else a short description.
    """

    t: float
    width: float
    target_width: float
    force_limit: float
    object_detected: bool
    moving: bool
    fault: str = ""


@dataclass(frozen=True)
class GripperCommandResult:
    width: float
    speed: float
    force: float
    clipped: bool
    reason: str = ""


@dataclass(frozen=True)
class ArmLimits:
    """Joint limits of one arm: (n,) arrays [rad], [rad/s], [N m]."""

    lower: F64
    upper: F64
    velocity: F64
    torque: F64 = field(default_factory=lambda: np.zeros(0))

    @property
    def n(self) -> int:
        return int(self.lower.shape[0])


class _Device(abc.ABC):
    """connect/disconnect plus context-manager use."""

    @abc.abstractmethod
    def connect(self) -> None: ...

    @abc.abstractmethod
    def disconnect(self) -> None: ...

    @property
    @abc.abstractmethod
    def is_connected(self) -> bool: ...

    def __enter__(self):
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.disconnect()


class Robot(_Device):
    """One arm with a wrist force/torque sensor, commanded in joint positions."""

    name: str

    @property
    @abc.abstractmethod
    def limits(self) -> ArmLimits: ...

    @abc.abstractmethod
    def read_state(self) -> ArmState: ...

    @abc.abstractmethod
    def send_joint_command(self, q: ArrayLike) -> JointCommandResult:
        """Set the joint position goal [rad]. Values outside the joint limits are clipped;
        non-finite values are rejected and the arm holds where it is."""

    def hold(self) -> JointCommandResult:
        """Stop where the arm is now: the goal becomes the measured joints. Backends with
        a better stop (a brake ramp, a controller-side hold) override it."""
        return self.send_joint_command(self.read_state().q)


class Gripper(_Device):
    """A parallel-jaw gripper."""

    name: str
    max_width: float
    min_force: float
    max_force: float
    max_speed: float

    @abc.abstractmethod
    def move(self, width: float, speed: float, force: float) -> GripperCommandResult:
        """Move toward `width` [m] at `speed` [m/s], squeezing with at most `force` [N].
        Out-of-range values are clipped and the result says so."""

    @abc.abstractmethod
    def read_state(self) -> GripperState: ...

    def open(self, speed: float | None = None, force: float | None = None) -> GripperCommandResult:
        return self.move(
            self.max_width,
            self.max_speed if speed is None else speed,
            self.min_force if force is None else force,
        )

    def close(self, speed: float | None = None, force: float | None = None) -> GripperCommandResult:
        return self.move(
            0.0,
            self.max_speed if speed is None else speed,
            self.max_force if force is None else force,
        )


def clip_gripper_command(
    g: Gripper, width: float, speed: float, force: float
) -> GripperCommandResult:
    """Clip a gripper command to the gripper's ranges; NaN becomes a refusal (hold)."""
    vals = np.array([width, speed, force], dtype=float)
    if not np.all(np.isfinite(vals)):
        return GripperCommandResult(float("nan"), 0.0, 0.0, True, "non-finite gripper command")
    w = float(np.clip(width, 0.0, g.max_width))
    s = float(np.clip(speed, 0.0, g.max_speed))
    f = float(np.clip(force, g.min_force, g.max_force))
    clipped = (w, s, f) != (float(width), float(speed), float(force))
    return GripperCommandResult(
        w, s, f, clipped, "clipped to the gripper's range" if clipped else ""
    )
