"""Re-anchoring after a resume: the first command is the held pose, the hand's motion from
there is ramped in (smoothstep over the ramp), the rotation re-paired; another arm passes
through."""

import numpy as np
import pytest

from unsnap.geometry.se3 import make_transform, rotvec_to_matrix
from unsnap.teleop.transport.reanchor import ResumeAnchor, smoothstep
from unsnap.teleop.view import HandCommand

from .helpers import pose


def cmd(T, t=0.0, arm="right"):
    return HandCommand(t, T, True, arm)


def test_smoothstep_ends_flat():
    assert smoothstep(-1) == 0.0 and smoothstep(0.5) == 0.5 and smoothstep(2) == 1.0
    e = 1e-6
    assert smoothstep(e) / e < 1e-5 and (1 - smoothstep(1 - e)) / e < 1e-5


def test_before_any_resume_the_hand_passes_through():
    a = ResumeAnchor(0.5)
    T = pose(np.random.default_rng(0))
    out = a.apply(cmd(T), 0.0, False)
    assert np.array_equal(out.T_world_target, T) and out.grip_closed and out.arm == "right"
    hold = HandCommand(0.1, None, True, "right")
    assert a.apply(hold, 0.1, False) is hold


def test_resume_reanchors_to_the_held_pose_and_ramps_the_motion_in():
    rng = np.random.default_rng(1)
    a = ResumeAnchor(0.5)
    T_held = pose(rng)
    a.apply(cmd(T_held), 0.0, False)  # the last pose before the loss
    # The link is lost (the gate's holds pass through), then resumes with the hand 0.3 m away
    # and turned; the first valid pose comes a tick after the resume (operator's own hold).
    assert a.apply(HandCommand(1.0, None, True, "right"), 1.0, True).T_world_target is None
    R_turn = rotvec_to_matrix([0.0, 0.0, 0.4])
    T_new = make_transform(R_turn @ T_held[:3, :3], T_held[:3, 3] + [0.3, 0.0, 0.0])
    first = a.apply(cmd(T_new, 1.002), 1.002, False)
    assert np.allclose(first.T_world_target, T_held)  # no jump
    # The hand moves on by d and turns by 0.2 rad at once, halfway through the ramp: the
    # command takes smoothstep(0.5) = 1/2 of that motion, and drops the rest.
    d = np.array([0.0, 0.02, 0.0])
    T_moved = make_transform(rotvec_to_matrix([0.0, 0.0, 0.2]) @ T_new[:3, :3], T_new[:3, 3] + d)
    mid = a.apply(cmd(T_moved, 1.252), 1.252, False).T_world_target
    assert np.allclose(mid[:3, 3], T_held[:3, 3] + 0.5 * d)
    R_half = rotvec_to_matrix([0.0, 0.0, 0.1])
    assert np.allclose(mid[:3, :3], R_half @ T_held[:3, :3])
    # The hand stays: so does the command; after the ramp the hand's motion counts fully.
    assert np.allclose(a.apply(cmd(T_moved, 1.6), 1.6, False).T_world_target, mid)
    e = np.array([0.01, 0.0, -0.01])
    T_on = T_moved.copy()
    T_on[:3, 3] += e
    end = a.apply(cmd(T_on, 1.7), 1.7, False).T_world_target
    assert np.allclose(end[:3, 3], mid[:3, 3] + e) and np.allclose(end[:3, :3], mid[:3, :3])
    (r,) = a.resumes
    assert r.t == pytest.approx(1.002) and np.allclose(r.T_held, T_held)


def test_the_ramp_keeps_the_command_continuous_and_never_faster_than_the_hand():
    """A hand moving at 40 mm/s, 5 cm from the held pose, through a resume: the command
    starts at the held pose, never steps further than the hand does in a tick, speeds up
    smoothly, and runs at the hand's speed after the ramp (the ramp dropped v * ramp / 2)."""
    a = ResumeAnchor(0.5)
    T0 = pose(np.random.default_rng(2))
    a.apply(cmd(T0), 0.0, False)
    v, dt = np.array([0.04, 0.0, 0.0]), 0.002
    resumed = True
    p = []
    for k in range(500):
        t = 2.0 + dt * k
        T = T0.copy()
        T[:3, 3] += 0.05 + v * (t - 2.0)
        p.append(a.apply(cmd(T, t), t, resumed).T_world_target[:3, 3])
        resumed = False
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    assert np.allclose(p[0], T0[:3, 3])
    assert steps.max() <= 0.04 * dt + 1e-12 and steps[0] < 1e-8
    assert np.all(np.diff(steps[:250]) >= -1e-12)  # speeding up, never a jerk back
    assert steps[-1] == pytest.approx(0.04 * dt)
    travelled = np.linalg.norm(p[-1] - p[0])
    assert travelled == pytest.approx(0.04 * (499 * dt - 0.25), abs=2e-4)


def test_a_resume_on_another_arm_passes_the_hand_through():
    rng = np.random.default_rng(3)
    a = ResumeAnchor(0.5)
    a.apply(cmd(pose(rng), arm="left"), 0.0, False)
    T = pose(rng)
    out = a.apply(cmd(T, 1.0, arm="right"), 1.0, True)
    assert np.array_equal(out.T_world_target, T) and a.resumes == []
