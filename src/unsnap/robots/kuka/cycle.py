"""What happens in one FRI cycle, independent of the bindings: read the robot state, estimate
the flange wrench, and in COMMANDING_ACTIVE send the guarded next joint position.

Session handling. FRI calls `monitor()` in MONITORING_*, `wait_for_command()` in
COMMANDING_WAIT and `command()` in COMMANDING_ACTIVE. We command only in COMMANDING_ACTIVE
and only in joint position mode. The interpolator's joint position exists only in
COMMANDING_* with a joint overlay (the SDK throws elsewhere: see `fake_fri`), so monitoring
never reads it and publishes the measured joints as the held command. In COMMANDING_WAIT we
echo the interpolator's position (what FRI requires) and seed the guard there, so commanding
starts without a jump. A Cartesian overlay (FRI 2.x) has no interpolator joint position:
we send nothing, read nothing from the interpolator and report it. When the session
leaves COMMANDING_ACTIVE, the controller stops the arm; we discard every goal posted so far,
so coming back to COMMANDING_ACTIVE never resumes toward an old goal: the arm holds until a
new goal arrives. A goal older than `command_timeout`, or a hold request, brakes the arm to
a stop at the guard's acceleration limit.
"""

from __future__ import annotations

import logging
import time
from typing import Any

import numpy as np

from unsnap.geometry.se3 import F64
from unsnap.robots.kuka.config import FRIConfig
from unsnap.robots.kuka.exchange import Exchange
from unsnap.robots.kuka.guard import GuardLimits, JointCommandGuard
from unsnap.robots.kuka.session import JOINT_OVERLAY, JOINT_POSITION_MODE, SessionState
from unsnap.robots.kuka.wrench import ExternalWrenchEstimator

log = logging.getLogger(__name__)

TIMING_WINDOW = 4096


def _vec(x: Any) -> F64:
    return np.asarray(x, dtype=float).reshape(-1)


