"""Heads-up display in the GUI panel: the result banner once the session has ended, session
phase and time (and whether it is paused), the active arm, wrist force and torque gauges
against the mount's limits, warnings and notes (the end-of-session window is the
controls', `controls.Controls.show_ended`).

Widgets: "hud/result", "hud/phase", "hud/<arm>/text", "hud/<arm>/force", "hud/<arm>/torque",
"hud/warnings", "hud/notes". A widget is re-sent only when what it shows changed.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from unsnap.viz import style
from unsnap.viz.backend import GuiBackend
from unsnap.viz.frame import ArmStatus, ViewerFrame

PHASE = "hud/phase"
WARNINGS = "hud/warnings"
NOTES = "hud/notes"
RESULT = "hud/result"


def gauge(value: float, limit: float) -> tuple[float, str]:
    """Bar percentage (0-100) and colour of `value` against `limit` (same unit)."""
    if not limit > 0:
        return 0.0, style.GAUGE_OK
    frac = max(0.0, float(value) / float(limit))
    color = (
        style.GAUGE_OVER
        if frac >= style.GAUGE_OVER_FRACTION
        else style.GAUGE_WARN
        if frac >= style.GAUGE_WARN_FRACTION
        else style.GAUGE_OK
    )
    return min(100.0, round(100.0 * frac, 0)), color


def phase_text(frame: ViewerFrame) -> str:
    arm = f" · active arm **{frame.active_arm}**" if frame.active_arm else ""
    paused = " · **PAUSED**" if frame.paused else ""
    shown = []
    n = sum(len(g) for g in frame.grasps)
    if n:
        shown.append(f"{n} grasp candidates")
    k = sum(len(d.steps) for d in frame.directions)
    if k:
        shown.append(f"{k} release arrow{'s' if k > 1 else ''}")
    aff = f"  \n{' · '.join(shown)}" if shown else ""
    return f"**Phase:** `{frame.phase}`  \nt = {frame.t:.2f} s{paused}{arm}{aff}"


def result_text(result: str) -> str:
    """The banner: a tick for success, a cross for anything else."""
    mark = "✔" if result.startswith("SUCCESS") else "✘"  # in DejaVu: no emoji font needed
    return f"### {mark} {result}"


def ended_text(result: str) -> str:
    return (
        f"**{result}**\n\nThe session is over: the arms hold where they stopped. When the "
        "viewer stops, this page loses its connection (the panel then says "
        '"Connecting..."); reload it once a new run serves again.'
    )


def arm_text(a: ArmStatus) -> str:
    mode = f" ({a.mode})" if a.mode else ""
    grip = "" if a.gripper_width is None else f" · gripper {a.gripper_width * 1000:.0f} mm"
    if a.tcp_position is not None:
        x, y, z = (1000.0 * float(v) for v in a.tcp_position)
        grip += f"  \nTCP ({x:.0f}, {y:.0f}, {z:.0f}) mm"
    gains = ""
    if a.stiffness is not None:
        gains = "  \nK " + " / ".join(f"{k:.0f}" for k in a.stiffness) + " N/m"
        if a.force_budget is not None:
            gains += f" · budget {a.force_budget:.0f} N"
    return (
        f"**{a.name}**{mode}{grip}  \n"
        f"|F| {a.force:.1f} / {a.force_limit:.0f} N · |τ| {a.torque:.2f} / {a.torque_limit:.1f} N m"
        f"{gains}"
    )


def warnings_text(warnings: Sequence[str]) -> str:
    if not warnings:
        return "no warnings"
    return "\n".join(f"- ⚠ {w}" for w in warnings)


def notes_text(notes: Sequence[str]) -> str:
    return "\n".join(f"- {n}" for n in notes)


class Hud:
    """The HUD widgets for the arms `arms` (fixed at start; unknown arms are ignored)."""

    def __init__(self, gui: GuiBackend, *, arms: Sequence[str]) -> None:
        self.gui = gui
        self.arms = tuple(arms)
        self._sent: dict[tuple[str, str], Any] = {}
        with gui.folder("Status"):
            gui.add_markdown(RESULT, "")
            gui.set(RESULT, visible=False)
            gui.add_markdown(PHASE, "**Phase:** `idle`")
            for arm in self.arms:
                gui.add_markdown(f"hud/{arm}/text", f"**{arm}**")
                gui.add_progress(f"hud/{arm}/force", 0.0, color=style.GAUGE_OK)
                gui.add_progress(f"hud/{arm}/torque", 0.0, color=style.GAUGE_OK)
            gui.add_markdown(WARNINGS, "no warnings")
            gui.add_markdown(NOTES, "")

    def _set(self, key: str, prop: str, value: Any) -> None:
        if self._sent.get((key, prop)) != value:
            self.gui.set(key, **{prop: value})
            self._sent[(key, prop)] = value

    def update(self, frame: ViewerFrame) -> None:
        self._set(PHASE, "content", phase_text(frame))
        for a in frame.arms:
            if a.name not in self.arms:
                continue
            self._set(f"hud/{a.name}/text", "content", arm_text(a))
            for kind, value, limit in (
                ("force", a.force, a.force_limit),
                ("torque", a.torque, a.torque_limit),
            ):
                pct, color = gauge(value, limit)
                self._set(f"hud/{a.name}/{kind}", "value", pct)
                self._set(f"hud/{a.name}/{kind}", "color", color)
        self._set(WARNINGS, "content", warnings_text(frame.warnings))
        self._set(NOTES, "content", notes_text(frame.notes))
        if frame.result is not None:
            self._set(RESULT, "content", result_text(frame.result))
        self._set(RESULT, "visible", frame.result is not None)
