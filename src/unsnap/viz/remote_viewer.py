"""The browser viewer on the operator station: the controller's session drawn from the TICK
messages it publishes (`teleop.transport.tick_feed`) and its AFFORDANCES messages (the
candidates and arrows, sent when they change), so the operator on another machine sees the
scene the controller's own viewer shows (DESIGN §1).

    remote = RemoteViewer(bus, namespace, assembly=asm, port=8080)
    remote.start()            # a thread: builds the viewer at the first TICK, then draws
    ...                       # (the station answers views meanwhile)
    remote.close()

The viewer's model is built from `assembly` and the arms' mounts (`scene_model.cell_model`):
those the station is given (the simulated cell's, or a cell file's), at once, so a page can
be open before the session starts; else those the first TICK names. A TICK from arms that
stand elsewhere is drawn with a warning that says so.

Controls: E-STOP (with `estop=True`) sends an ESTOP message (teleop/transport/estop.py);
with `controls=True` the page also shows the controls the controller's TICKs say it handles
from the station (Pause / Resume; the impedance sliders, which start at the tuned arm's
gains as the TICKs give them and follow what runs), and each change sends the state the
operator asks for as a CONTROL message (teleop/transport/control.py). Reset and Active
arm are never shown: the controller's run ends with its session, and its phase decides
the arm.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np

from unsnap.robots.cell import ArmMount
from unsnap.teleop.impedance import ImpedanceParams
from unsnap.teleop.session_config import MonitorConfig
from unsnap.teleop.transport.bus import Bus
from unsnap.teleop.transport.channels import Inbox, Outbox, Received
from unsnap.teleop.transport.config import (
    TOPIC_AFFORDANCES,
    TOPIC_CONTROL,
    TOPIC_ESTOP,
    TOPIC_TICK,
    topic_key,
)
from unsnap.teleop.transport.control import CONTROL, ControlRequest
from unsnap.teleop.transport.estop import ESTOP, EStopRequest
from unsnap.teleop.transport.messages import AFFORDANCES, Affordances
from unsnap.teleop.transport.tick_feed import TICK, RemoteTick
from unsnap.viz.controls import ESTOP as ESTOP_CONTROL
from unsnap.viz.controls import IMPEDANCE, PAUSE, EStop, Pause, SetImpedance, Start, gains_note
from unsnap.viz.tick_frames import TickFrames

POLL_S = 0.1  # [s] how long the drawing thread waits for a TICK before looking again


def _same_candidates(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    return len(a) == len(b) and all(
        x.quality == y.quality and np.array_equal(x.T_world_tcp, y.T_world_tcp)
        for x, y in zip(a, b, strict=True)
    )


def _same_arrows(a: tuple[Any, ...], b: tuple[Any, ...]) -> bool:
    return len(a) == len(b) and all(
        x.length == y.length
        and np.array_equal(x.start, y.start)
        and np.array_equal(x.direction, y.direction)
        for x, y in zip(a, b, strict=True)
    )


class RemoteViewer:
    """Draws the TICKs arriving on `bus` under `namespace` in a `Viewer` built at the first
    one. assembly: what the controller takes apart (its parts are drawn; default the
    built-in unit); port / host / headless / rate_hz: as `Viewer`'s; on_ready(url): called
    once the viewer is up (the CLI prints the address); mounts: where the arms stand (None:
    build the viewer at the first TICK, from its mounts); estop: show E-STOP, which sends
    an ESTOP message to the controller (`estops_sent` counts them); controls: show the
    controls the controller offers (see the module docstring; `controls_sent` counts the
    CONTROL messages)."""

    def __init__(
        self,
        bus: Bus,
        namespace: str,
        *,
        assembly: Any,
        port: int = 8080,
        host: str = "127.0.0.1",
        headless: bool = False,
        rate_hz: float = 20.0,
        on_ready: Callable[[str | None], None] | None = None,
        mounts: Sequence[ArmMount] | None = None,
        estop: bool = False,
        controls: bool = False,
    ):
        self.assembly = assembly
        self.ticks: Inbox[RemoteTick] = Inbox(bus, topic_key(namespace, TOPIC_TICK), TICK)
        self.affordances: Inbox[Affordances] = Inbox(
            bus, topic_key(namespace, TOPIC_AFFORDANCES), AFFORDANCES
        )
        self._estop: Outbox[EStopRequest] | None = (
            Outbox(bus, topic_key(namespace, TOPIC_ESTOP), ESTOP) if estop else None
        )
        self.estops_sent = 0
        self._control: Outbox[ControlRequest] | None = (
            Outbox(bus, topic_key(namespace, TOPIC_CONTROL), CONTROL) if controls else None
        )
        self.controls_sent = 0
        self.asked = ControlRequest(0.0)  # what the operator asks for, as last sent
        self._groups: tuple[str, ...] = ()  # the control groups shown
        self._gains_shown: Any = None
        self._viewer_kw = dict(port=port, host=host, headless=headless, rate_hz=rate_hz)
        self.on_ready = on_ready
        self.viewer: Any = None
        self.frames: TickFrames | None = None
        self.drawn = 0  # frames handed to the viewer
        self.error: BaseException | None = None
        self._last: Received[RemoteTick] | None = None
        self._aff: tuple[tuple[Any, ...], tuple[Any, ...]] = ((), ())
        self.mounts: tuple[ArmMount, ...] | None = None
        self._mount_note: tuple[str, ...] = ()
        if mounts is not None:
            m = MonitorConfig()  # the session's defaults until a TICK says otherwise
            self._build(
                tuple(mounts), force_limit=m.mount_force_limit, torque_limit=m.mount_torque_limit
            )
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> RemoteViewer:
        self._thread = threading.Thread(target=self._run, name="unsnap-remote-viewer", daemon=True)
        self._thread.start()
        return self

    def _build(
        self, mounts: tuple[ArmMount, ...], *, force_limit: float, torque_limit: float
    ) -> None:
        from unsnap.viz.scene_model import cell_model
        from unsnap.viz.sources import hooks_from_assembly
        from unsnap.viz.viewer import Viewer

        asm = self.assembly
        hooks = hooks_from_assembly(asm)
        self.viewer = Viewer(
            cell_model(mounts, asm),
            hooks=hooks,
            translucent=(asm.target,),
            title="unsnap operator",
            **self._viewer_kw,  # type: ignore[arg-type]
        )
        self._groups = ("unset",)  # so the first call shows what it gives
        self._show_controls(())
        self.viewer.commands.subscribe(self._on_command)
        self.mounts = mounts
        self.frames = TickFrames(
            target_part=asm.target,
            force_limit=force_limit,
            torque_limit=torque_limit,
            hooks=tuple(h.mate for h in hooks),
        )
        if self.on_ready is not None:
            self.on_ready(self.viewer.url)

    def step(self, timeout: float = POLL_S) -> bool:
        """Wait up to `timeout` [s] for a newer TICK and hand its frame to the viewer (built
        at the first). Returns whether one came."""
        got = self.ticks.wait_newer(self._last, timeout)
        if got is None:
            return False
        self._last = got
        remote = got.value
        if self.viewer is None:
            self._build(
                remote.mounts, force_limit=remote.force_limit, torque_limit=remote.torque_limit
            )
        assert self.frames is not None
        if (self.frames.force_limit, self.frames.torque_limit) != (
            remote.force_limit,
            remote.torque_limit,
        ):
            self.frames.force_limit, self.frames.torque_limit = (
                remote.force_limit,
                remote.torque_limit,
            )
        if remote.mounts != self.mounts and not self._mount_note:
            self._mount_note = (
                "the controller's arms stand elsewhere than this station's model of the cell "
                "(give the operator the controller's --cell): the arms are drawn off",
            )
        tick = remote.tick
        self._show_controls(remote.controls, remote)
        cands, arrows = self._shown(tick.view.active_arm)
        frame = self.frames.frame(tick, candidates=cands, arrows=arrows)
        if self._mount_note:
            frame = replace(frame, warnings=(*frame.warnings, *self._mount_note))
        self.viewer.submit(frame)
        self.drawn += 1
        return True

    def _show_controls(self, offered: Sequence[str], remote: RemoteTick | None = None) -> None:
        """Show E-STOP (if asked) and what the controller offers; the sliders at the tuned
        arm's gains whenever they change."""
        groups: tuple[str, ...] = (ESTOP_CONTROL,) if self._estop is not None else ()
        if self._control is not None:
            tuned = None if remote is None else remote.tuned_arm
            groups += tuple(
                g for g in (PAUSE, IMPEDANCE) if g in offered and (g != IMPEDANCE or tuned)
            )
        if groups != self._groups:
            self.viewer.controls.show(groups)
            self._groups, self._gains_shown = groups, None
        if IMPEDANCE in groups and remote is not None and remote.tuned_arm is not None:
            gains = remote.tick.arms[remote.tuned_arm].gains
            key = None if gains is None else tuple(float(g[i]) for g in gains for i in (0, 3))
            if gains is not None and key != self._gains_shown:
                self._gains_shown = key
                self.viewer.controls.show_impedance(
                    ImpedanceParams.from_gains(*gains), gains_note(remote.tuned_arm, *gains)
                )

    def _on_command(self, cmd: Any) -> None:
        """In the page's callback: an E-STOP goes to the controller at once (three times: a
        reconnecting link may miss one; the controller acts on the first); Pause, Resume
        and a slider send the state the operator now asks for."""
        t = self.last.tick.t if self.last is not None else 0.0
        if isinstance(cmd, EStop):
            if self._estop is None or self.estops_sent:
                return
            for _ in range(3):
                self._estop.send(EStopRequest(t))
                self.estops_sent += 1
            return
        if self._control is None:
            return
        a = self.asked
        if isinstance(cmd, Pause) and PAUSE in self._groups:
            a = replace(a, paused=True)
        elif isinstance(cmd, Start) and PAUSE in self._groups:
            a = replace(a, paused=False)
        elif isinstance(cmd, SetImpedance) and IMPEDANCE in self._groups:
            a = replace(a, impedance=cmd.params)
        else:
            return
        self.asked = replace(a, t=t)
        self._control.send(self.asked)
        self.controls_sent += 1

    def _shown(self, arm: str) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
        """The candidates and arrows of the newest AFFORDANCES for `arm`; the same tuples
        as before while their content is the same (the heartbeat repeats them), so the
        viewer does not send the ghosts again."""
        got = self.affordances.latest()
        if got is None or got.value.active_arm != arm or not got.value.shown:
            return (), ()
        a = got.value
        old_c, old_a = self._aff
        cands = old_c if _same_candidates(old_c, a.candidates) else a.candidates
        arrows = old_a if _same_arrows(old_a, a.arrows) else a.arrows
        self._aff = (cands, arrows)
        return cands, arrows

    def _run(self) -> None:
        try:
            while not self._stop.is_set():
                self.step()
        except BaseException as e:  # surfaced by `error`; the station goes on without it
            self.error = e

    @property
    def last(self) -> RemoteTick | None:
        """The newest TICK drawn."""
        return None if self._last is None else self._last.value

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self.viewer is not None:
            self.viewer.close()
