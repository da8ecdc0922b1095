"""Replay exported `ee_delta` actions open-loop through a fresh simulated cell's arm
controllers, to check that the actions a policy learns reproduce the demonstrated motion.

Per arm, the actions (n, 10) (position delta (3) [m], 6D rotation delta (6), gripper set
point (1) [m], as `action_space.py` builds them) are integrated from the TCP pose of the
first recorded joint state (`integrate_ee_delta`) into TCP commands at the exported sample
times. Between two samples the target moves linearly in position and by slerp in rotation
(first-order hold), one target per control tick, into an `ArmController` in POSITION mode
that drives a `SimCell` started at the first recorded joints. The TCP is read (forward
kinematics of the measured joints, as the session records it) at each sample time before
that tick's command, as the recorder samples it. Open loop: a contact-rich segment (a pull)
is not expected to follow its recorded path; free motion is.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from scipy.spatial.transform import Rotation

from unsnap.control.arm_controller import ArmController, ArmControllerConfig
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.errors import ConfigError
from unsnap.geometry.se3 import F64
from unsnap.robots.sim.cell import CellConfig
from unsnap.robots.sim.sim import SimCell
from unsnap.teleop.export.action_space import integrate_ee_delta
from unsnap.teleop.export.rotations import slerp_matrices

EE_DELTA_WIDTH = 10  # per arm: rel_pos (3) + rel_rot_6d (6) + gripper (1)
# The recorded commands already passed the Cartesian speed and acceleration limits, often
# running at them; their 20 Hz first-order hold, limited again at the same values, falls
# behind at every change of slope and can never catch up (~1 deg, 2 mm in a 1.5 s approach).
# The replay's default controller therefore limits at this multiple of the defaults.
LIMIT_MARGIN = 1.5


@dataclass(frozen=True)
class ReplayedPath:
    """t: (n,) [s] the exported sample times; per arm: `T_world_tcp` (n, 4, 4) the TCP the
    replay reached at each sample, `T_world_target` (n, 4, 4) the integrated commands."""

    t: F64
    T_world_tcp: dict[str, F64]
    T_world_target: dict[str, F64]

    def position_error(self, arm: str, p_recorded: F64) -> F64:
        """(n,) [m] distance of the replayed TCP from `p_recorded` (n, 3) at each sample."""
        return np.linalg.norm(self.T_world_tcp[arm][:, :3, 3] - p_recorded, axis=1)

    def orientation_error(self, arm: str, R_recorded: F64) -> F64:
        """(n,) [rad] angle between the replayed TCP rotation and `R_recorded` (n, 3, 3)."""
        R = self.T_world_tcp[arm][:, :3, :3]
        return Rotation.from_matrix(np.swapaxes(R, 1, 2) @ R_recorded).magnitude()


def replay_ee_delta(
    t: F64,
    actions: Mapping[str, F64],
    q0: Mapping[str, F64],
    *,
    cell_config: CellConfig | None = None,
    control_period: float = 0.002,
    controller: ArmControllerConfig | None = None,
) -> ReplayedPath:
    """Replay `actions` (arm -> (n, 10) ee_delta, unscaled) sampled at `t` (n,) [s, regular
    or not] from the joints `q0` (arm -> (7,) [rad]) on a fresh cell built from
    `cell_config` (default `CellConfig()`) with those arms at `q0`; the controllers tick
    every `control_period` [s] (a whole number of the cell's timesteps). `controller`
    (default: the default config with its Cartesian limits times `LIMIT_MARGIN`) runs in
    POSITION mode without a wrench sensor. Arms without actions hold their pose."""
    t = np.asarray(t, dtype=np.float64).reshape(-1)
    n = len(t)
    if n < 2 or not np.all(np.diff(t) > 0):
        raise ConfigError("needs two or more increasing sample times", field="t")
    cfg = cell_config or CellConfig()
    known = [a.name for a in cfg.arms]
    for arm, a in actions.items():
        if arm not in known:
            raise ConfigError(f"unknown arm {arm!r}; the cell has {known}", field="actions")
        if np.shape(a) != (n, EE_DELTA_WIDTH):
            raise ConfigError(
                f"ee_delta actions of {arm} must be ({n}, {EE_DELTA_WIDTH}), got {np.shape(a)}",
                field="actions",
            )
        if arm not in q0 or np.shape(q0[arm]) != (7,):
            raise ConfigError(f"needs the first joint state (7,) of {arm}", field="q0")
    mounts = tuple(
        replace(m, q_home=tuple(float(v) for v in q0[m.name])) if m.name in q0 else m
        for m in cfg.arms
    )
    cell = SimCell(replace(cfg, arms=mounts))
    steps = round(control_period / cell.timestep)
    if steps < 1 or abs(steps * cell.timestep - control_period) > 1e-9:
        raise ConfigError(
            f"{control_period} s is not a whole number of the cell's {cell.timestep} s steps",
            field="control_period",
        )

    controller = controller or _replay_controller()
    ctrl: dict[str, ArmController] = {}
    kin: dict[str, ArmKinematics] = {}
    for m in mounts:
        T_base = T_world_base_from_mount(m.base_pos, m.base_yaw)
        ctrl[m.name] = ArmController(
            ArmKinematics(T_base), controller, dt=control_period, name=m.name
        )
        kin[m.name] = ArmKinematics(T_base)
        ctrl[m.name].reset(cell.arms[m.name].read_state())
    hold = {a: c.T_world_cmd.copy() for a, c in ctrl.items()}

    p_tgt: dict[str, F64] = {}
    R_tgt: dict[str, F64] = {}
    for arm, a in actions.items():
        a = np.asarray(a, dtype=np.float64)
        T0 = ctrl[arm].T_world_cmd
        p_tgt[arm], R_tgt[arm] = integrate_ee_delta(T0[:3, 3], T0[:3, :3], a[:, :3], a[:, 3:9])

    tcp = {a: np.zeros((n, 4, 4)) for a in actions}
    tau = t - t[0]  # cell time of each sample: the cell starts at the first one
    ticks = round(tau[-1] / control_period)
    k = 0  # the last sample at or before the tick
    for i in range(ticks + 1):
        now = cell.t
        while k + 1 < n and tau[k + 1] <= now + 0.5 * control_period:
            k += 1
        at_sample = abs(tau[k] - now) < 0.5 * control_period
        for arm, c in ctrl.items():
            st = cell.arms[arm].read_state()
            if arm not in actions:
                c_out = c.tick(now, hold[arm], st, None)
                cell.arms[arm].send_joint_command(c_out.q)
                continue
            if at_sample:
                kin[arm].update(st.q)
                tcp[arm][k] = kin[arm].T_world_tcp()
            T = _between(p_tgt[arm], R_tgt[arm], tau, k, now)
            cell.arms[arm].send_joint_command(c.tick(now, T, st, None).q)
            _grip(cell, arm, float(actions[arm][k, 9]))
        if i < ticks:
            cell.step(steps)
    targets = {
        arm: np.concatenate(
            [np.concatenate([R_tgt[arm], p_tgt[arm][:, :, None]], axis=2), _last_row(n)], axis=1
        )
        for arm in actions
    }
    return ReplayedPath(t, tcp, targets)


def _replay_controller() -> ArmControllerConfig:
    base = ArmControllerConfig()
    lim = base.safety.limits
    wider = replace(
        lim,
        linear_speed=lim.linear_speed * LIMIT_MARGIN,
        linear_acceleration=lim.linear_acceleration * LIMIT_MARGIN,
        angular_speed=lim.angular_speed * LIMIT_MARGIN,
        angular_acceleration=lim.angular_acceleration * LIMIT_MARGIN,
    )
    return replace(base, safety=replace(base.safety, limits=wider))


def _between(p: F64, R: F64, tau: F64, k: int, now: float) -> F64:
    """(4, 4) the command at `now`, a fraction of the way from sample k to k + 1."""
    T = np.eye(4)
    if k + 1 >= len(tau):
        T[:3, :3], T[:3, 3] = R[k], p[k]
        return T
    s = float(np.clip((now - tau[k]) / (tau[k + 1] - tau[k]), 0.0, 1.0))
    T[:3, 3] = p[k] + s * (p[k + 1] - p[k])
    T[:3, :3] = slerp_matrices(R[k : k + 1], R[k + 1 : k + 2], np.array([s]))[0]
    return T


def _grip(cell: SimCell, arm: str, width: float) -> None:
    g = cell.grippers[arm]
    if abs(width - g.target_width) > 1e-6:
        force = g.max_force if width < g.width() else g.min_force
        g.move(width, g.max_speed * 0.5, force)


def _last_row(n: int) -> F64:
    row = np.zeros((n, 1, 4))
    row[:, 0, 3] = 1.0
    return row
