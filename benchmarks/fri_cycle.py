"""FRI cycle time of the iiwa adapter against the fake FRI client, as a fraction of the
sample time.

1. compute: our per-cycle work (state read, wrench estimate through the MuJoCo Jacobian,
   command guard, publishing) with a new goal every cycle, unpaced; percentiles of the time
   spent inside our callback and their ratio to each FRI sample time.
2. paced: `IiwaFRI` end to end at the sample time (thread runner, then process runner)
   while the main thread sends goals at 500 Hz like a teleop loop; achieved period and
   callback time percentiles.

Run: python benchmarks/fri_cycle.py [--seconds 2] [--no-process]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from unsnap.robots.kuka.bindings import make_application, make_client
from unsnap.robots.kuka.config import FRI_SAMPLE_TIMES, FRIConfig
from unsnap.robots.kuka.cycle import FRICycle
from unsnap.robots.kuka.exchange import Exchange
from unsnap.robots.kuka.fake_fri import (
    ESessionState,
    FakeFRI,
    FakeFRISource,
    FakeRobotScript,
    Phase,
    default_phases,
)
from unsnap.robots.kuka.iiwa_fri import IiwaFRI
from unsnap.robots.kuka.session import SessionState
from unsnap.robots.kuka.wrench import ExternalWrenchEstimator


def _torques(t: float, q: np.ndarray) -> np.ndarray:
    return np.array([1.0, -2.0, 0.5, 3.0, -0.5, 0.2, 0.1]) * (1.0 + 0.1 * np.sin(10 * t))


def _pct(x: np.ndarray) -> tuple[float, float, float, float]:
    return (
        float(np.median(x)),
        float(np.percentile(x, 99)),
        float(np.max(x)),
        float(np.mean(x)),
    )


def compute(seconds: float, sample_time: float = 0.001) -> np.ndarray:
    """Unpaced: callback times [s] over `seconds` of robot time at 1 ms cycles."""
    phases = (
        Phase(ESessionState.COMMANDING_WAIT, 0.01),
        Phase(ESessionState.COMMANDING_ACTIVE, seconds),
    )
    script = FakeRobotScript(phases=phases, sample_time=sample_time, tau_ext=_torques)
    cfg = FRIConfig(runner="thread", sample_time=sample_time)
    arm = IiwaFRI(cfg)
    fri = FakeFRI(script)
    ex = Exchange()
    cycle = FRICycle(
        cfg, ex, limits=arm._guard_limits,
        estimator=ExternalWrenchEstimator(cfg.wrench, dt=sample_time),
    )  # fmt: skip
    # the loop's own glue: the receive timeout ends step() once the script runs out
    app, _connection = make_application(fri, make_client(fri, cycle), cfg)
    app.connect(cfg.port, cfg.host)
    q0 = np.array(script.q0)
    k = 0
    while True:
        ex.post_goal(q0 + 0.3 * np.sin(2 * np.pi * 0.5 * k * sample_time))
        if not app.step():
            break
        k += 1
    if fri.robot.violations:
        raise SystemExit(f"fake FRI reported violations: {fri.robot.violations[:3]}")
    return np.array(fri.robot.callback_times[20:])  # skip warm-up


def paced(runner: str, seconds: float, sample_time: float) -> dict[str, float]:
    """End to end at the sample time while the main thread streams goals at 500 Hz."""
    script = FakeRobotScript(
        phases=default_phases(seconds), sample_time=sample_time, realtime=True, tau_ext=_torques
    )
    cfg = FRIConfig(
        runner=runner,  # type: ignore[arg-type]
        sample_time=sample_time,
        connect_timeout=30.0,
        stale_timeout=1.0,
    )
    arm = IiwaFRI(cfg, source=FakeFRISource(script))
    with arm:
        while arm.session_state != SessionState.COMMANDING_ACTIVE:
            time.sleep(0.001)
        q0 = arm.read_state().q
        s0, t0 = arm.snapshot(), time.monotonic()
        while time.monotonic() - t0 < seconds * 0.9:
            arm.send_joint_command(q0 + 0.2 * np.sin(2 * np.pi * 0.5 * (time.monotonic() - t0)))
            time.sleep(0.002)
        s1 = arm.snapshot()
        cyc = arm.cycle
    out = {
        "period_mean": (s1.wall - s0.wall) / max(1, s1.cycles - s0.cycles),
        "period_max": s1.period_max,
        "callback_mean": s1.cycle_time_mean,
        "callback_max": s1.cycle_time_max,
        "overruns": float(s1.overruns),
        "cycles": float(s1.cycles),
    }
    if cyc is not None:  # thread runner: full distributions
        out["period_p99"] = float(np.percentile(cyc.recent_periods()[50:], 99))
        out["callback_median"] = float(np.median(cyc.recent_timings()[50:]))
        out["callback_p99"] = float(np.percentile(cyc.recent_timings()[50:], 99))
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=2.0, help="robot seconds per run")
    ap.add_argument("--paced-sample-time", type=float, default=0.002)
    ap.add_argument("--no-process", action="store_true", help="skip the process runner")
    args = ap.parse_args()

    cb = compute(args.seconds)
    med, p99, mx, mean = _pct(cb)
    print(f"compute (unpaced, new goal every cycle, {cb.size} cycles):")
    print(f"  callback time  median {med * 1e6:6.1f} us  p99 {p99 * 1e6:6.1f} us  "
          f"max {mx * 1e6:7.1f} us  mean {mean * 1e6:6.1f} us")  # fmt: skip
    for st in FRI_SAMPLE_TIMES:
        print(f"  sample time {st * 1e3:4g} ms: median/sample {med / st:6.3f}   "
              f"p99/sample {p99 / st:6.3f}   max/sample {mx / st:6.3f}")  # fmt: skip

    st = args.paced_sample_time
    for runner in ("thread", *(() if args.no_process else ("process",))):
        r = paced(runner, args.seconds, st)
        print(f"paced, {runner} runner, sample time {st * 1e3:g} ms, goals at 500 Hz, "
              f"{r['cycles']:.0f} cycles:")  # fmt: skip
        line = f"  period  mean {r['period_mean'] / st:5.3f} x sample"
        if "period_p99" in r:
            line += f"  p99 {r['period_p99'] / st:5.3f} x"
        print(line + f"  max {r['period_max'] / st:5.3f} x")
        line = f"  callback mean {r['callback_mean'] * 1e6:6.1f} us ({r['callback_mean'] / st:5.3f} x sample)"
        if "callback_p99" in r:
            line += f"  median {r['callback_median'] * 1e6:6.1f} us  p99 {r['callback_p99'] * 1e6:6.1f} us ({r['callback_p99'] / st:5.3f} x)"
        print(line + f"  max {r['callback_max'] * 1e6:7.1f} us")
        print(f"  overruns (callback > sample time): {r['overruns']:.0f}")


if __name__ == "__main__":
    main()
