"""`IiwaFRI`: one KUKA LBR iiwa 14 behind the `Robot` contract, over FRI in joint position
mode.

The FRI loop (`bindings.run_fri_loop` with `cycle.FRICycle`) runs at the robot's sample time
in a child process (a thread only for a test double such as `FakeFRISource`); this front end
posts joint goals and reads state snapshots through an `Exchange`. A robot that sends no
packet for `receive_timeout` ends the loop; the next call names its address. `send_joint_command` only sets the goal: every cycle the
command guard moves the robot's setpoint one bounded step toward it.

    with IiwaFRI(FRIConfig(host="192.170.10.2", sample_time=0.005)) as arm:
        state = arm.read_state()                # q, dq, q_cmd [rad], wrench_mount [N, N m]
        arm.send_joint_command(state.q + 0.01)  # accepted only in COMMANDING_ACTIVE
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from unsnap.errors import ConfigError, HardwareError, NotConnectedError
from unsnap.models.iiwa import IIWA14, IiwaParams
from unsnap.robots.base import ArmLimits, ArmState, JointCommandResult, Robot
from unsnap.robots.kuka.bindings import (
    FRIBindingsMissingError,
    FRISource,
    PyFRISource,
    run_fri_loop,
)
from unsnap.robots.kuka.config import FRIConfig
from unsnap.robots.kuka.cycle import FRICycle
from unsnap.robots.kuka.exchange import ERR_BINDINGS_MISSING, Exchange, Snapshot
from unsnap.robots.kuka.guard import GuardLimits
from unsnap.robots.kuka.session import SessionState

log = logging.getLogger(__name__)


class IiwaFRI(Robot):
    """source: where the FRI bindings come from (pyFRI by default; a `FakeFRISource` in
    tests). R_world_base: (3, 3) base orientation in the world, for the tool-weight term of
    the wrench estimate."""

    def __init__(
        self,
        config: FRIConfig | None = None,
        *,
        name: str = "iiwa",
        source: FRISource | None = None,
        R_world_base: ArrayLike | None = None,
        params: IiwaParams = IIWA14,
    ):
        self.config = config or FRIConfig()
        self.name = name
        self._source: FRISource = source or PyFRISource()
        self._R_world_base = None if R_world_base is None else np.asarray(R_world_base, float)
        arm = params.limits()
        self._guard_limits = GuardLimits.from_arm(
            arm,
            margin=self.config.position_margin,
            velocity_scale=self.config.velocity_scale,
            acceleration=self.config.max_acceleration,
        )
        self._limits = self._guard_limits.as_arm_limits(torque=arm.torque)
        self._ex: Exchange | None = None
        self._runner: Any = None
        self._cycles: list[FRICycle] = []

    # ------------------------------------------------------------------ lifecycle

    @property
    def limits(self) -> ArmLimits:
        """The limits the command guard enforces (inside the robot's own)."""
        return self._limits

    @property
    def is_connected(self) -> bool:
        if self._ex is None:
            return False
        snap = self._ex.snapshot()
        return snap.ready and not snap.exited

    def connect(self) -> None:
        """Start the FRI loop and wait for the first robot state: HardwareError naming the
        robot's address when none comes within `receive_timeout` (or the loop is not up
        within `connect_timeout`), FRIBindingsMissingError when pyFRI is absent, ConfigError
        for the thread runner with the real bindings."""
        if self._ex is not None:
            return
        c = self.config
        if c.runner == "thread" and not getattr(self._source, "for_tests", False):
            raise ConfigError(
                "the thread runner is for test doubles (FakeFRISource) only: the real pyFRI "
                "holds the GIL while it waits for a packet and would freeze this process; "
                'use runner "process"',
                field="runner",
            )
        if c.runner == "process":
            import multiprocessing as mp

            ctx = mp.get_context("spawn")
            ex = Exchange(shared=True, context=ctx)
            runner: Any = ctx.Process(
                target=run_fri_loop,
                args=(c, ex, self._source, self._guard_limits, self._R_world_base),
                name=f"{self.name}-fri",
                daemon=True,
            )
        else:
            ex = Exchange(shared=False)
            self._cycles = []
            runner = threading.Thread(
                target=run_fri_loop,
                args=(c, ex, self._source, self._guard_limits, self._R_world_base, self._cycles),
                name=f"{self.name}-fri",
                daemon=True,
            )
        runner.start()
        self._ex, self._runner = ex, runner
        deadline = time.monotonic() + c.connect_timeout
        while True:
            snap = ex.snapshot()
            if snap.ready:
                break
            if snap.exited or time.monotonic() > deadline:
                err = ex.error() or f"no FRI state within {c.connect_timeout:g} s (connect_timeout)"
                missing = ex.error_code() == ERR_BINDINGS_MISSING
                self.disconnect()
                if missing:
                    raise FRIBindingsMissingError()
                raise HardwareError(f"{self._where()}: {err}")
            time.sleep(0.002)
        log.info("%s: FRI connected, session %s", self.name, SessionState(snap.session).name)

    def _where(self) -> str:
        return f"{self.name} (FRI at {self.config.robot_address()})"

    def attach(self, exchange: Exchange) -> None:
        """Use the exchange of an FRI loop that the caller runs itself (stepping
        `run_fri_loop` or an `FRICycle` directly: tests, or a loop hosted elsewhere)."""
        self._ex, self._runner = exchange, None

    def disconnect(self) -> None:
        ex, runner = self._ex, self._runner
        if ex is None:
            return
        ex.request_stop()
        if runner is not None:
            # a loop waiting for a packet notices the stop within one receive timeout
            c = self.config
            runner.join(timeout=max(1.0, 20 * c.sample_time, c.receive_timeout + 0.5))
            if runner.is_alive():
                if hasattr(runner, "terminate"):  # a child blocked waiting for a packet
                    runner.terminate()
                    runner.join(timeout=1.0)
                else:
                    log.warning("%s: FRI thread still waiting for a packet", self.name)
        self._ex, self._runner = None, None

    # ------------------------------------------------------------------ state

    def snapshot(self) -> Snapshot:
        """The raw published state (timing counters included)."""
        if self._ex is None:
            raise NotConnectedError(f"{self.name} is not connected; call connect() first")
        return self._ex.snapshot()

    @property
    def session_state(self) -> SessionState:
        return SessionState(self.snapshot().session)

    @property
    def cycle(self) -> FRICycle | None:
        """The FRI cycle object (thread runner only), for timing statistics."""
        return self._cycles[0] if self._cycles else None

    def _fresh(self) -> tuple[Snapshot, Exchange]:
        ex = self._ex
        if ex is None:
            raise NotConnectedError(f"{self.name} is not connected; call connect() first")
        s = ex.snapshot()
        if s.exited:
            raise HardwareError(f"{self._where()}: FRI loop ended: {ex.error() or 'unknown'}")
        age = time.monotonic() - s.wall
        if age > self.config.stale_timeout:
            raise HardwareError(
                f"{self.name}: FRI state is {age:.3f} s old (limit {self.config.stale_timeout:g} s)"
            )
        return s, ex

    def error(self) -> str:
        return self._ex.error() if self._ex is not None else ""

    def read_state(self) -> ArmState:
        s, _ = self._fresh()
        return ArmState(t=s.t_robot, q=s.q, dq=s.dq, q_cmd=s.q_cmd, wrench_mount=s.wrench)

    # ------------------------------------------------------------------ commands

    def send_joint_command(self, q: ArrayLike) -> JointCommandResult:
        """Set the goal (7,) [rad]. Clipped to the guard's limits; refused (arm holds) when
        non-finite or when the FRI session is not COMMANDING_ACTIVE."""
        s, ex = self._fresh()
        req = np.asarray(q, dtype=float).reshape(-1)
        held = s.q_cmd.copy()
        no_clip = np.zeros(7, dtype=bool)
        if req.shape != (7,) or not np.all(np.isfinite(req)):
            ex.post_goal(None)
            why = "expected 7 joint positions" if req.shape != (7,) else "non-finite joint command"
            return JointCommandResult(req, held, no_clip, rejected=True, reason=why + "; holding")
        state = SessionState(s.session)
        if state != SessionState.COMMANDING_ACTIVE or not s.mode_ok:
            why = (
                f"FRI session is {state.name}; commands are accepted only in COMMANDING_ACTIVE"
                if s.mode_ok
                else "FRI command mode is not joint position"
            )
            return JointCommandResult(req, held, no_clip, rejected=True, reason=why)
        lim = self._guard_limits
        sent = np.clip(req, lim.lower, lim.upper)
        clipped = sent != req
        ex.post_goal(sent)
        rate_limited = bool(np.any(np.abs(sent - s.q_cmd) > lim.velocity * s.sample_time))
        return JointCommandResult(
            requested=req,
            sent=sent,
            clipped=clipped,
            rate_limited=rate_limited,
            reason="clipped to the joint limits" if np.any(clipped) else "",
        )

    def hold(self) -> JointCommandResult:
        """Brake to a stop and stay there until the next goal."""
        if self._ex is not None:
            self._ex.post_goal(None)
        q = self.read_state().q if self._ex is not None else np.zeros(7)
        return JointCommandResult(
            requested=q, sent=q.copy(), clipped=np.zeros(7, dtype=bool), reason="hold"
        )
