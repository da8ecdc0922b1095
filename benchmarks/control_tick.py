"""Cost of one control tick for one arm (admittance + safety + IK, in HYBRID mode, target
moving, wrench present), against the 1 ms FRI cycle; plus the cost of the pieces and of one
DLS step vs one mink (daqp) step, measured in the same run.

The arm is kinematic (the measured joints are the last command) so that only the
controller is timed, not the physics. Aim (DESIGN §5, issue 5): median <= 0.1 ms and
p99 <= 0.3 ms; issue 16: <= 50 us per arm (both arms <= 100 us per 2 ms tick). It also
prints the controller's build time (the numba kernels compiled, or loaded from their disk
cache) and the compiled IK step against its float form (`step_float`) in the same run.
Run: python benchmarks/control_tick.py [--ticks 20000]
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from unsnap.control.arm_controller import ArmController
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.control.modes import ArmMode
from unsnap.models.iiwa import home_configuration
from unsnap.robots.base import ArmState
from unsnap.robots.sim.cell import CellConfig

sys.path.insert(0, str(Path(__file__).parent))
from ik_compare import compare

DT = 0.001
FRI_CYCLE = 0.001


def _controller() -> ArmController:
    m = CellConfig().arms[0]
    ctl = ArmController(ArmKinematics(T_world_base_from_mount(m.base_pos, m.base_yaw)), dt=DT)
    q = home_configuration()
    ctl.reset(ArmState(0.0, q, np.zeros(7), q, np.zeros(6)))
    ctl.set_mode(ArmMode.HYBRID)
    return ctl


def time_ticks(n: int) -> np.ndarray:
    """Wall time [s] of n ticks: a hand circling at 0.1 m/s, a 10 N pull plus sensor noise."""
    ctl = _controller()
    rng = np.random.default_rng(0)
    T0 = ctl.T_world_cmd.copy()
    q = ctl.q_cmd.copy()
    zeros = np.zeros(7)
    out = np.empty(n)
    for k in range(n):
        t = k * DT
        T = T0.copy()
        T[:3, 3] += 0.05 * np.array([np.sin(2 * t), 1.0 - np.cos(2 * t), 0.0])
        w = np.array([0.0, 10.0, 0.0, 0.0, 0.0, 0.3]) + rng.normal(0.0, 0.05, 6)
        state = ArmState(t, q, zeros, q, w)
        t0 = time.perf_counter()
        cmd = ctl.tick(t, T, state, w)
        out[k] = time.perf_counter() - t0
        q = cmd.q
    return out


def time_pieces(n: int) -> dict[str, float]:
    """Median cost [s] of the three stages, each called alone on a warm controller."""
    ctl = _controller()
    T = ctl.T_world_cmd.copy()
    w = np.array([0.0, 10.0, 0.0, 0.0, 0.0, 0.3])
    q = ctl.q_cmd.copy()
    # Two joint vectors in turn: the kinematics skip an update at the joints of the last
    # one, which a real tick never asks for (its joints moved since).
    qs = (q, q + 1e-9)
    stages = {
        "admittance": lambda k: ctl.admittance.step(w),
        "safety": lambda k: ctl.safety.command(T, w),
        "ik": lambda k: ctl.ik.step(qs[k & 1], T, DT, q),
    }
    res = {}
    for name, f in stages.items():
        ts = np.empty(n)
        for k in range(n):
            t0 = time.perf_counter()
            f(k)
            ts[k] = time.perf_counter() - t0
        res[name] = float(np.median(ts))
    return res


def time_ik_forms(n: int, block: int = 250) -> tuple[float, float]:
    """Median cost [s] of the compiled IK step and of its float form (`step_float`, the
    step before it was compiled) on the same inputs, in alternating blocks of calls."""
    ctl = _controller()
    T = ctl.T_world_cmd.copy()
    q = ctl.q_cmd.copy()
    qs = (q, q + 1e-9)
    ik = ctl.ik
    forms = (ik.step, ik.step_float)
    ts: tuple[list[float], list[float]] = ([], [])
    for b in range(2 * max(1, n // block)):
        f, out = forms[b & 1], ts[b & 1]
        for k in range(block):
            t0 = time.perf_counter()
            f(qs[k & 1], T, DT, q)
            out.append(time.perf_counter() - t0)
    return float(np.median(ts[0])), float(np.median(ts[1]))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--ticks", type=int, default=20000, help="timed ticks")
    args = ap.parse_args()
    t0 = time.perf_counter()
    _controller()
    print(
        f"controller built in {time.perf_counter() - t0:.2f} s "
        "(its kernels compiled, or loaded from numba's cache)"
    )
    time_ticks(1000)  # warm-up
    ticks = time_ticks(args.ticks)
    med, p99 = float(np.median(ticks)), float(np.percentile(ticks, 99))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(
        f"control tick, one arm (HYBRID: admittance + safety + IK), {args.ticks} ticks, "
        f"load average {load:.2f} on {os.cpu_count()} cores"
    )
    print(
        f"  median {1e6 * med:6.1f} us  = {med / FRI_CYCLE:.3f} of the 1 ms FRI cycle (aim <= 0.1)"
    )
    print(
        f"  p99    {1e6 * p99:6.1f} us  = {p99 / FRI_CYCLE:.3f} of the 1 ms FRI cycle (aim <= 0.3)"
    )
    print(f"  max    {1e6 * ticks.max():6.1f} us")
    pieces = time_pieces(5000)
    print("  pieces (median): " + ", ".join(f"{k} {1e6 * v:.1f} us" for k, v in pieces.items()))
    c, p = time_ik_forms(5000)
    print(
        f"  IK step compiled {1e6 * c:.1f} us vs its float form {1e6 * p:.1f} us "
        f"(same run): {p / c:.1f}x"
    )
    costs = compare(3000)
    d, m = costs["dls"], costs["mink-daqp"]
    print(
        f"IK step, same run: DLS median {1e6 * d[0]:.1f} us (p99 {1e6 * d[1]:.1f}); "
        f"mink daqp median {1e6 * m[0]:.1f} us (p99 {1e6 * m[1]:.1f}); "
        f"mink / DLS {m[0] / d[0]:.1f}x"
    )
    print(
        f"  a tick with mink instead of DLS would take about "
        f"{1e6 * (med - d[0] + m[0]):.0f} us median"
    )


if __name__ == "__main__":
    main()
