"""The session's failure monitors, run once per control tick after the simulation step:
e-stop, mount overload, range of motion, gripper fault, slip, snap-fit damage and timeout,
with the peak loads they see along the way."""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from unsnap.control.arm_controller import ArmCommand
from unsnap.control.fast_so3 import rotvec_between
from unsnap.control.kinematics import ArmKinematics
from unsnap.robots.base import GripperState
from unsnap.robots.cell import CellBackend
from unsnap.robots.ft import ToolLoadCompensation
from unsnap.teleop.grasping import Grasp
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.session_config import SessionConfig

# Slip without part tracking: the fingers closed by more than this [m] since the grasp
# settled (the part slid out from between them).
SLIP_WIDTH = 0.002


@dataclass(frozen=True)
class HookTruth:
    """Ground truth of the snap-fits from the simulator (names -> state, force [N]);
    total: the hooks' force holding the part being taken off back against the pull, the
    sum of their forces along minus the pull direction [N] (nan where not given)."""

    states: dict[str, str]
    forces: dict[str, float]
    total: float = math.nan


@dataclass(frozen=True)
class Verdict:
    """A monitor's finding: the session fails for `failure`, with `note` ("" for the
    failure's own wording)."""

    failure: Failure
    note: str = ""


class Monitors:
    """The per-tick checks of one session and the peaks they record.

    backend: what the session runs on; arm_names: its arms; compensation and kinematics:
    the session's own gripper-load compensation and measured-joint kinematics per arm
    (shared, not copied: a tare or a joint update there is seen here); bodies: part ->
    simulator body; with_hooks: whether snap-fit truth will be given (else peak_hook is nan).

    peak_force [N] / peak_torque [N m]: largest mount load per arm; peak_by_phase:
    (arm, phase value) -> largest mount force [N]; peak_hook: largest single snap-fit
    force [N]; peak_release: largest total snap-fit force on the part taken off [N] (the
    release force the simulation measured; nan without hook truth). force [N] and grippers:
    the mount force and gripper state per arm as the last `check` read them (what the
    session's Tick reports; an arm a failing check did not reach keeps its earlier value).
    """

    def __init__(
        self,
        backend: CellBackend,
        *,
        arm_names: Sequence[str],
        compensation: Mapping[str, ToolLoadCompensation],
        kinematics: Mapping[str, ArmKinematics],
        bodies: Mapping[str, str],
        with_hooks: bool,
    ):
        self.backend = backend
        self.arm_names = list(arm_names)
        self.compensation = compensation
        self.kinematics = kinematics
        self.bodies = dict(bodies)
        self.peak_force = dict.fromkeys(self.arm_names, 0.0)
        self.peak_by_phase: dict[tuple[str, str], float] = {}
        self.peak_torque = dict.fromkeys(self.arm_names, 0.0)
        self.peak_hook = 0.0 if with_hooks else math.nan
        self.peak_release = math.nan
        self.force = dict.fromkeys(self.arm_names, math.nan)
        self.grippers: dict[str, GripperState] = {}

    def check(
        self,
        now: float,
        phase: Phase,
        *,
        config: SessionConfig,
        commands: Mapping[str, ArmCommand],
        held: Mapping[str, Grasp],
        estop: bool = False,
        hook_truth: Callable[[], HookTruth] | None = None,
    ) -> Verdict | None:
        """The first failure found at session time `now` [s] in `phase`, else None.

        commands: this tick's command per arm; held: the settled grasps per arm; estop:
        the operator pressed it; hook_truth: the snap-fits' states and forces, if known.
        """
        m = config.monitors
        if estop:
            return Verdict(Failure.ESTOP)
        grip: dict[str, GripperState] = {}  # one reading per gripper and tick
        for name in self.arm_names:
            exact = self.backend.mount_load(name)
            if exact is not None:
                w, R = exact
            else:
                # What hardware has: the wrist sensor's reading, less the gripper's weight.
                st = self.backend.arms[name].read_state()
                kin = self.kinematics[name]
                kin.update(st.q)
                w, R = st.wrench_mount, kin.T_world_ft()[:3, :3]
            fx, fy, fz, tx, ty, tz = (w - self.compensation[name].weight_wrench(R)).tolist()
            f = math.sqrt(fx * fx + fy * fy + fz * fz)
            tq = math.sqrt(tx * tx + ty * ty + tz * tz)
            self.force[name] = f
            self.peak_force[name] = max(self.peak_force[name], f)
            key = (name, phase.value)
            self.peak_by_phase[key] = max(self.peak_by_phase.get(key, 0.0), f)
            self.peak_torque[name] = max(self.peak_torque[name], tq)
            if f > m.mount_force_limit or tq > m.mount_torque_limit:
                return Verdict(
                    Failure.MOUNT_OVERLOAD, f"{name}: {f:.0f} N, {tq:.1f} N m at the mount"
                )
            if commands[name].status.range_of_motion_exceeded:
                return Verdict(Failure.RANGE_OF_MOTION, f"{name} at a joint limit or singularity")
            grip[name] = self.grippers[name] = gs = self.backend.grippers[name].read_state()
            if gs.fault:
                return Verdict(Failure.HARDWARE_FAULT, f"{name} gripper: {gs.fault}")
        for name, g in held.items():
            verdict = self._slip(name, g, grip[name], config)
            if verdict is not None:
                return verdict
        if hook_truth is not None:
            h = hook_truth()
            if h.forces:
                self.peak_hook = max(self.peak_hook, max(h.forces.values()))
            if not math.isnan(h.total):
                self.peak_release = (
                    h.total if math.isnan(self.peak_release) else max(self.peak_release, h.total)
                )
            damaged = [k for k, s in h.states.items() if s == "damaged"]
            if damaged:
                return Verdict(Failure.SNAPFIT_DAMAGED, ", ".join(damaged))
        if now > config.timeout:
            return Verdict(Failure.TIMEOUT, f"after {config.timeout:.0f} s in phase {phase.value}")
        return None

    def _slip(self, name: str, g: Grasp, gs: GripperState, config: SessionConfig) -> Verdict | None:
        """Has the part held by arm `name` slipped out of grasp `g`? gs: its gripper now."""
        m = config.monitors
        T_now = self.backend.grasp_pose(name, self.bodies[g.part])
        if g.T_part_tcp is None or T_now is None:
            # No part tracking: the fingers closing on from where the grasp settled
            # means the part slid out from between them. (The object-detected flag
            # flickers while pads creep under load: it is not a slip signal.)
            closed_by = g.width - gs.width
            if closed_by > SLIP_WIDTH:
                return Verdict(
                    Failure.SLIPPED,
                    f"{g.part} lost by the {name} gripper: it closed by "
                    f"{closed_by * 1000:.1f} mm since the grasp",
                )
            return None
        # Slip is measured at the grasp: how far the TCP has moved over the part's
        # surface, and how far the part has turned in the fingers.
        dx, dy, dz = (T_now[:3, 3] - g.T_part_tcp[:3, 3]).tolist()
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        a = math.hypot(*rotvec_between(T_now[:3, :3], g.T_part_tcp[:3, :3]))
        if d > m.slip_distance or a > m.slip_angle:
            return Verdict(
                Failure.SLIPPED,
                f"{g.part} moved {d * 1000:.0f} mm / {math.degrees(a):.0f} deg in the {name} gripper",
            )
        return None
