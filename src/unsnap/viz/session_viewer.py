"""Feed a running `Session` to the browser viewer (viz/) and its controls back to the
session. The session never waits for the viewer: frames are built only when the viewer is
due (its own rate), and the viewer draws them in its own thread."""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from unsnap.geometry.se3 import transform_inverse
from unsnap.teleop.session import T_FLANGE_TCP, Session
from unsnap.viz.controls import EStop, Pause, Start
from unsnap.viz.frame import (
    ArmStatus,
    BodyPoses,
    DirectionView,
    GraspCandidates,
    HandView,
    ViewerFrame,
)


class SessionViewer:
    """Draw `session` in `viewer` (a `unsnap.viz.viewer.Viewer`); call `attach()` once."""

    def __init__(self, session: Session, viewer: Any):
        self.session = session
        self.viewer = viewer
        self.paused = False
        c = session.config
        self._grasps: dict[str, GraspCandidates] = {}
        for part, a in session.affordances.items():
            n = len(a.quality)
            opening = a.opening if a.opening is not None else np.full(n, 0.01)
            arm = c.fixation_arm if part == c.fixation_part else c.disassembly_arm
            self._grasps[part] = GraspCandidates(
                part, a.T_part_gripper, opening, a.quality, arm=arm
            )
        self._directions = self._arrows()

    def _arrows(self) -> tuple[DirectionView, ...]:
        c = self.session.config
        a = self.session.affordances[c.target_part]
        if not a.arrows:
            return ()
        steps = np.array([ar.direction * ar.length for ar in a.arrows])
        return (
            DirectionView(
                mate=f"{c.target_part} pull",
                part=c.target_part,
                origin=a.arrows[0].start,
                steps=steps[:2],
                kind="diagonal" if len(steps) >= 2 else "horizontal",
                peak_force=float(a.peak_force),
            ),
        )

    def attach(self) -> None:
        self.session.on_tick = self._on_tick

    def frame(self) -> ViewerFrame:
        s = self.session
        c = s.config
        arms = []
        for name in s.arm_names:
            cmd = s._last_cmd.get(name)
            w = s.last_wrenches.get(name, np.zeros(6))
            arms.append(
                ArmStatus(
                    name=name,
                    wrench=w,
                    force_limit=c.monitors.mount_force_limit,
                    torque_limit=c.monitors.mount_torque_limit,
                    mode=str(cmd.status.mode).upper() if cmd is not None else "",
                    gripper_width=s.cell.grippers[name].read_state().width,
                )
            )
        grasps = []
        active_part = s._part_for(s.active_arm)
        for part, g in self._grasps.items():
            in_reach = None
            if part == active_part and s._selector is not None and s._selector.current is not None:
                in_reach = s._selector.current.index
            chosen = None
            held = next((h for h in s._held.values() if h.part == part), None) or (
                s._grasp if s._grasp is not None and s._grasp.part == part else None
            )
            if held is not None:
                T_part = transform_inverse(s._T_part0[part])
                T = T_part @ held.T_world_tcp @ transform_inverse(T_FLANGE_TCP)
                d = np.linalg.norm(g.T_part_gripper[:, :3, 3] - T[:3, 3], axis=1)
                chosen = int(np.argmin(d)) if len(d) else None
            grasps.append(replace(g, in_reach=in_reach, chosen=chosen))
        hooks: dict[str, bool] = {}
        if s.hook_truth is not None:
            hooks = {k: v == "engaged" for k, v in s.hook_truth().states.items()}
        hand = None
        if s.last_hand is not None:
            T_hand = s.last_hand.T_world_target if s.last_hand.valid else None
            hand = HandView(T_world_hand=T_hand, grip=float(s.last_hand.grip_closed), target=T_hand)
        warnings = tuple(s.notes[-3:])
        if s.log.failure is not None:
            warnings = (f"FAILED: {s.log.failure.value}", *warnings)
        return ViewerFrame(
            t=s.t,
            phase=s.phase.value,
            bodies=BodyPoses.capture(s.cell.data),
            arms=tuple(arms),
            active_arm=s.active_arm,
            hand=hand,
            grasps=tuple(grasps),
            directions=self._directions,
            hooks_engaged=hooks,
            warnings=warnings,
        )

    def _on_tick(self, session: Session) -> None:
        for cmd in self.viewer.commands.drain():
            if isinstance(cmd, EStop):
                session.estop()
            elif isinstance(cmd, Pause):
                self.paused = True
            elif isinstance(cmd, Start):
                self.paused = False
        if self.viewer.commands.estop.is_set():
            session.estop()
        if self.viewer.due() or session.phase.terminal:
            self.viewer.submit(self.frame())
