"""Viewer frames from Tick records: `TickFrames.frame(tick)` is all a viewer draws of a
session, wherever the Tick comes from (the session's own thread, `viz.session_viewer`; a
TICK message over the link, `viz.remote_viewer`). The arms travel as joint angles and
gripper widths (the viewer poses its model), the parts as the poses the session knows; the
candidates, selection, arrows and hand target are the operator's view; the notes, the
verdict and the release time give the HUD, the banner and the released hooks.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from unsnap.control.modes import ArmMode
from unsnap.geometry.se3 import transform_inverse
from unsnap.models.hande import HANDE
from unsnap.teleop.tick import ArmTick, Tick
from unsnap.teleop.view import Arrow, Candidate
from unsnap.viz.frame import (
    ArmStatus,
    DirectionView,
    GraspCandidates,
    HandView,
    ViewerFrame,
)
from unsnap.viz.sources import direction_view

# Session notes that are information, not warnings: reachability counts, and what the
# operator station's controls did (teleop/transport/control.py).
INFO_NOTE = re.compile(
    r"candidates reachable$|(paused|resumed|impedance) from the operator station"
)
GHOST_OPENING = 0.01  # [m] jaw opening a ghost is drawn at when the candidate has none
WORLD = "world"  # the part name of scene content given in the world frame
T_TCP_FLANGE = transform_inverse(HANDE.T_flange_tcp())


def result_line(tick: Tick, target_part: str) -> str | None:
    """The banner's text once the session of `tick` has ended; None while it runs."""
    if not tick.phase.terminal:
        return None
    v = tick.verdict
    if v is None:
        rel = tick.released_at
        off = "" if rel is None else f", released at {rel:.2f} s"
        return f"SUCCESS: {target_part} taken off{off}"
    why = f" ({v.note})" if v.note and v.note != v.failure.value else ""
    return f"FAILED at {tick.t:.2f} s: {v.failure.value}{why}"


def candidates_view(candidates: tuple[Candidate, ...], arm: str) -> GraspCandidates:
    """The operator view's candidates (TCP poses in the world) as ghosts in the world
    frame (flange poses), for the arm that grasps them."""
    n = len(candidates)
    T = np.array([c.T_world_tcp @ T_TCP_FLANGE for c in candidates]).reshape(n, 4, 4)
    opening = np.array([c.width or GHOST_OPENING for c in candidates], dtype=float)
    quality = np.array([c.quality for c in candidates], dtype=float)
    return GraspCandidates(WORLD, T, opening, quality, arm=arm)


def arrows_view(
    arrows: tuple[Arrow, ...], part: str, peak_force: float, mates: tuple[str, ...] = ()
) -> DirectionView:
    """The operator view's disassembly arrows (world frame, chained) as one direction,
    drawn by the one length rule of every view (`viz.sources.display_steps`, as
    `unsnap view` draws the affordance's arrows): the arrows the session follows keep
    their own lengths. mates: the hooks they release (drawn released once all are)."""
    shown = tuple(a for a in arrows[:2] if a.length > 1e-12)
    return direction_view(
        mate=f"{part} pull",
        part=part,
        kind="diagonal" if len(shown) >= 2 else "horizontal",
        arrows=shown,
        peak_force=peak_force,
        mates=mates,
    )


def _stiffness(a: ArmTick) -> np.ndarray | None:
    """The translational K in use while the admittance acts (HYBRID), else None."""
    if a.gains is None or a.mode is not ArmMode.HYBRID:
        return None
    return np.asarray(a.gains[2][:3], dtype=float)


def _budget(a: ArmTick) -> float | None:
    """The impedance tuner's force budget [N] this tick, None without a tuner."""
    tuning = None if a.command is None else a.command.tuning
    return None if tuning is None else float(tuning.budget)


