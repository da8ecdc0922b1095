"""The viewer never blocks its caller, draws the newest frame at its own rate, survives bad
frames, and builds the same scene on a real viser server as in memory."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from tests.viz.conftest import box_cell
from tests.viz.helpers import make_candidates, make_directions, make_hooks
from unsnap.robots.sim.sim import SimCell
from unsnap.viz import ArmStatus, BodyPoses, HandView, Viewer, ViewerFrame
from unsnap.viz.memory import MemoryGui, MemoryScene


def test_maybe_update_throttles_to_the_rate() -> None:
    v = Viewer(None, headless=True, rate_hz=10.0)
    assert not v.maybe_update(0.0)  # nothing submitted
    f1 = ViewerFrame(phase="a")
    v.submit(f1)
    assert v.maybe_update(0.0)
    assert not v.maybe_update(0.5)  # already drawn
    v.submit(ViewerFrame(phase="b"))
    v.submit(f3 := ViewerFrame(phase="c"))  # newest wins
    assert not v.maybe_update(0.05)  # drawn at 0.0, the next is due at 0.1
    assert v.maybe_update(0.1)
    assert v.frames_drawn == 2 and v._drawn is f3
    assert isinstance(v.gui, MemoryGui) and "`c`" in v.gui["hud/phase"].props["content"]


def test_submit_never_blocks_and_the_thread_draws_the_newest(cell: SimCell) -> None:
    """While the drawing thread is stuck in a draw (here: waiting for the scene's lock,
    which the test holds), 1000 submits all return, and once it can draw again it goes
    straight to the newest frame instead of drawing the backlog."""
    v = Viewer(cell.model, headless=True, background=True, rate_hz=50.0)
    try:
        frames = [ViewerFrame(t=i * 1e-3, phase=f"p{i}") for i in range(1000)]
        with v._lock:  # every draw takes it: the thread cannot draw meanwhile
            for f in frames:
                v.submit(f)
            assert v.latest is frames[-1] and v.frames_drawn == 0
        assert v.wait_drawn(frames[-1], timeout=30.0)
        # at most the frame it was holding when the lock was released, then the newest
        assert v.frames_drawn <= 2
    finally:
        v.close()
    assert v._thread is None


def test_a_bad_frame_is_logged_and_the_next_one_drawn(cell: SimCell) -> None:
    v = Viewer(cell.model, headless=True, background=True, rate_hz=100.0)
    try:
        bad = ViewerFrame(bodies=BodyPoses(np.zeros((2, 3)), np.zeros((2, 4))))  # too few bodies
        v.submit(bad)
        deadline = time.monotonic() + 30.0  # a timeout, not a latency bound
        while v.last_error is None and time.monotonic() < deadline:
            time.sleep(0.01)
        assert isinstance(v.last_error, IndexError)
        good = ViewerFrame(phase="recovered", bodies=BodyPoses.capture(cell.data))
        v.submit(good)
        assert v.wait_drawn(good)
    finally:
        v.close()


def _frame(cell: SimCell, k: int) -> ViewerFrame:
    c = make_candidates(5)
    return ViewerFrame(
        t=cell.t,
        phase="pull",
        bodies=BodyPoses.capture(cell.data),
        arms=(ArmStatus("left", wrench=np.full(6, float(k))), ArmStatus("right")),
        hand=HandView(T_world_hand=np.eye(4)),
        grasps=(dataclasses.replace(c, in_reach=k % 5),),
        directions=make_directions(),
        warnings=("slip",) if k % 2 else (),
    )


def test_the_viser_scene_has_the_same_nodes_as_the_memory_scene(free_port: int) -> None:
    cell = box_cell()
    mem = Viewer(cell.model, headless=True, hooks=make_hooks())
    live = Viewer(cell.model, port=free_port, background=False, hooks=make_hooks())
    try:
        assert live.url == f"http://127.0.0.1:{free_port}"
        for arm in cell.arms.values():
            arm.send_joint_command(arm.read_state().q + 0.4)
        for k in range(30):
            cell.step(20)
            f = _frame(cell, k)
            mem.update(f)
            live.update(f)
        assert isinstance(mem.scene, MemoryScene)
        assert sorted(live.scene._handles) == sorted(mem.scene.nodes)  # type: ignore[attr-defined]
        h = live.scene._handles["/robots/left/link7"]  # type: ignore[attr-defined]
        np.testing.assert_allclose(h.position, cell.data.body("left/link7").xpos, atol=1e-6)
        assert live.gui.value("controls/arm") == "left"
        live.update(dataclasses.replace(f, active_arm="right"))
        assert live.gui.value("controls/arm") == "right"
        assert live.commands.drain() == []  # showing the session's arm is not a command
    finally:
        live.close()


def test_due_tells_the_session_when_to_build_a_frame() -> None:
    v = Viewer(None, headless=True, rate_hz=10.0)
    assert v.due(0.0)
    v.submit(ViewerFrame())
    submitted = v._last_submit  # the clock as submit read it (no race with this thread)
    assert not v.due(submitted + 0.05)
    assert v.due(submitted + 0.11)
