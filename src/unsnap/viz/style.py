"""Colours and sizes of the viewer, in one place (RGB 0-255, sizes in metres)."""

from __future__ import annotations

GHOST = (110, 160, 230)  # grasp candidates, best quality
GHOST_LOW = (150, 150, 165)  # grasp candidates, lowest quality
GHOST_OPACITY = 0.22
IN_REACH = (60, 220, 90)  # the candidate inside the hand's vicinity
IN_REACH_OPACITY = 0.65
CHOSEN = (255, 150, 30)  # the candidate the gripper aligns to / holds
CHOSEN_OPACITY = 0.9
CONTACT = (255, 240, 60)

HORIZONTAL = (40, 120, 255)  # one-arrow (horizontal) releases
DIAGONAL = (210, 60, 210)  # two-arrow (diagonal) releases
ARROW_SHAFT = 0.006
ARROW_HEAD = 0.014
ARROW_HEAD_LENGTH = 0.03

HOOK_ENGAGED = (230, 80, 40)
HOOK_RELEASED = (140, 140, 140)
TRANSLUCENT_OPACITY = 0.3  # parts drawn see-through (the cover) so hidden hooks show

HAND_AXES = 0.08
TARGET_AXES = 0.05
LANDMARK = (255, 220, 80)
BONE = (255, 255, 255)
LANDMARK_SIZE = 0.008

GAUGE_OK, GAUGE_WARN, GAUGE_OVER = "green", "yellow", "red"
GAUGE_WARN_FRACTION = 0.6
GAUGE_OVER_FRACTION = 0.85
