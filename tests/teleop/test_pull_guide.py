"""The pull guide (teleop/pull_guide.py): the hand sets how far, the arrows which way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from unsnap.teleop.pull_guide import PullGuide
from unsnap.teleop.view import Arrow

DIAG = np.array([0.0, -math.cos(math.radians(45)), math.sin(math.radians(45))])
OUT = np.array([0.0, -1.0, 0.0])
P0 = np.array([0.1, -0.2, 0.5])


def _guide() -> PullGuide:
    """Two arrows, the glitch filter off (these tests move the hand in big steps)."""
    a1 = Arrow(P0, DIAG, 0.02)
    return PullGuide((a1, Arrow(a1.tip, OUT, 0.07)), P0, P0, jump=math.inf)


def test_the_hands_sideways_error_does_not_reach_the_gripper():
    g = _guide()
    # the hand goes 30 mm along the first arrow and 8 mm sideways (a 15 deg error)
    hand = P0 + 0.03 * DIAG + 0.008 * np.array([1.0, 0.0, 0.0])
    p = g.point(hand, P0, 0.0)  # the gripper has not moved: the hooks hold
    np.testing.assert_allclose(p, P0 + 0.03 * DIAG, atol=1e-12)


def test_the_hand_eases_the_pull_off_but_never_pushes_the_part_back():
    g = _guide()
    g.point(P0 + 0.01 * DIAG, P0, 0.0)
    np.testing.assert_allclose(g.point(P0 + 0.004 * DIAG, P0, 0.0), P0 + 0.004 * DIAG, atol=1e-12)
    # a hand (or a tracking glitch) 10 cm back: the gripper stays where the arrow began
    np.testing.assert_allclose(g.point(P0 - 0.1 * DIAG, P0, 0.0), P0, atol=1e-12)


def test_the_next_arrow_is_taken_up_once_the_gripper_has_come_the_first_ones_length():
    g = _guide()
    hand = P0 + 0.05 * DIAG
    p1 = g.point(hand, P0 + 0.015 * DIAG, 0.0)  # the gripper lags: still on the first arrow
    assert g.index == 0
    np.testing.assert_allclose(p1, P0 + 0.05 * DIAG, atol=1e-12)
    tcp = P0 + 0.0201 * DIAG
    p2 = g.point(hand, tcp, 0.0)  # now it has come 20 mm: from here on, along the second
    assert g.index == 1
    np.testing.assert_allclose(p2, p1, atol=1e-12)  # no jump when the arrow changes
    # the hand keeps its own way (here still along the first arrow): only its component
    # along the second arrow counts
    p3 = g.point(hand + 0.04 * DIAG, tcp, 0.0)
    np.testing.assert_allclose(p3, p1 + 0.04 * (DIAG @ OUT) * OUT, atol=1e-12)


def test_the_last_arrow_goes_on_as_long_as_the_hand_does():
    g = PullGuide((Arrow(P0, OUT, 0.02),), P0, P0, jump=math.inf)
    p = g.point(P0 + 0.5 * OUT, P0 + 0.5 * OUT, 0.0)
    np.testing.assert_allclose(p, P0 + 0.5 * OUT, atol=1e-12)


def test_a_guide_needs_an_arrow():
    with pytest.raises(ValueError, match="arrow"):
        PullGuide((), P0, P0)


def test_a_tracking_glitch_is_held_off_and_a_hand_that_stays_is_a_new_clutch():
    g = PullGuide((Arrow(P0, OUT, 0.02),), P0, P0)
    np.testing.assert_allclose(g.point(P0 + 0.01 * OUT, P0, 0.0), P0 + 0.01 * OUT)
    # 12 cm forward in one frame (3.6 m/s): held, for as long as it lasts (0.3 s here)
    for t in (0.033, 0.1, 0.15, 0.2, 0.25, 0.3):
        np.testing.assert_allclose(g.point(P0 + 0.13 * OUT, P0, t), P0 + 0.01 * OUT)
    assert g.glitches == 1
    # back where it was: followed again
    np.testing.assert_allclose(g.point(P0 + 0.012 * OUT, P0, 0.35), P0 + 0.012 * OUT)
    # a hand that stays at its new place is re-clutched there, without a jump
    for t in np.arange(0.4, 1.46, 0.05):
        np.testing.assert_allclose(g.point(P0 + 0.2 * OUT, P0, t), P0 + 0.012 * OUT)
    np.testing.assert_allclose(g.point(P0 + 0.2 * OUT, P0, 1.5), P0 + 0.012 * OUT)
    np.testing.assert_allclose(g.point(P0 + 0.205 * OUT, P0, 1.55), P0 + 0.017 * OUT)
    assert g.glitches == 1


def test_a_hand_back_after_a_loss_is_taken_where_it_is():
    g = PullGuide((Arrow(P0, OUT, 0.02),), P0, P0)
    g.point(P0 + 0.01 * OUT, P0, 0.0)
    # lost for a second (no calls) while the operator went on pulling 4 cm
    np.testing.assert_allclose(g.point(P0 + 0.05 * OUT, P0, 1.0), P0 + 0.05 * OUT)
    assert g.glitches == 0
