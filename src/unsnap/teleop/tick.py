"""`Tick`: the one frozen record a session tick ends in (DESIGN §1). Everything downstream
(viewer, transport feed, experiment metrics, CLI progress, tests) subscribes to Ticks
(`Session.subscribe`) instead of reading the session's internals or the simulator, so the
simulated cell, the real cell and a remote operator station show the same scene.

A Tick is built from what the session already holds that tick (no extra device or simulator
reads): the arms' states read at the tick's start, the controllers' commands, the operator's
view and hand command, the part poses the session last read, the grippers and mount loads
as the monitors read them after the step, and the phase and verdict after it. Arrays are
shared, never copied: treat them as read-only. The records are named tuples (immutable,
and built about 4x faster than frozen dataclasses: a session builds one every 2 ms).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import NamedTuple

from unsnap.control.arm_controller import ArmCommand
from unsnap.control.impedance_tuner import TunerOutput
from unsnap.control.modes import ArmMode
from unsnap.geometry.se3 import F64
from unsnap.teleop.monitors import HookTruth, Verdict
from unsnap.teleop.phases import Phase, Transition
from unsnap.teleop.view import HandCommand, OperatorView


class ArmTick(NamedTuple):
    """One arm in one tick.

    q, dq: (7,) measured joint positions [rad] and velocities [rad/s] at the tick's start
    (dq None in a Tick received over the link); T_world_tcp: (4, 4) the TCP from the
    session's kinematics of q; mode: the controller's mode this tick; gripper_width [m],
    gripper_target [m] (the opening it moves toward) and gripper_force [N] (the grip force
    setting), as read after the step (nan where unread); wrench_world: (6,) external wrench at the mount [N, N m], gripper load
    compensated, world frame; mount_force: |F| at the mount as the monitors took it [N]
    (nan before they ran); command: the controller's output (joint command `q`, TCP
    command `T_world_cmd`, status flags), None in the record before the first tick; gains:
    the admittance's (M, D, K), (6,) each, in use [kg | kg m^2, N s/m | N m s/rad, N/m |
    N m/rad]; tuning: the impedance tuner's output in use (gains, task frame, force budget)
    where the arm's controller has a tuner, else None. A Tick received over the link
    (transport/tick_feed.py) has no command, tuning or dq (None): they stay with the
    controller.
    """

    name: str
    q: F64
    T_world_tcp: F64
    mode: ArmMode
    gripper_width: float
    gripper_force: float
    wrench_world: F64
    mount_force: float
    command: ArmCommand | None
    gains: tuple[F64, F64, F64] | None
    dq: F64 | None = None
    gripper_target: float = math.nan
    tuning: TunerOutput | None = None


class Selection(NamedTuple):
    """What the operator has picked among `OperatorView.candidates`: the candidate inside
    the hand's vicinity (`in_reach`) and the one the active arm is grasping or holds
    (`chosen`), as indices, or None."""

    in_reach: int | None = None
    chosen: int | None = None


class GroundTruth(NamedTuple):
    """What only the simulator knows, for metrics and the recorder: the parts' true poses
    (part -> (4, 4), read at the tick's start, when the arms were read) and the snap-fit
    hooks' states and forces as last read (None where no hook law runs)."""

    part_poses: Mapping[str, F64]
    hooks: HookTruth | None = None


class Tick(NamedTuple):
    """One control tick of a session.

    t: session time of the tick's start [s] (the state was read then); phase: after the
    tick's logic and monitors (`Session.last_tick` before the first tick: the cell as the
    session found it, never published); arms: name -> `ArmTick`; part_poses: part -> (4, 4) world
    pose as the session knows it, measured when `parts_measured` (a part the session has not
    read since stands where it was last read), else nominal (where the cell file and the
    assembly put it); view: the operator's screen (candidates, arrows, active arm, TCPs);
    selection: in reach / chosen among the view's candidates; hand: the operator's command
    (hand pose, grip); hand_target: (4, 4) the active arm's operator target x_hat after the
    clutch mapping (None: no valid hand, or the clutch let go this tick); release_force: the affordance's expected peak pull force on the
    target part [N] (nan if unknown); released_at: when the part came off [s] or None;
    verdict: why the session failed (a monitor's finding, an abort, a grasp given up),
    None while it runs or after a success; notes: the session's notes so far;
    truth: the simulator's ground truth, None on hardware (only metrics read it);
    transitions: the phase changes since the previous record (usually none); paused: the
    session is paused (`Session.pause`: session time stands still, the arms hold).
    """

    t: float
    phase: Phase
    arms: Mapping[str, ArmTick]
    part_poses: Mapping[str, F64]
    parts_measured: bool
    view: OperatorView
    selection: Selection
    hand: HandCommand | None
    hand_target: F64 | None
    release_force: float
    released_at: float | None = None
    verdict: Verdict | None = None
    notes: tuple[str, ...] = ()
    truth: GroundTruth | None = None
    transitions: tuple[Transition, ...] = ()
    paused: bool = False

    @property
    def active_arm(self) -> str:
        return self.view.active_arm
