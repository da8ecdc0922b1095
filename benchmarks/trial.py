"""Wall time of one headless trial and its real-time factor, split by where the time goes.

A proposed-method session (dual arm, affordance, hybrid) on the built-in condenser unit
with the simulated operator runs with a timeout of `--seconds` (16 s, the length of the
paper's trials) or until it ends; then the physics alone keeps stepping (nothing commands
the arms) until `--seconds` of session time. Timers wrapped around the calls split the
wall time into

- physics: `SimCell.step` (the joint servos' setpoints, the grippers, the snap-fit force
  law's step hook, the contact gate and `mujoco.mj_step`; the hooks and mj_step also shown
  on their own),
- control: `ArmController.tick` of every arm (mode reference, safety, IK),
- affordance: `Session.view` (the operator's screen: grasp candidates, arrows) and
  `Session._approach` (grasp selection and the snap),
- the rest: everything else in the session tick and the loop; the simulated operator, the
  failure monitors (`Session._monitor`: mount wrench, slip, snap-fit truth, timeout), the
  arms' state reads (`SimArm.read_state`) and building the tick's `Tick` record
  (`Session._make_tick`) also shown on their own.

Building the session (cell, affordance from the geometry, reachability) is timed apart.
Aim (DESIGN §5, issue #16): the session part at >= 5x real time on one core, the whole trial
>= 6x. The last lines give the physical limit: the bare `mj_step` rate of the same model
(from the state at the pull's start) and the session's time as a multiple of it.
Run: python benchmarks/trial.py [--seed 1] [--seconds 16]
"""

from __future__ import annotations

import argparse
import functools
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import mujoco

from unsnap.robots.sim.contact_gate import ContactGate
from unsnap.teleop.build import build_session
from unsnap.teleop.phases import Phase
from unsnap.teleop.session_config import SessionConfig