class TickFrames:
    """Turns Ticks into `ViewerFrame`s for one session: target_part (the banner, the arrows'
    label), the mounts' force_limit [N] and torque_limit [N m] (the gauges), and the hooks
    (mate names) drawn released once the part is off (the shipped assemblies' hooks all hold
    the part taken off). The candidate and arrow views are built once per new tuple (the
    session shares them across ticks)."""

    def __init__(
        self,
        *,
        target_part: str,
        force_limit: float,
        torque_limit: float,
        hooks: Sequence[str] = (),
    ):
        self.target_part = target_part
        self.force_limit = float(force_limit)
        self.torque_limit = float(torque_limit)
        self.hooks = tuple(hooks)
        self._cands: tuple[tuple[Candidate, ...], str, GraspCandidates | None] = ((), "", None)
        self._arrows: tuple[tuple[Arrow, ...], DirectionView | None] = ((), None)

    def frame(
        self,
        tick: Tick,
        *,
        candidates: tuple[Candidate, ...] | None = None,
        arrows: tuple[Arrow, ...] | None = None,
        paused: bool = False,
        notes: tuple[str, ...] = (),
        ended: bool = True,
    ) -> ViewerFrame:
        """The frame of `tick`; candidates / arrows: the operator view's when None; paused:
        shown paused also when the tick is not (a demo's pause waits before the next); notes:
        more information lines for the HUD; ended: show the result once the tick is
        terminal (False while a Reset replaces the session)."""
        arms = tuple(
            ArmStatus(
                name=name,
                wrench=a.wrench_world,
                force_limit=self.force_limit,
                torque_limit=self.torque_limit,
                mode=str(a.mode).upper(),
                gripper_width=a.gripper_width if np.isfinite(a.gripper_width) else None,
                tcp_position=a.T_world_tcp[:3, 3],
                stiffness=_stiffness(a),
                force_budget=_budget(a),
            )
            for name, a in tick.arms.items()
        )
        view = tick.view
        cands = view.candidates if candidates is None else candidates
        shown_arrows = view.arrows if arrows is None else arrows
        grasps: tuple[GraspCandidates, ...] = ()
        if cands:
            last, arm, g = self._cands
            if last is not cands or arm != view.active_arm or g is None:
                g = candidates_view(cands, view.active_arm)
                self._cands = (cands, view.active_arm, g)
            n = len(cands)
            sel = tick.selection
            grasps = (
                replace(
                    g,
                    in_reach=sel.in_reach
                    if sel.in_reach is not None and sel.in_reach < n
                    else None,
                    chosen=sel.chosen if sel.chosen is not None and sel.chosen < n else None,
                ),
            )
        directions: tuple[DirectionView, ...] = ()
        if shown_arrows:
            last_arrows, d = self._arrows
            if last_arrows is not shown_arrows or d is None:
                d = arrows_view(shown_arrows, self.target_part, tick.release_force, self.hooks)
                self._arrows = (shown_arrows, d)
            directions = (d,)
        hooks: dict[str, bool] = {}
        if tick.released_at is not None:
            hooks = dict.fromkeys(self.hooks, False)
        hand = None
        if tick.hand is not None:
            T_hand = tick.hand.T_world_target if tick.hand.valid else None
            hand = HandView(
                T_world_hand=T_hand, grip=float(tick.hand.grip_closed), target=tick.hand_target
            )
        info = tuple(n for n in tick.notes if INFO_NOTE.search(n)) + notes
        warnings = tuple(n for n in tick.notes if not INFO_NOTE.search(n))[-3:]
        return ViewerFrame(
            t=tick.t,
            phase=tick.phase.value,
            joints={name: a.q for name, a in tick.arms.items()},
            part_poses=tick.part_poses,
            arms=arms,
            active_arm=view.active_arm,
            hand=hand,
            grasps=grasps,
            directions=directions,
            hooks_engaged=hooks,
            warnings=warnings,
            notes=info,
            paused=paused or tick.paused,
            result=result_line(tick, self.target_part) if ended else None,
        )
