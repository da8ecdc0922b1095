"""The recorder as a Tick subscriber: `TickRecorder(recorder)` turns the session's `Tick`
records into an episode's samples (`tick_sample`: the layout of teleop/recorder.py's
series) at the recorder's period. It reads the Tick only, never the session or the
simulator, so the simulated cell and the hardware cell record the same way.

Per arm: `obs/<arm>/q`, `dq`, `wrench_world`, `T_world_tcp` (the tick's start),
`obs/<arm>/gripper_width` (after the tick's step, as the monitors read it),
`action/<arm>/q_cmd`, `T_world_cmd`, `gripper_target` and, where the arm's controller has
the impedance tuner, `action/<arm>/admittance_gains` (3, 6), `admittance_frame` (3, 3) and
`force_budget`; `obs/hand/T_world_target` (NaN while the hand is lost), `grip_closed`;
`obs/phase` (the phase after the tick, an index into `Phase`); and, where the simulator
gives ground truth, `truth/<part>/pose` (position + quaternion wxyz, at the tick's start).
Camera frames (the recorder's frame sources) are rendered when the sample is taken, after
the tick's step.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from unsnap.geometry.se3 import matrix_to_quat
from unsnap.teleop.phases import Phase
from unsnap.teleop.recorder import EpisodeRecorder
from unsnap.teleop.tick import Tick

_PHASE_INDEX = {p: float(i) for i, p in enumerate(Phase)}
_NO_POSE = np.full((4, 4), np.nan)
_NO_POSE.flags.writeable = False


def tick_sample(tick: Tick) -> dict[str, Any]:
    """The episode sample of `tick` (keys as in the module docstring). A Tick received
    over the link lacks the commands and joint velocities: ValueError."""
    s: dict[str, Any] = {}
    for name, a in tick.arms.items():
        cmd = a.command
        if cmd is None or a.dq is None:
            raise ValueError(f"the Tick's arm {name!r} has no command or dq: not a local Tick")
        s[f"obs/{name}/q"] = a.q
        s[f"obs/{name}/dq"] = a.dq
        s[f"obs/{name}/wrench_world"] = a.wrench_world
        s[f"obs/{name}/gripper_width"] = a.gripper_width
        s[f"obs/{name}/T_world_tcp"] = a.T_world_tcp
        s[f"action/{name}/q_cmd"] = cmd.q
        s[f"action/{name}/T_world_cmd"] = cmd.T_world_cmd
        s[f"action/{name}/gripper_target"] = a.gripper_target
        tu = a.tuning
        if tu is not None:
            s[f"action/{name}/admittance_gains"] = tu.gains.as_array()
            s[f"action/{name}/admittance_frame"] = tu.frame
            s[f"action/{name}/force_budget"] = tu.budget
    hand = tick.hand
    s["obs/hand/T_world_target"] = (
        hand.T_world_target if hand is not None and hand.valid else _NO_POSE
    )
    s["obs/hand/grip_closed"] = float(hand is not None and hand.grip_closed)
    s["obs/phase"] = _PHASE_INDEX[tick.phase]
    if tick.truth is not None:
        for part, T in tick.truth.part_poses.items():
            s[f"truth/{part}/pose"] = np.concatenate([T[:3, 3], matrix_to_quat(T[:3, :3])])
    return s


class TickRecorder:
    """A session subscriber that records a sample of every Tick the `recorder` is due for
    (at most one per its period of session time; the final record an ended session
    publishes again at the same time is not recorded twice). A paused session's Ticks are
    not recorded (session time stands still; the record repeats the last tick's): the
    first tick after the resume is."""

    def __init__(self, recorder: EpisodeRecorder):
        self.recorder = recorder

    def __call__(self, tick: Tick) -> None:
        if not tick.paused and self.recorder.due(tick.t):
            self.recorder.record(tick.t, tick_sample(tick))