class FRICycle:
    """Called from the FRI client callbacks (`client` is the bindings' LBRClient)."""

    def __init__(
        self,
        config: FRIConfig,
        exchange: Exchange,
        *,
        limits: GuardLimits,
        estimator: ExternalWrenchEstimator,
        clock: Any = time.perf_counter,
    ):
        self.config = config
        self.ex = exchange
        self.guard = JointCommandGuard(limits, config.sample_time)
        self.estimator = estimator
        self._clock = clock
        self.session = SessionState.IDLE
        self.mode_ok = True
        self.quality = 0
        self.sample_time = config.sample_time
        self.cycles = 0
        self.overruns = 0
        self.cycle_time_max = 0.0
        self.cycle_time_sum = 0.0
        self.period_max = 0.0
        self.timings = np.zeros(TIMING_WINDOW)  # ring buffer of compute times [s]
        self.periods = np.zeros(TIMING_WINDOW)  # ring buffer of callback-to-callback times [s]
        self._n_periods = 0
        self._t_prev_start: float | None = None
        self._q_prev: F64 | None = None
        self._t_prev: float | None = None
        self._dq = np.zeros(7)
        self._stale_logged = False
        self._mismatch_logged = False
        self._overlay_logged = False

    # ------------------------------------------------------------------ callbacks

    def on_state_change(self, client: Any, old: Any, new: Any) -> None:
        old_s, new_s = SessionState.of(old), SessionState.of(new)
        self.session = new_s
        log.info("FRI session %s -> %s", old_s.name, new_s.name)
        if old_s == SessionState.COMMANDING_ACTIVE and new_s != SessionState.COMMANDING_ACTIVE:
            self.ex.invalidate_goals()
            self.guard.seeded = False
            log.warning(
                "FRI session left COMMANDING_ACTIVE (now %s): safe stop, pending goals discarded",
                new_s.name,
            )
        if new_s == SessionState.COMMANDING_WAIT:
            mode = int(client.robotState().getClientCommandMode())
            self.mode_ok = mode == JOINT_POSITION_MODE
            if not self.mode_ok:
                msg = (
                    f"FRI client command mode is {mode}, not joint position ({JOINT_POSITION_MODE}):"
                    " set the Sunrise app's FRI command mode to POSITION; holding"
                )
                log.error(msg)
                self.ex.set_error(msg)

    def monitor(self, client: Any) -> None:
        t0 = self._start()
        q, tau, t = self._observe(client.robotState())
        self._finish(t0, q, q, tau, t, commanding=False)

    def wait_for_command(self, client: Any) -> None:
        t0 = self._start()
        state = client.robotState()
        q, tau, t = self._observe(state)
        ipo = self._ipo(state)
        if ipo is None:
            self._finish(t0, q, q, tau, t, commanding=False)
            return
        self.guard.reset(ipo)
        client.robotCommand().setJointPosition(ipo)
        self._finish(t0, q, ipo, tau, t, commanding=False)

    def command(self, client: Any) -> None:
        t0 = self._start()
        state = client.robotState()
        q, tau, t = self._observe(state)
        ipo = self._ipo(state)
        if ipo is None:
            self._finish(t0, q, q, tau, t, commanding=False)
            return
        if not self.guard.seeded or not self.mode_ok:
            self.guard.reset(ipo)
        target = self._target() if self.mode_ok else None
        q_cmd = self.guard.step(target) if self.mode_ok else self.guard.q.copy()
        client.robotCommand().setJointPosition(q_cmd)
        self._finish(t0, q, q_cmd, tau, t, commanding=self.mode_ok)

    # ------------------------------------------------------------------ pieces

    def _ipo(self, state: Any) -> F64 | None:
        """The interpolator's joint position (7,) [rad] in COMMANDING_*, or None (reported
        once) when the overlay is not a joint overlay and the SDK has none to give."""
        overlay = int(state.getOverlayType())
        if overlay == JOINT_OVERLAY:
            return _vec(state.getIpoJointPosition())
        if not self._overlay_logged:
            msg = (
                f"the FRI overlay type is {overlay}, not a joint overlay ({JOINT_OVERLAY}): "
                "start an FRIJointOverlay in joint position mode in the Sunrise app; sending "
                "no command"
            )
            log.error(msg)
            self.ex.set_error(msg)
            self._overlay_logged = True
        return None

    def _target(self) -> F64 | None:
        g = self.ex.goal()
        if g.seq == 0 or g.seq <= self.ex.invalid_through() or g.hold:
            return None
        if time.monotonic() - g.wall > self.config.command_timeout:
            if not self._stale_logged:
                log.warning(
                    "no new goal for %.3f s (limit %g s): braking to a stop",
                    time.monotonic() - g.wall,
                    self.config.command_timeout,
                )
                self._stale_logged = True
            return None
        self._stale_logged = False
        return g.q

    def _start(self) -> float:
        t0 = self._clock()
        if self._t_prev_start is not None:
            p = t0 - self._t_prev_start
            self.period_max = max(self.period_max, p)
            self.periods[self._n_periods % TIMING_WINDOW] = p
            self._n_periods += 1
        self._t_prev_start = t0
        return t0

    def _observe(self, state: Any) -> tuple[F64, F64, float]:
        st = float(state.getSampleTime())
        if abs(st - self.guard.dt) > 1e-9 and st > 0:
            # the robot's period rules: per-cycle speed limits must hold in real time
            msg = (
                f"the robot's FRI sample time is {st:g} s but the cell file says "
                f"{self.config.sample_time:g} s; using the robot's, fix the cell file"
            )
            if not self._mismatch_logged:
                log.error(msg)
                self.ex.set_error(msg)
                self._mismatch_logged = True
            self.guard.dt = st
            self.estimator.set_dt(st)
        self.sample_time = st
        self.session = SessionState.of(state.getSessionState())
        self.quality = int(state.getConnectionQuality())
        t = float(state.getTimestampSec()) + 1e-9 * float(state.getTimestampNanoSec())
        q = _vec(state.getMeasuredJointPosition())
        tau = _vec(state.getExternalTorque())
        if self._q_prev is not None and self._t_prev is not None and t > self._t_prev:
            raw = (q - self._q_prev) / (t - self._t_prev)
            self._dq += self.estimator.alpha * (raw - self._dq)
        self._q_prev, self._t_prev = q, t
        return q, tau, t

    def _finish(
        self, t0: float, q: F64, q_cmd: F64, tau: F64, t: float, *, commanding: bool
    ) -> None:
        wrench = self.estimator.update(q, tau)
        dt = self._clock() - t0
        self.timings[self.cycles % TIMING_WINDOW] = dt
        self.cycles += 1
        self.cycle_time_sum += dt
        self.cycle_time_max = max(self.cycle_time_max, dt)
        if dt > self.sample_time:
            self.overruns += 1
        self.ex.publish(
            vectors={"q": q, "q_cmd": q_cmd, "dq": self._dq, "tau_ext": tau, "wrench": wrench},
            t_robot=t, session=int(self.session), quality=self.quality,
            sample_time=self.sample_time, commanding=float(commanding), mode_ok=float(self.mode_ok),
            ready=1.0, cycles=self.cycles, overruns=self.overruns, cycle_time_last=dt,
            cycle_time_max=self.cycle_time_max, cycle_time_sum=self.cycle_time_sum,
            period_max=self.period_max,
        )  # fmt: skip

    def recent_timings(self) -> F64:
        """Compute times of the last cycles [s] (up to TIMING_WINDOW)."""
        n = min(self.cycles, TIMING_WINDOW)
        return self.timings[:n].copy()

    def recent_periods(self) -> F64:
        """Times between the starts of consecutive callbacks [s] (up to TIMING_WINDOW)."""
        n = min(self._n_periods, TIMING_WINDOW)
        return self.periods[:n].copy()
