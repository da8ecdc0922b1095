"""The operator's hand and camera image, and the HUD's phase, gauges and warnings."""

from __future__ import annotations

import numpy as np
import pytest

from unsnap.geometry.se3 import make_transform, quat_from_axis_angle, quat_to_matrix
from unsnap.viz import ArmStatus, CameraView, HandView, Viewer, ViewerFrame, style
from unsnap.viz.hud import gauge
from unsnap.viz.memory import MemoryGui, MemoryScene
from unsnap.viz.operator import HAND_BONES, draw_landmarks


def _viewer(**kw: object) -> tuple[Viewer, MemoryScene, MemoryGui]:
    v = Viewer(None, headless=True, arms=("left", "right"), **kw)  # type: ignore[arg-type]
    assert isinstance(v.scene, MemoryScene) and isinstance(v.gui, MemoryGui)
    return v, v.scene, v.gui


def test_hand_frame_shown_when_tracked_and_hidden_when_lost() -> None:
    v, s, _ = _viewer()
    assert not s["/operator/hand"].visible
    T = make_transform(quat_to_matrix(quat_from_axis_angle([0, 0, 1], 0.4)), [0.1, -0.5, 0.6])
    lm = np.random.default_rng(0).normal([0.1, -0.5, 0.6], 0.03, (21, 3))
    v.update(ViewerFrame(hand=HandView(T_world_hand=T, landmarks_world=lm, target=T)))
    T_got, _ = s.world_pose("/operator/hand")
    np.testing.assert_allclose(T_got, T, atol=1e-12)
    assert s["/operator/hand"].visible and s["/operator/target"].visible
    np.testing.assert_allclose(s["/operator/landmarks"].props["points"], lm)
    bones = s["/operator/bones"].props["points"]
    assert bones.shape == (len(HAND_BONES), 2, 3)
    np.testing.assert_allclose(bones[0], lm[[0, 1]])
    v.update(ViewerFrame(hand=HandView()))  # lost
    assert not s["/operator/hand"].visible and not s["/operator/landmarks"].visible
    v.update(ViewerFrame(hand=None))
    assert not s["/operator/target"].visible


def test_landmarks_are_drawn_on_a_shrunk_copy() -> None:
    img = np.zeros((480, 640, 3), np.uint8)
    uv = np.column_stack([np.linspace(100, 500, 21), np.linspace(100, 400, 21)])
    out = draw_landmarks(img, uv, max_width=320)
    assert out.shape == (240, 320, 3) and not img.any()  # input untouched
    x, y = np.round(uv[10] * 0.5).astype(int)
    assert tuple(out[y, x]) == style.LANDMARK
    assert draw_landmarks(img, None, max_width=800).shape == img.shape


def test_camera_image_sent_at_its_own_rate_and_only_when_new() -> None:
    v, _, gui = _viewer(camera_rate_hz=10.0)
    assert gui["camera"].props["visible"] is False
    cam = CameraView(np.full((48, 64, 3), 40, np.uint8), landmarks_uv=None)
    v.update(ViewerFrame(camera=cam), now=0.0)
    assert gui["camera"].props["visible"] is True and v.operator.images_sent == 1
    v.update(ViewerFrame(camera=cam), now=0.5)  # same image object: not re-sent
    assert v.operator.images_sent == 1
    cam2 = CameraView(np.full((48, 64, 3), 90, np.uint8))
    v.update(ViewerFrame(camera=cam2), now=0.55)  # new and due (0.1 s period)
    cam3 = CameraView(np.full((48, 64, 3), 150, np.uint8))
    v.update(ViewerFrame(camera=cam3), now=0.6)  # new but due only at 0.65
    assert v.operator.images_sent == 2
    assert gui["camera"].props["image"][0, 0, 0] == 90
    v.update(ViewerFrame(camera=cam3), now=0.66)
    assert v.operator.images_sent == 3
    assert gui["camera"].props["image"][0, 0, 0] == 150


@pytest.mark.parametrize(
    ("value", "pct", "color"),
    [(0.0, 0, style.GAUGE_OK), (50.0, 50, style.GAUGE_OK), (70.0, 70, style.GAUGE_WARN),
     (90.0, 90, style.GAUGE_OVER), (300.0, 100, style.GAUGE_OVER)],
)  # fmt: skip
def test_gauge(value: float, pct: float, color: str) -> None:
    assert gauge(value, 100.0) == (pct, color)


def test_hud_shows_phase_forces_and_warnings() -> None:
    v, _, gui = _viewer()
    left = ArmStatus("left", wrench=np.array([30.0, 40.0, 0, 0, 0, 1.2]), force_limit=100.0,
                     torque_limit=10.0, mode="HYBRID", gripper_width=0.021)  # fmt: skip
    v.update(ViewerFrame(t=3.25, phase="pull", arms=(left,), active_arm="left",
                         warnings=("hand lost",)))  # fmt: skip
    assert "pull" in gui["hud/phase"].props["content"]
    assert "t = 3.25 s" in gui["hud/phase"].props["content"]
    assert "active arm **left**" in gui["hud/phase"].props["content"]
    text = gui["hud/left/text"].props["content"]
    assert "HYBRID" in text and "|F| 50.0 / 100 N" in text and "21 mm" in text
    assert gui["hud/left/force"].props == {"value": 50.0, "color": style.GAUGE_OK}
    assert gui["hud/left/torque"].props["value"] == 12.0
    assert "hand lost" in gui["hud/warnings"].props["content"]
    v.update(ViewerFrame(phase="done"))
    assert gui["hud/warnings"].props["content"] == "no warnings"
    assert "done" in gui["hud/phase"].props["content"]
