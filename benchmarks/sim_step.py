"""Simulation speed of the full work cell (both arms, grippers, appliance).

Prints simulated seconds per wall second for `SimCell.step` (our servo setpoint generators
and hooks around `mj_step`) and for bare `mujoco.mj_step` on the same model and state, and
their ratio. Run: python benchmarks/sim_step.py [--seconds 4]
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from unsnap.robots.sim.sim import SimCell


def _prepare() -> SimCell:
    cell = SimCell()
    # A representative load: both arms moving, one gripper closed.
    for arm in cell.arms.values():
        arm.send_joint_command(arm.read_state().q + np.radians([20, 10, -15, 10, 20, -10, 40]))
    cell.grippers["left"].close(force=60.0)
    cell.run_for(0.2)
    return cell


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=4.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    ours, tracking, bare = [], [], []
    for _ in range(args.repeats):
        cell = _prepare()
        n = round(args.seconds / cell.timestep)
        t0 = time.perf_counter()
        cell.step(n)
        ours.append(args.seconds / (time.perf_counter() - t0))
        # Teleoperation-like: a new joint goal for both arms every 2 ms (a moving target).
        cell = _prepare()
        arms = list(cell.arms.values())
        q0 = [a.read_state().q for a in arms]
        t0 = time.perf_counter()
        for k in range(n // 2):
            for a, q in zip(arms, q0, strict=True):
                a.send_joint_command(q + 0.2 * np.sin(2 * np.pi * 0.5 * k * 0.002))
            cell.step(2)
        tracking.append(args.seconds / (time.perf_counter() - t0))
        cell = _prepare()
        m, d = cell.model, cell.data
        t0 = time.perf_counter()
        for _ in range(n):
            mujoco.mj_step(m, d)
        bare.append(args.seconds / (time.perf_counter() - t0))
    o, b, tr = float(np.median(ours)), float(np.median(bare)), float(np.median(tracking))
    print(
        f"cell: nbody {cell.model.nbody} nv {cell.model.nv} nu {cell.model.nu} "
        f"timestep {cell.timestep * 1e3:g} ms"
    )
    print(
        f"SimCell.step   : {o:6.1f} simulated s / wall s  ({1e6 * cell.timestep / o:5.1f} us/step)"
    )
    print(
        f"bare mj_step   : {b:6.1f} simulated s / wall s  ({1e6 * cell.timestep / b:5.1f} us/step)"
    )
    print(
        f"tracking goals : {tr:6.1f} simulated s / wall s  ({1e6 * cell.timestep / tr:5.1f} us/step,"
        " a new goal for both arms every 2 ms)"
    )
    print(f"ratio ours/bare: {b / o:.2f}x (goals reached), {b / tr:.2f}x (tracking)")


if __name__ == "__main__":
    main()
