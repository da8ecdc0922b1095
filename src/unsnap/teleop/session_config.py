"""Configuration of a teleoperation session: which method (arms, affordance, controller),
which parts, rates, limits and monitors."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from unsnap.affordance.selection import SelectionConfig
from unsnap.errors import ConfigError, check_range


@dataclass(frozen=True)
class MonitorConfig:
    """Thresholds of the failure monitors.

    slip_distance [m] / slip_angle [rad]: motion of a grasped part relative to its gripper
    that counts as slipping out. mount_force_limit [N] / mount_torque_limit [N m]: the
    gripper mount's rating; a physical load above it breaks the mount. settle_time [s]:
    the grasp settles this long before its reference pose is taken and the F/T is tared.
    """

    slip_distance: float = 0.015
    slip_angle: float = math.radians(10.0)
    # The mount's rating: a Hand-E on an ISO 50 coupling with a wrist F/T sensor (the
    # 3D-printed or light mounts of teleoperation cells are often weaker).
    mount_force_limit: float = 150.0
    mount_torque_limit: float = 25.0
    settle_time: float = 0.5

    def __post_init__(self) -> None:
        check_range(
            self.slip_distance,
            field="monitors.slip_distance",
            low=0.0,
            low_inclusive=False,
            high=1.0,
            unit="m",
        )
        check_range(
            self.slip_angle,
            field="monitors.slip_angle",
            low=0.0,
            low_inclusive=False,
            high=math.pi,
            unit="rad",
        )
        check_range(
            self.mount_force_limit,
            field="monitors.mount_force_limit",
            low=0.0,
            low_inclusive=False,
            unit="N",
        )
        check_range(
            self.mount_torque_limit,
            field="monitors.mount_torque_limit",
            low=0.0,
            low_inclusive=False,
            unit="N m",
        )


@dataclass(frozen=True)
class SessionConfig:
    """A session's method and parameters.

    dual_arm: a fixation arm grasps and locks the housing first (else only the
    disassembly arm works and the housing rests free on the table).
    affordance: grasp candidates and arrows are shown and the gripper snaps to a candidate
    in reach; without it the operator grasps where the hand is by closing it.
    hybrid: the disassembly arm pulls under the admittance (HYBRID) controller; else
    POSITION control with the mount wrench only monitored (the paper's baseline).
    control_period [s]: controller rate (the physics steps at the cell's timestep).
    timeout [s]: the session fails after this much session time.
    pull_orientation: "hold" (from the grasp on, the pulling arm keeps the grasp's
    orientation and the hand commands its translation; only the admittance turns the
    gripper, under the torque the mates put on the part) or "hand" (the hand's orientation
    too). A hand tracker's orientation jitters by 1-2 deg (sd); passed on to a gripper
    pinching a part that its snap-fits still hold, it rocks the part between the pads
    (measured: the pinched lip of the built-in cover tips onto the pads' edges and
    ratchets round, the "object slipped" failure), while the release directions are
    translations.
    pull_guide: with the affordance shown, the pulling arm goes along the arrows and the
    hand sets only how far (`teleop/pull_guide.py`: the hand's sideways error would push
    the cover's flanges against the housing's walls and jam it like a drawer).
    autotune: the pulling arm's admittance gains come from the impedance tuner
    (`control/impedance_tuner.py`: the affordance's release force and direction, the
    mount's rating and the stiffness the wrist measures), not the fixed defaults; needs
    `hybrid`.
    """

    dual_arm: bool = True
    affordance: bool = True
    hybrid: bool = True
    fixation_arm: str = "left"
    disassembly_arm: str = "right"
    fixation_part: str = "housing"
    target_part: str = "front_cover"
    control_period: float = 0.002
    timeout: float = 40.0
    snap_dwell: float = 0.25  # [s] a candidate stays in reach this long before the snap
    pregrasp_distance: float = 0.05  # [m] back along the approach before moving in
    insert_backoff: float = 0.002  # [m] stop this short of the planned grasp depth
    align_tolerance: tuple[float, float] = (0.003, math.radians(3.0))  # [m], [rad]
    align_timeout: float = 4.0  # [s]
    grip_force: float = 100.0  # [N]
    grip_speed: float = 0.08  # [m/s]
    grasp_attempts: int = 3
    release_distance: float = 0.03  # [m] the part is off when this far from its seat
    done_after_release: float = 0.5  # [s]
    selection: SelectionConfig = field(default_factory=SelectionConfig)
    monitors: MonitorConfig = field(default_factory=MonitorConfig)
    record_period: float = 0.002  # [s] every control tick: a replay then reproduces the run exactly
    reachable_only: bool = True  # show only candidates the arm's IK can reach
    pull_orientation: str = "hold"
    pull_guide: bool = True
    autotune: bool = False

    def __post_init__(self) -> None:
        check_range(self.control_period, field="control_period", low=1e-4, high=0.05, unit="s")
        check_range(self.timeout, field="timeout", low=0.0, low_inclusive=False, unit="s")
        check_range(
            self.grip_force, field="grip_force", low=0.0, low_inclusive=False, high=500.0, unit="N"
        )
        if self.pull_orientation not in ("hold", "hand"):
            raise ConfigError(
                f"{self.pull_orientation!r} is not one of hold, hand", field="pull_orientation"
            )
        if self.autotune and not self.hybrid:
            raise ConfigError("the impedance tuner needs hybrid control", field="autotune")
        if self.dual_arm and self.fixation_arm == self.disassembly_arm:
            raise ConfigError("the two arms must differ", field="fixation_arm")

    @property
    def method(self) -> str:
        """The paper's name for this combination, or a descriptive one."""
        names = {
            (False, True, False): "baseline",
            (False, True, True): "comparison",
            (True, True, True): "proposed",
        }
        key = (self.dual_arm, self.affordance, self.hybrid)
        name = names.get(
            key,
            "{}-{}-{}".format(
                "dual" if self.dual_arm else "single",
                "affordance" if self.affordance else "no_affordance",
                "hybrid" if self.hybrid else "position",
            ),
        )
        if self.autotune:
            return "autotune" if name == "proposed" else f"{name}-autotune"
        return name