class Timers:
    """Accumulated wall time [s] and call counts per label."""

    def __init__(self) -> None:
        self.total: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    def wrap(self, label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        total, calls, clock = self.total, self.calls, time.perf_counter

        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                total[label] += clock() - t0
                calls[label] += 1

        return timed


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=1, help="operator and sensor seed")
    ap.add_argument("--seconds", type=float, default=16.0, help="session time of the trial [s]")
    args = ap.parse_args()

    wall0 = time.perf_counter()
    s = build_session(SessionConfig(timeout=args.seconds), seed=args.seed)
    build_wall = time.perf_counter() - wall0

    timers = Timers()
    cell = s.cell
    cell.step = timers.wrap("physics", cell.step)  # type: ignore[method-assign]
    cell._hooks[:] = [
        timers.wrap("contact gate" if isinstance(h, ContactGate) else "snap-fit hook", h)
        for h in cell._hooks
    ]
    for ctl in s.controllers.values():
        ctl.tick = timers.wrap("control", ctl.tick)  # type: ignore[method-assign]
    s.view = timers.wrap("affordance: view", s.view)  # type: ignore[method-assign]
    s._approach = timers.wrap("affordance: selection", s._approach)  # type: ignore[method-assign]
    s.operator.act = timers.wrap("operator model", s.operator.act)  # type: ignore[method-assign]
    s._monitor = timers.wrap("monitors", s._monitor)  # type: ignore[method-assign]
    s._make_tick = timers.wrap("tick record", s._make_tick)  # type: ignore[method-assign]
    for arm in cell.arms.values():
        arm.read_state = timers.wrap("arm state", arm.read_state)  # type: ignore[method-assign]
    bare_step = mujoco.mj_step
    mujoco.mj_step = timers.wrap("mj_step", bare_step)  # the cell calls it through the module
    try:
        pull_state = None  # the cell at the start of the pull: both grippers on the parts
        t0 = time.perf_counter()
        while not s.phase.terminal and s.t < args.seconds - 1e-9:
            s.tick()
            if pull_state is None and s.phase is Phase.PULL:
                pull_state = mujoco.MjData(cell.model)
                mujoco.mj_copyData(pull_state, cell.model, cell.data)
        session_wall = time.perf_counter() - t0
        session_time = s.t
        session_split = dict(timers.total)
        t1 = time.perf_counter()
        n = round((args.seconds - s.t) / cell.timestep)
        chunk = s.steps_per_tick
        while n > 0:
            cell.step(min(chunk, n))
            n -= chunk
        hold_wall = time.perf_counter() - t1
    finally:
        mujoco.mj_step = bare_step
    wall = session_wall + hold_wall
    sim = s.t
    r = s.result(session_wall)

    outcome = "success" if r.success else f"failed: {r.failure.value if r.failure else '?'}"
    print(
        f"trial: proposed, seed {args.seed}, {outcome} at t = {session_time:.2f} s"
        + (f" (cover released at {r.disassembly_time:.2f} s)" if r.success else "")
        + f"; physics alone to {sim:.2f} s"
    )
    print(
        f"cell: timestep {cell.timestep * 1e3:g} ms, control period "
        f"{s.steps_per_tick * cell.timestep * 1e3:g} ms; session built in {build_wall:.2f} s"
    )
    print(
        f"wall time: {wall:.2f} s for {sim:.2f} s simulated -> real-time factor "
        f"{sim / wall:.2f} (1 s of trial takes {wall / sim:.3f} s)"
    )
    print(
        f"  session part: {session_wall:.2f} s for {session_time:.2f} s -> "
        f"{session_time / session_wall:.2f}x real time; physics-only part: {hold_wall:.2f} s "
        f"for {sim - session_time:.2f} s -> "
        f"{(sim - session_time) / hold_wall if hold_wall > 0 else float('nan'):.2f}x"
    )

    tot = timers.total
    affordance = tot["affordance: view"] + tot["affordance: selection"]
    rest = wall - tot["physics"] - tot["control"] - affordance

    def line(label: str, seconds: float, calls: int | None = None, indent: str = "") -> None:
        share = 100.0 * seconds / wall
        per = f"  {1e6 * seconds / calls:8.1f} us/call x {calls}" if calls else ""
        print(
            f"{indent}{label:<24s} {seconds:7.2f} s {share:5.1f} %  "
            f"{seconds / sim:6.3f} s per simulated s{per}"
        )

    # What the timers themselves cost: a wrapped no-op, times the number of timed calls.
    probe = Timers().wrap("probe", lambda: None)
    k = 20000
    c0 = time.perf_counter()
    for _ in range(k):
        probe()
    overhead = (time.perf_counter() - c0) / k * sum(timers.calls.values())
    print(f"where the wall time goes (whole trial; the timers add about {1e3 * overhead:.0f} ms):")
    line("physics", tot["physics"], timers.calls["physics"])
    line("mj_step", tot["mj_step"], timers.calls["mj_step"], indent="  ")
    line("snap-fit hook", tot["snap-fit hook"], timers.calls["snap-fit hook"], indent="  ")
    line("contact gate", tot["contact gate"], timers.calls["contact gate"], indent="  ")
    other = tot["physics"] - tot["mj_step"] - tot["snap-fit hook"] - tot["contact gate"]
    line("servos, grippers", other, indent="  ")
    line("control", tot["control"], timers.calls["control"])
    line("affordance", affordance)
    line("view", tot["affordance: view"], timers.calls["affordance: view"], indent="  ")
    line(
        "selection",
        tot["affordance: selection"],
        timers.calls["affordance: selection"],
        indent="  ",
    )
    line("rest", rest)
    line("operator model", tot["operator model"], timers.calls["operator model"], indent="  ")
    line("monitors", tot["monitors"], timers.calls["monitors"], indent="  ")
    line("arm state reads", tot["arm state"], timers.calls["arm state"], indent="  ")
    line("tick record", tot["tick record"], timers.calls["tick record"], indent="  ")
    line(
        "session logic, loop",
        rest - tot["operator model"] - tot["monitors"] - tot["arm state"] - tot["tick record"],
        indent="  ",
    )
    # The physical limit: bare mj_step of the same model from the pull's start (contacts of
    # both grippers and the parts), nothing else; the session against it.
    if pull_state is not None:
        k = 2000
        c0 = time.perf_counter()
        for _ in range(k):
            bare_step(cell.model, pull_state)
        bare = (time.perf_counter() - c0) / k
        rate = cell.timestep / bare
        print(
            f"physical limit: bare mj_step of this model {1e6 * bare:.1f} us/step -> "
            f"{rate:.2f}x real time; the session part takes "
            f"{(session_wall / session_time) / (bare / cell.timestep):.2f}x as long"
        )
    ticks = timers.calls["control"] // max(1, len(s.controllers))
    if ticks:
        per_tick = (session_wall - session_split.get("physics", 0.0)) / ticks
        print(
            f"per control tick (session part, {ticks} ticks): {1e3 * per_tick:.3f} ms of "
            f"non-physics work against a {s.steps_per_tick * cell.timestep * 1e3:g} ms period"
        )


if __name__ == "__main__":
    main()
