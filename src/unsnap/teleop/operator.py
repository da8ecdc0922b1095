"""A simulated human demonstrator: the operator model that drives sessions in simulation.

It knows only what is on screen (`OperatorView`): where the grippers are, the grasp
candidates and disassembly arrows when the affordance is shown, the parts' poses when not.
It reaches with minimum-jerk motions, is seen through hand tracking with noise and latency,
sometimes makes a fast move that makes the target jump (the paper's t2 case), and follows
the arrows imperfectly (a per-trial angular error and speed variation). Everything random
comes from one seeded generator, so a seed replays the same behaviour.

Default figures and where they come from:
- reach durations: 0.8 s + distance / 0.35 m/s; typical of deliberate human reaches of
  0.1-0.5 m (Fitts-style: a fixed part plus a distance-proportional part);
- tracking noise 2.5 mm / 1.5 deg with a 60 ms correlation time, latency 60 ms: a 30 fps
  RGB-D hand tracker with a One Euro filter (see the perception module's measured figures);
- following error: 6 deg (sd) with the arrows shown, 20 deg without (the operator guesses
  "straight out of the face"); pulling speed 40 mm/s +- 20 %;
- fast moves: 0.05 per second, 0.10-0.20 m for 0.2-0.4 s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from unsnap.errors import check_range
from unsnap.geometry.se3 import (
    F64,
    make_transform,
    quat_from_axis_angle,
    quat_to_matrix,
    rotvec_to_matrix,
)
from unsnap.teleop.phases import Phase
from unsnap.teleop.pull_guide import ArrowChain
from unsnap.teleop.trajectory import MinJerkReach
from unsnap.teleop.view import Arrow, Candidate, HandCommand, OperatorView


@dataclass(frozen=True)
class OperatorConfig:
    reach_base_time: float = 0.8  # [s]
    reach_speed: float = 0.35  # [m/s]
    dwell: float = 0.4  # [s] still time before closing the hand (no-affordance grasps)
    noise_pos: float = 0.0025  # [m] sd of tracking noise
    noise_rot: float = math.radians(1.5)  # [rad]
    noise_tau: float = 0.06  # [s] correlation time of the tracking noise
    latency: float = 0.06  # [s]
    rate: float = 30.0  # [Hz] hand observations per second
    aim_error_pos: tuple[float, float] = (0.003, 0.015)  # [m] sd (with, without affordance)
    aim_error_rot: tuple[float, float] = (math.radians(2.0), math.radians(12.0))  # [rad]
    follow_error: tuple[float, float] = (math.radians(6.0), math.radians(20.0))  # [rad] sd
    pull_speed: float = 0.04  # [m/s]
    pull_speed_variation: float = 0.2  # fraction
    pull_overshoot: float = 0.02  # [m] further pull after the part is released
    max_pull: float = 0.25  # [m] give up extending the pull beyond this
    jump_rate: float = 0.05  # [1/s]
    jump_size: tuple[float, float] = (0.10, 0.20)  # [m]
    jump_duration: tuple[float, float] = (0.2, 0.4)  # [s]

    def __post_init__(self) -> None:
        check_range(self.reach_speed, field="operator.reach_speed", low=0.01, high=3.0, unit="m/s")
        check_range(self.latency, field="operator.latency", low=0.0, high=1.0, unit="s")
        check_range(self.rate, field="operator.rate", low=1.0, high=1000.0, unit="Hz")
        check_range(self.pull_speed, field="operator.pull_speed", low=0.001, high=0.5, unit="m/s")
        check_range(self.jump_rate, field="operator.jump_rate", low=0.0, high=10.0, unit="1/s")


def _random_unit(rng: np.random.Generator) -> F64:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _tilt(direction: F64, angle: float, rng: np.random.Generator) -> F64:
    """Rotate unit `direction` by `angle` [rad] about a random axis perpendicular to it."""
    axis = np.cross(direction, _random_unit(rng))
    axis /= np.linalg.norm(axis)
    return quat_to_matrix(quat_from_axis_angle(axis, angle)) @ direction


class SimulatedOperator:
    """Call `act(view)` at any rate; it answers with the latest hand observation, which
    changes at `config.rate` and lags the operator's intent by `config.latency`."""

    def __init__(self, config: OperatorConfig | None = None, *, seed: int = 0):
        self.config = config or OperatorConfig()
        self.rng = np.random.default_rng(seed)
        self._intent: F64 | None = None  # the pose the operator means, world frame
        self._reach: MinJerkReach | None = None
        self._goal_key: tuple | None = None
        self._reach_done_at: float | None = None
        self._arm = ""
        self._history: list[tuple[float, F64, bool, str]] = []
        self._noise = np.zeros(6)
        self._last_obs_t = -1e9
        self._obs = HandCommand(0.0, None)
        self._jump: tuple[float, float, F64] | None = None  # start, end, offset
        self._pull: dict | None = None
        self._grip = False
        self._follow_dir_err = np.eye(3)

    # -- the operator's intent
    def _choose_grasp(self, view: OperatorView) -> F64 | None:
        c = self.config
        k = 0 if view.affordance_shown else 1
        if view.affordance_shown and view.candidates:
            # The operator takes the ghost that looks nearest to the gripper as it is now:
            # near in position and in orientation (a turn of 1 rad "costs" like 0.25 m).
            T_now = view.T_world_tcp[view.active_arm]

            def cost(cd: Candidate) -> float:
                dp = float(np.linalg.norm(cd.T_world_tcp[:3, 3] - T_now[:3, 3]))
                R = cd.T_world_tcp[:3, :3].T @ T_now[:3, :3]
                ang = math.acos(max(-1.0, min(1.0, (np.trace(R) - 1.0) / 2.0)))
                return dp + 0.25 * ang - 0.05 * cd.quality

            pick: Candidate = min(view.candidates, key=cost)
            T = pick.T_world_tcp.copy()
        elif view.candidates:
            # No affordance on screen: the operator guesses a grasp on the visible part. We
            # stand for that guess with a feasible grasp seen through much larger errors.
            T = view.candidates[
                int(self.rng.integers(0, min(3, len(view.candidates))))
            ].T_world_tcp.copy()
        else:
            return None
        T[:3, 3] += self.rng.normal(0, c.aim_error_pos[k], 3)
        T[:3, :3] = (
            rotvec_to_matrix(_random_unit(self.rng) * abs(self.rng.normal(0, c.aim_error_rot[k])))
            @ T[:3, :3]
        )
        return T

    def _start_reach(self, t: float, goal: F64) -> None:
        assert self._intent is not None
        dist = float(np.linalg.norm(goal[:3, 3] - self._intent[:3, 3]))
        dur = self.config.reach_base_time + dist / self.config.reach_speed
        self._reach = MinJerkReach(self._intent, goal, t, dur)
        self._reach_done_at = None

    def _plan_pull(self, view: OperatorView) -> None:
        c = self.config
        k = 0 if view.affordance_shown else 1
        if view.affordance_shown and view.arrows:
            dirs = [a.direction for a in view.arrows]
            lengths = [a.length for a in view.arrows]
        else:
            # Without arrows: pull straight away from the part toward the gripper's side.
            T = view.T_world_tcp[view.active_arm]
            dirs = [-T[:3, 2]]
            lengths = [0.08]
        err = abs(self.rng.normal(0, c.follow_error[k]))
        dirs = [_tilt(np.asarray(d, float), err, self.rng) for d in dirs]
        speed = c.pull_speed * (
            1 + self.rng.uniform(-c.pull_speed_variation, c.pull_speed_variation)
        )
        assert self._intent is not None
        self._pull = dict(
            R=self._intent[:3, :3].copy(),
            speed=speed,
            s=0.0,  # how far the hand has moved along the pull [m]
            chain=ArrowChain(dirs, lengths, view.T_world_tcp[view.active_arm][:3, 3]),
            seg_hand=self._intent[:3, 3].copy(),  # the hand where this arrow began
            seg_s=0.0,  # the hand's travel along it [m]
            released_at=None,
        )

    def _advance_pull(self, view: OperatorView, step: float) -> F64:
        """Move the hand `step` [m] further along the arrow being followed, and the hand
        position. The operator watches the gripper, not the hand: an arrow is done when the
        gripper has come its length along it (a compliant arm lags the hand while the hooks
        hold), and only then does the hand turn to the next arrow."""
        pull = self._pull
        assert pull is not None
        chain: ArrowChain = pull["chain"]
        d = chain.direction
        if chain.advance(view.T_world_tcp[view.active_arm][:3, 3]):
            pull["seg_hand"] = pull["seg_hand"] + pull["seg_s"] * d
            pull["seg_s"] = 0.0
        pull["seg_s"] += step
        pull["s"] += step
        return pull["seg_hand"] + pull["seg_s"] * chain.direction

    def _update_intent(self, t: float, dt: float, view: OperatorView) -> None:
        c = self.config
        if view.active_arm != self._arm:
            # Switching arms re-clutches: the hand now stands for the other gripper.
            self._arm = view.active_arm
            self._intent = view.T_world_tcp[view.active_arm].copy()
            self._reach, self._goal_key, self._pull, self._grip = None, None, None, False
        assert self._intent is not None
        ph = view.phase
        if ph in (Phase.FIXATION_APPROACH, Phase.DISASSEMBLY_APPROACH):
            key = (ph, view.active_arm)
            if self._goal_key != key:
                goal = self._choose_grasp(view)
                if goal is not None:
                    self._goal_key = key
                    self._start_reach(t, goal)
            if self._reach is not None:
                self._intent = self._reach(t)
                if self._reach.done(t):
                    self._reach_done_at = self._reach_done_at or t
                    if not view.affordance_shown and t - self._reach_done_at > c.dwell:
                        self._grip = True
        elif ph is Phase.PULL:
            if self._pull is None:
                self._plan_pull(view)
            pull = self._pull
            assert pull is not None
            limit = c.max_pull  # keep pulling along the last arrow, up to this far
            if view.part_released:
                pull["released_at"] = pull["released_at"] or pull["s"]
                limit = min(limit, pull["released_at"] + c.pull_overshoot)
            step = max(0.0, min(pull["speed"] * dt, limit - pull["s"]))
            self._intent = make_transform(pull["R"], self._advance_pull(view, step))
        # grasp and locked phases: the hand stays where it is.

    # -- what the tracker reports
    def _jump_offset(self, t: float, dt: float) -> F64:
        c = self.config
        if self._jump is None and self.rng.random() < c.jump_rate * dt:
            dur = self.rng.uniform(*c.jump_duration)
            self._jump = (t, t + dur, _random_unit(self.rng) * self.rng.uniform(*c.jump_size))
        if self._jump is not None:
            _, t1, off = self._jump
            if t >= t1:
                self._jump = None
            else:
                return off
        return np.zeros(3)

    def act(self, view: OperatorView) -> HandCommand:
        c = self.config
        t = view.t
        if self._intent is None:
            self._arm = view.active_arm
            self._intent = view.T_world_tcp[view.active_arm].copy()
        if t - self._last_obs_t < 1.0 / c.rate - 1e-9:
            return self._obs
        dt = min(t - self._last_obs_t, 0.1) if self._last_obs_t > -1e8 else 1.0 / c.rate
        self._last_obs_t = t
        self._update_intent(t, dt, view)
        T = self._intent.copy()
        T[:3, 3] += self._jump_offset(t, dt)
        # Correlated tracking noise (first-order Gauss-Markov with the configured sd).
        a = math.exp(-dt / c.noise_tau)
        sd = np.array([c.noise_pos] * 3 + [c.noise_rot] * 3)
        self._noise = a * self._noise + math.sqrt(1 - a * a) * sd * self.rng.normal(size=6)
        T[:3, 3] += self._noise[:3]
        T[:3, :3] = rotvec_to_matrix(self._noise[3:]) @ T[:3, :3]
        self._history.append((t, T, self._grip, self._arm))
        # Latency: report the newest tracking result at least `latency` seconds old, stamped
        # with its capture time (consumers judge staleness by it).
        while len(self._history) > 1 and self._history[1][0] <= t - c.latency + 1e-9:
            self._history.pop(0)
        t_seen, T_seen, grip, arm_seen = self._history[0]
        if t_seen <= t - c.latency + 1e-9:
            self._obs = HandCommand(t_seen, T_seen, grip, arm=arm_seen)
        else:
            self._obs = HandCommand(t_seen, None, False, arm=arm_seen)
        return self._obs

    @property
    def intent(self) -> F64 | None:
        """The pose the operator means now (ground truth of the model, for tests and plots)."""
        return None if self._intent is None else self._intent.copy()


__all__ = ["Arrow", "OperatorConfig", "SimulatedOperator"]
