"""Measure what the viewer costs: drawing one frame (in memory, and on a viser server with
no browser attached), and how much a drawing thread slows a 1 kHz simulation loop.

    python -m unsnap.viz.bench [--frames 300] [--seconds 15] [--repeats 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import socket
import time

import numpy as np

from unsnap.geometry.se3 import make_transform
from unsnap.robots.sim.sim import SimCell
from unsnap.viz.frame import ArmStatus, BodyPoses, GraspCandidates, HandView, ViewerFrame
from unsnap.viz.viewer import Viewer


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _candidates(n: int = 40) -> GraspCandidates:
    rng = np.random.default_rng(0)
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, 3] = rng.normal(0.0, 0.1, (n, 3))
    return GraspCandidates("cover", T, np.full(n, 0.03), rng.random(n))


def _moving_cell() -> SimCell:
    cell = SimCell()
    for arm in cell.arms.values():
        arm.send_joint_command(arm.read_state().q + 0.6)
    return cell


def frame_cost(viewer: Viewer, cell: SimCell, frames: int) -> np.ndarray:
    """[s] per drawn frame: both arms moving, 40 ghosts, the in-reach one changing."""
    c = _candidates()
    out = []
    for k in range(frames):
        cell.step(20)
        f = ViewerFrame(
            t=cell.t,
            phase="pull",
            bodies=BodyPoses.capture(cell.data),
            arms=(ArmStatus("left", wrench=np.full(6, k * 0.1)), ArmStatus("right")),
            hand=HandView(T_world_hand=make_transform(p=[0.0, -0.5, 0.5 + 1e-3 * k])),
            grasps=(dataclasses.replace(c, in_reach=k % len(c)),),
        )
        out.append(viewer.update(f))
    return np.array(out)


def loop_rate(seconds: float, viewer: Viewer | None) -> float:
    """Simulated seconds per wall second of a 1 ms step loop that submits at the viewer's rate."""
    cell = _moving_cell()
    n = round(seconds / cell.timestep)
    t0 = time.perf_counter()
    for _ in range(n):
        cell.step()
        if viewer is not None and viewer.due():
            viewer.submit(ViewerFrame(t=cell.t, bodies=BodyPoses.capture(cell.data)))
    return cell.t / (time.perf_counter() - t0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--seconds", type=float, default=15.0, help="simulated time per loop run")
    ap.add_argument("--repeats", type=int, default=3, help="loop runs each way (best kept)")
    args = ap.parse_args()
    cell = _moving_cell()
    mem = frame_cost(Viewer(cell.model, headless=True), cell, args.frames)
    live = Viewer(_moving_cell().model, port=_free_port(), background=False)
    try:
        srv = frame_cost(live, _moving_cell(), args.frames)
    finally:
        live.close()
    print(
        f"draw one frame, in memory : median {np.median(mem) * 1e3:.3f} ms, p95 {np.percentile(mem, 95) * 1e3:.3f} ms"
    )
    print(
        f"draw one frame, viser     : median {np.median(srv) * 1e3:.3f} ms, p95 {np.percentile(srv, 95) * 1e3:.3f} ms"
    )
    # Alternate the two cases and keep each one's best run: the machine is shared.
    base, with_viewer, drawn = 0.0, 0.0, 0
    for _ in range(args.repeats):
        base = max(base, loop_rate(args.seconds, None))
        threaded = Viewer(_moving_cell().model, port=_free_port(), rate_hz=20.0)
        try:
            with_viewer = max(with_viewer, loop_rate(args.seconds, threaded))
            drawn = threaded.frames_drawn
        finally:
            threaded.close()
    print(f"1 kHz sim loop: {base:.2f}x real time alone, {with_viewer:.2f}x with the viewer "
          f"thread at 20 Hz ({drawn} frames drawn): ratio {with_viewer / base:.3f}")  # fmt: skip


if __name__ == "__main__":
    main()
