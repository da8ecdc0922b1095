"""`Viewer`: the virtual environment of DESIGN §4.7 behind one small facade.

The session hands it a `ViewerFrame` with `submit` (a reference swap: it never blocks or
waits for the browser); the viewer draws the newest frame at its own rate, from a
background thread or from `maybe_update(now)` calls. Operator actions come back on
`viewer.commands`. `headless=True` keeps the scene and widgets in memory with no server.

    viewer = Viewer(cell.model, port=8080)          # viser prints its URL; also viewer.url
    if viewer.due():                                # at the viewer's rate, not every tick
        viewer.submit(ViewerFrame(t=..., bodies=BodyPoses.capture(cell.data), ...))
    for cmd in viewer.commands.drain(): ...
    viewer.close()
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any

import numpy as np

from unsnap.errors import check_range
from unsnap.viz.affordances import DirectionLayer, GraspLayer
from unsnap.viz.backend import GuiBackend, SceneBackend
from unsnap.viz.controls import CommandQueue, Controls, ImpedanceParams
from unsnap.viz.frame import BodyPoses, HookView, ViewerFrame
from unsnap.viz.hud import Hud
from unsnap.viz.memory import MemoryGui, MemoryScene
from unsnap.viz.object import ObjectLayer, PartShape, part_names, shapes_from_model
from unsnap.viz.operator import OperatorLayer
from unsnap.viz.poser import CellPoser
from unsnap.viz.robots import RobotLayer, arm_names, draw_world

log = logging.getLogger(__name__)


class Viewer:
    """Browser 3D view of the cell (viser), or its in-memory twin with `headless=True`.

    model: the compiled `mujoco.MjModel` of the cell (arms, grippers and parts are drawn from
        its geoms); None draws no robots and no parts (affordances only, at the origin).
    arms / parts: which arms and model bodies to draw as appliance parts (default: all in
        the model); part_shapes: more parts, e.g. `object.shapes_from_assembly(assembly)`.
    translucent: parts drawn see-through so the hooks behind them show.
    hooks: snap-fit hooks to draw on their parts (static; their state comes per frame).
    rate_hz: drawing rate [Hz]; camera_rate_hz: camera image rate [Hz] (JPEG encoding).
    background: draw from a daemon thread (default: True unless headless).
    """

    def __init__(
        self,
        model: Any | None = None,
        *,
        arms: Sequence[str] | None = None,
        parts: Sequence[str] | None = None,
        translucent: Sequence[str] = ("cover",),
        hooks: Sequence[HookView] = (),
        part_shapes: Sequence[PartShape] = (),
        headless: bool = False,
        host: str = "127.0.0.1",
        port: int = 8080,
        rate_hz: float = 20.0,
        camera_rate_hz: float = 10.0,
        max_candidates_shown: int = 40,
        impedance: ImpedanceParams | None = None,
        background: bool | None = None,
        title: str = "unsnap",
    ) -> None:
        check_range(rate_hz, field="rate_hz", low=0.0, low_inclusive=False, high=240.0, unit="Hz")
        check_range(port, field="port", low=0, high=65535)
        self.period = 1.0 / rate_hz
        self.headless = headless
        self.host, self.port = host, int(port)
        self.server: Any = None
        self.scene: SceneBackend
        self.gui: GuiBackend
        if headless:
            self.scene, self.gui = MemoryScene(), MemoryGui()
        else:
            self.scene, self.gui = self._start_server(title)
        self.arms = tuple(arms) if arms is not None else (arm_names(model) if model else ())
        self.parts = tuple(parts) if parts is not None else (part_names(model) if model else ())
        self.commands = CommandQueue()
        with self.scene.atomic():
            self.hud = Hud(self.gui, arms=self.arms)
            self.controls = Controls(self.gui, self.commands, arms=self.arms, impedance=impedance)
            self.robots: RobotLayer | None = None
            self.poser: CellPoser | None = None
            shapes = list(part_shapes)
            if model is not None:
                draw_world(self.scene, model)
                self.robots = RobotLayer(self.scene, model, arms=self.arms)
                self.poser = CellPoser(model, self.arms)
                shapes = shapes_from_model(model, self.parts) + shapes
            self.object = ObjectLayer(self.scene, shapes, translucent=translucent, hooks=hooks)
            self.grasps = GraspLayer(self.scene, max_shown=max_candidates_shown)
            self.directions = DirectionLayer(self.scene)
            self.operator = OperatorLayer(self.scene, self.gui, camera_rate_hz=camera_rate_hz)
        self._latest: ViewerFrame | None = None
        self._last_submit = -float("inf")
        self._drawn: ViewerFrame | None = None
        self._last_draw = -float("inf")
        self._lock = threading.Lock()  # one draw at a time (thread vs. direct update calls)
        self.update_seconds: deque[float] = deque(maxlen=1000)
        self.frames_drawn = 0
        self.last_error: BaseException | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        if background if background is not None else not headless:
            self._thread = threading.Thread(target=self._run, name="unsnap-viewer", daemon=True)
            self._thread.start()

    # ------------------------------------------------------------ server
    def _start_server(self, title: str) -> tuple[SceneBackend, GuiBackend]:
        import viser

        from unsnap.viz.viser_backend import ViserGui, ViserScene

        server = viser.ViserServer(host=self.host, port=self.port, label=title, verbose=False)
        self.port = int(server.get_port())
        self.server = server
        server.scene.set_up_direction("+z")
        # The operator's side of the appliance (its front faces -y), arms in view.
        server.initial_camera.position = (0.9, -1.75, 1.1)
        server.initial_camera.look_at = (0.25, -0.15, 0.3)
        server.gui.configure_theme(control_width="medium", dark_mode=False, show_logo=False)
        return ViserScene(server), ViserGui(server)

    @property
    def url(self) -> str | None:
        """Where a browser opens the viewer; None when headless."""
        return None if self.headless else f"http://{self.host}:{self.port}"

    # ------------------------------------------------------------ frames
    def submit(self, frame: ViewerFrame) -> None:
        """Hand over the newest frame; returns at once (the frame is drawn later)."""
        self._latest = frame
        self._last_submit = time.monotonic()

    def clients(self) -> int:
        """How many browser pages are connected now (0 when headless)."""
        return 0 if self.server is None else len(self.server.get_clients())

    @property
    def latest(self) -> ViewerFrame | None:
        """The newest frame submitted (drawn or not yet)."""
        return self._latest

    def due(self, now: float | None = None) -> bool:
        """Whether a drawing period has passed since the last `submit` at `now` [s,
        `time.monotonic()` by default]: build frames only then, not every control tick."""
        t = time.monotonic() if now is None else now
        return t - self._last_submit >= self.period

    def maybe_update(self, now: float | None = None) -> bool:
        """Draw the newest frame if one is pending and a period has passed since the last
        draw at `now` [s, `time.monotonic()` by default]. Returns whether it drew."""
        t = time.monotonic() if now is None else now
        frame = self._latest
        if frame is None or frame is self._drawn or t - self._last_draw < self.period:
            return False
        self.update(frame, now=t)
        return True

    def update(self, frame: ViewerFrame, *, now: float | None = None) -> float:
        """Draw `frame` now (the calling thread does the work). Returns the cost [s]."""
        t = time.monotonic() if now is None else now
        t0 = time.perf_counter()
        with self._lock, self.scene.atomic():
            self._draw(frame, t)
            self._drawn = frame
            self._last_draw = t
        dt = time.perf_counter() - t0
        self.update_seconds.append(dt)
        self.frames_drawn += 1
        return dt

    def bodies_of(self, frame: ViewerFrame) -> BodyPoses | None:
        """The body poses `frame` draws: its own `bodies`, or (a frame with joint angles or
        part poses) the model posed from them."""
        if self.poser is None or not (frame.joints or frame.part_poses):
            return frame.bodies
        widths = {a.name: a.gripper_width for a in frame.arms}
        return self.poser.pose(frame.joints, widths, frame.part_poses)

    def _draw(self, frame: ViewerFrame, now: float) -> None:
        bodies = self.bodies_of(frame)
        if self.robots is not None and bodies is not None:
            self.robots.update(bodies)
        self.object.update(bodies, frame.hooks_engaged)
        pose = self.object.part_pose
        self.grasps.update(frame.grasps, pose)
        self.directions.update(frame.directions, pose, frame.hooks_engaged)
        self.operator.update(frame.hand, frame.camera, now)
        self.hud.update(frame)
        self.controls.show_active_arm(frame.active_arm)
        self.controls.show_paused(None if frame.result is not None else frame.paused)
        self.controls.show_ended(frame.result)

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            next_t += self.period
            delay = next_t - time.monotonic()
            if delay < 0:  # fell behind (a slow draw): skip, never catch up in a burst
                next_t = time.monotonic()
                delay = 0.0
            if self._stop.wait(delay):
                break
            frame = self._latest
            if frame is None or frame is self._drawn:
                continue
            try:
                self.update(frame)
            except Exception as e:  # a bad frame must not kill the viewer or the session
                if self.last_error is None or type(e) is not type(self.last_error):
                    log.exception("viewer: drawing a frame failed")
                self.last_error = e

    def wait_drawn(self, frame: ViewerFrame, timeout: float = 5.0) -> bool:
        """Block until `frame` (or a newer one) has been drawn; for tests and scripts."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self._drawn is frame or (self._drawn is not None and self._latest is not frame):
                return True
            time.sleep(0.005)
        return False

    def mean_update_ms(self) -> float:
        """Mean drawing cost of the recent frames [ms]; NaN before the first."""
        return float(np.mean(self.update_seconds) * 1e3) if self.update_seconds else float("nan")

    # ------------------------------------------------------------ lifetime
    def close(self) -> None:
        """Stop the drawing thread and the server (idempotent)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        if self.server is not None:
            self.server.stop()
            self.server = None

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
