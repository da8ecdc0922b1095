"""Settings of one iiwa over FRI, validated (the `iiwa:` block of a cell file). No FRI
library is imported here."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from unsnap.models.hande import HANDE

FRI_SAMPLE_TIMES = (0.001, 0.002, 0.005, 0.01)  # [s] the send periods FRI offers
DEFAULT_FRI_PORT = 30200
RECEIVE_TIMEOUT_PERIODS = 5  # receive_timeout spans at least this many sample times


class WrenchEstimateConfig(BaseModel):
    """External wrench from external joint torques: f = pinv(J^T) tau_ext, low-passed, then a
    deadband on the force and torque magnitudes.

    cutoff_hz: first-order low-pass corner [Hz]. deadband_force [N], deadband_torque [N m]:
    magnitudes below these read as zero. damping: Tikhonov term of the pseudo-inverse (keeps
    it bounded near singular poses). torque_sign: +1 when tau_ext = J^T w for the wrench w
    the tool side applies to the flange (KUKA's convention), -1 to flip it.
    controller_load_compensated: the Sunrise load data of the gripper is active, so tau_ext
    excludes the gripper's weight; we add the weight of (tool_mass [kg], tool_com (3,) [m] in
    the flange frame) back so `wrench_mount` is untared, as on the simulator.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    cutoff_hz: float = Field(default=10.0, gt=0.0, le=500.0)
    deadband_force: float = Field(default=2.0, ge=0.0, le=50.0)
    deadband_torque: float = Field(default=0.5, ge=0.0, le=10.0)
    damping: float = Field(default=1e-3, ge=0.0, le=1.0)
    torque_sign: Literal[1, -1] = 1
    controller_load_compensated: bool = True
    tool_mass: float = Field(default=HANDE.total_mass, ge=0.0, le=14.0)
    tool_com: tuple[float, float, float] = (
        float(HANDE.center_of_mass[0]),
        float(HANDE.center_of_mass[1]),
        float(HANDE.center_of_mass[2]),
    )


class FRIConfig(BaseModel):
    """How to reach one iiwa's FRI session and how to guard its commands.

    host: the robot controller's (KONI) address; port: the UDP port of the FRI client
    (30200..30209). sample_time [s]: the FRI send period set in the Sunrise app (1, 2, 5 or
    10 ms). runner: "process" runs the FRI loop in its own process (pyFRI's `step()` holds
    the GIL while it waits for a packet, which would starve a thread-based control loop);
    "thread" runs it in a thread and is for test doubles only: `IiwaFRI.connect()` refuses it
    with the real bindings and a cell file cannot choose it. receive_timeout [s]: the
    longest wait for one FRI packet, the first included (the UDP receive timeout of the
    bindings' `UdpConnection`): a silent robot ends the FRI loop with an error naming its
    address instead of blocking forever; start the Sunrise app's FRI session first.
    connect_timeout [s]: wait for the FRI loop's first state (the process runner's start
    included) and, in a teleop session, for COMMANDING_ACTIVE. stale_timeout [s]: a state
    older than this is an error. command_timeout [s]: a goal
    older than this is dropped and the arm brakes to a stop. position_margin [rad]: the
    command guard stays this far inside the joint limits; velocity_scale: fraction of the
    rated joint speeds it allows; max_acceleration [rad/s^2]. realtime_priority: SCHED_FIFO
    priority (1-99) for the FRI loop's process, or None; needs CAP_SYS_NICE (or an rtprio
    limit), else a warning is logged and the loop runs at normal priority.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    host: str | None = "192.170.10.2"
    port: int = Field(default=DEFAULT_FRI_PORT, ge=1, le=65535)
    sample_time: float = 0.005
    runner: Literal["process", "thread"] = "process"
    receive_timeout: float = Field(default=1.0, gt=0.0, le=60.0)
    connect_timeout: float = Field(default=10.0, gt=0.0, le=120.0)
    stale_timeout: float = Field(default=0.1, gt=0.0, le=5.0)
    command_timeout: float = Field(default=0.2, gt=0.0, le=5.0)
    position_margin: float = Field(default=0.035, ge=0.0, le=0.5)
    velocity_scale: float = Field(default=0.9, gt=0.0, le=1.0)
    max_acceleration: float = Field(default=6.0, gt=0.0, le=100.0)
    realtime_priority: int | None = Field(default=None, ge=1, le=99)
    wrench: WrenchEstimateConfig = WrenchEstimateConfig()

    @field_validator("sample_time")
    @classmethod
    def _fri_period(cls, v: float) -> float:
        for s in FRI_SAMPLE_TIMES:
            if abs(v - s) < 1e-9:
                return s
        raise ValueError(
            f"sample_time {v:g} s is not an FRI send period; use one of "
            f"{', '.join(f'{s:g}' for s in FRI_SAMPLE_TIMES)} s"
        )

    @model_validator(mode="after")
    def _timeout_spans_periods(self) -> FRIConfig:
        if self.receive_timeout < RECEIVE_TIMEOUT_PERIODS * self.sample_time - 1e-12:
            raise ValueError(
                f"receive_timeout {self.receive_timeout:g} s is shorter than "
                f"{RECEIVE_TIMEOUT_PERIODS} FRI periods ({self.sample_time:g} s each): one late "
                "packet would end the session"
            )
        return self

    def receive_timeout_ms(self) -> int:
        """The receive timeout as `UdpConnection(receiveTimeout)` takes it [ms] (never 0,
        which would mean waiting forever)."""
        return max(1, round(self.receive_timeout * 1000.0))

    def robot_address(self) -> str:
        """The robot's address as messages name it."""
        where = self.host if self.host is not None else "any controller"
        return f"{where}:{self.port}"
