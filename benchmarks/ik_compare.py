"""Differential IK: our damped least squares (unsnap.control.ik) vs mink's QP (daqp), on the
same one-arm model, same limits and the same targets.

Prints, per solver: the cost of one step (median and p99 over steps along a slowly moving
target, as in the 1 kHz loop), and the quality on a set of reachable targets from the home
pose at 1 ms steps (steps to 1 mm / 0.5 deg, final error) plus joint-limit handling on random
targets. Run: python benchmarks/ik_compare.py [--steps 3000]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from unsnap.control.fast_so3 import exp_rotvec
from unsnap.control.ik import DifferentialIK, IKConfig
from unsnap.control.ik_mink import MinkIK
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.robots.sim.cell import CellConfig

DT = 0.001
Q_HOME = np.array([0.0, -0.34, 0.0, -1.82, 0.0, 0.88, 0.0])  # the IK tests' start pose
TARGETS = [
    ((0.10, 0.15, -0.10), (0.3, 0.0, 0.2)),
    ((-0.15, 0.10, 0.05), (0.0, -0.4, 0.0)),
    ((0.0, 0.25, 0.10), (0.0, 0.0, -0.6)),
    ((0.08, 0.10, -0.05), (0.2, 0.2, 0.2)),
    ((0.0, 0.0, 0.0), (0.0, 0.0, 1.2)),
]


def left_arm() -> ArmKinematics:
    m = CellConfig().arms[0]
    return ArmKinematics(T_world_base_from_mount(m.base_pos, m.base_yaw))


def step_cost(ik, kin: ArmKinematics, steps: int) -> tuple[float, float]:
    """(median, p99) [s] of one step tracking a target moving at 0.1 m/s."""
    T0 = kin.fk(Q_HOME)
    q = Q_HOME.copy()
    times = []
    for k in range(steps):
        T = T0.copy()
        T[:3, 3] += (0.1 * k * DT, 0.0, 0.0)
        t0 = time.perf_counter()
        r = ik.step(q, T, DT, Q_HOME)
        times.append(time.perf_counter() - t0)
        q = r.q
    a = np.array(times[100:])
    return float(np.median(a)), float(np.percentile(a, 99))


def quality(ik, kin: ArmKinematics) -> tuple[list[int], float, float]:
    """Steps to reach each target (1 mm and 0.5 deg) and the worst final errors."""
    steps, worst_p, worst_r = [], 0.0, 0.0
    for dp, dr in TARGETS:
        T = kin.fk(Q_HOME)
        T[:3, 3] += dp
        T[:3, :3] = exp_rotvec(*dr) @ T[:3, :3]
        q = Q_HOME.copy()
        reached = -1
        for k in range(4000):
            r = ik.step(q, T, DT, Q_HOME)
            if reached < 0 and r.position_error < 1e-3 and math.degrees(r.orientation_error) < 0.5:
                reached = k
            q = r.q
        r = ik.step(q, T, DT)
        steps.append(reached)
        worst_p = max(worst_p, r.position_error)
        worst_r = max(worst_r, r.orientation_error)
    return steps, worst_p, worst_r


def limit_violations(ik, kin: ArmKinematics, n: int = 20) -> int:
    """Steps, over random far targets, that leave the joint range (should be 0)."""
    rng = np.random.default_rng(0)
    lim = kin.limits
    bad = 0
    for _ in range(n):
        T = np.eye(4)
        T[:3, :3] = exp_rotvec(*rng.uniform(-np.pi, np.pi, 3))
        T[:3, 3] = kin.T_world_base[:3, 3] + rng.uniform([-0.9, -0.9, -0.5], [0.9, 0.9, 1.2])
        q = Q_HOME.copy()
        for _ in range(200):
            q = ik.step(q, T, DT, Q_HOME).q
            bad += int(np.any(q < lim.lower) or np.any(q > lim.upper))
    return bad


def compare(steps: int = 3000) -> dict[str, tuple[float, float]]:
    """Step cost (median, p99) [s] of each solver, measured now on this machine."""
    kin = left_arm()
    return {
        "dls": step_cost(DifferentialIK(kin, IKConfig()), kin, steps),
        "mink-daqp": step_cost(MinkIK(left_arm(), IKConfig()), left_arm(), steps),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--steps", type=int, default=3000, help="timed steps per solver")
    args = ap.parse_args()
    costs = compare(args.steps)
    for name, make in (("dls", DifferentialIK), ("mink-daqp", MinkIK)):
        kin = left_arm()
        ik = make(kin, IKConfig())
        med, p99 = costs[name]
        reached, ep, er = quality(ik, kin)
        viol = limit_violations(make(left_arm(), IKConfig()), left_arm())
        print(
            f"{name:10s} step median {1e6 * med:6.1f} us  p99 {1e6 * p99:6.1f} us | "
            f"steps to 1 mm/0.5 deg {reached} | final {1e3 * ep:.3f} mm "
            f"{math.degrees(er):.4f} deg | joint-limit violations {viol}"
        )
    ratio = costs["mink-daqp"][0] / costs["dls"][0]
    print(f"mink (daqp) / DLS step cost: {ratio:.1f}x")


if __name__ == "__main__":
    main()
