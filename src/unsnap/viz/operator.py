"""The operator: hand pose frame, 3D hand keypoints and teleop target in the scene; the camera
image with the detected landmarks drawn, in the GUI panel.

Scene tree: `/operator/hand` (axes, hidden when the hand is lost), `/operator/target`,
`/operator/landmarks` (points) and `/operator/bones` (segments). GUI: widget "camera".
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from unsnap.geometry.se3 import matrix_to_quat
from unsnap.perception.hand_landmarks import HAND_CONNECTIONS
from unsnap.viz import style
from unsnap.viz.backend import GuiBackend, SceneBackend
from unsnap.viz.bodies import PoseCache
from unsnap.viz.frame import CameraView, HandView

ROOT = "/operator"
HAND = f"{ROOT}/hand"
TARGET = f"{ROOT}/target"
LANDMARKS = f"{ROOT}/landmarks"
BONES = f"{ROOT}/bones"
CAMERA_KEY = "camera"

HAND_BONES = HAND_CONNECTIONS  # MediaPipe's 21-keypoint topology


def draw_landmarks(
    image: NDArray[np.uint8], uv: np.ndarray | None, *, max_width: int = 480
) -> NDArray[np.uint8]:
    """A copy of `image` (h, w, 3) RGB, shrunk to at most `max_width` px wide, with the
    landmarks `uv` (21, 2) [px, full-size image] drawn as bones and dots."""
    import cv2

    src = np.ascontiguousarray(image, dtype=np.uint8)
    h, w = src.shape[:2]
    s = min(1.0, max_width / float(w))
    if s < 1.0:
        size = (round(w * s), round(h * s))
        img = np.asarray(cv2.resize(src, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
    else:
        img = src.copy()
    if uv is None:
        return img
    pts = np.asarray(uv, float) * s
    ok = np.all(np.isfinite(pts), axis=1)
    ipts = np.where(ok[:, None], pts, 0).round().astype(int)
    for a, b in HAND_BONES:
        if a < len(pts) and b < len(pts) and ok[a] and ok[b]:
            cv2.line(img, tuple(ipts[a]), tuple(ipts[b]), style.BONE, 2, cv2.LINE_AA)
    for i in np.flatnonzero(ok):
        cv2.circle(img, tuple(ipts[i]), 3, style.LANDMARK, -1, cv2.LINE_AA)
    return img


class OperatorLayer:
    """Hand, keypoints and target in the scene; the camera image at `camera_rate_hz`."""

    def __init__(
        self,
        scene: SceneBackend,
        gui: GuiBackend,
        *,
        camera_rate_hz: float = 10.0,
        image_max_width: int = 480,
    ) -> None:
        self.scene, self.gui = scene, gui
        self.camera_period = 1.0 / camera_rate_hz if camera_rate_hz > 0 else float("inf")
        self.image_max_width = int(image_max_width)
        scene.add_frame(ROOT)
        scene.add_frame(HAND, axes=True, axes_length=style.HAND_AXES)
        scene.add_frame(TARGET, axes=True, axes_length=style.TARGET_AXES)
        scene.add_points(
            LANDMARKS, np.zeros((21, 3)), style.LANDMARK, point_size=style.LANDMARK_SIZE
        )
        scene.add_segments(BONES, np.zeros((len(HAND_BONES), 2, 3)), style.BONE)
        self._visible = {HAND: True, TARGET: True, LANDMARKS: True, BONES: True}
        for n in self._visible:
            self._show(n, False)
        self._poses = PoseCache(scene)
        self._landmarks: np.ndarray | None = None
        gui.add_image(CAMERA_KEY, np.zeros((48, 64, 3), np.uint8), label="camera")
        gui.set(CAMERA_KEY, visible=False)
        self._camera: CameraView | None = None
        self._camera_sent_at = -float("inf")
        self.images_sent = 0

    def _show(self, name: str, visible: bool) -> None:
        if self._visible[name] != visible:
            self.scene.set_visible(name, visible)
            self._visible[name] = visible

    def _pose(self, name: str, T: np.ndarray | None) -> None:
        self._show(name, T is not None)
        if T is not None:
            T = np.asarray(T, float)
            self._poses.send(name, T[:3, 3], matrix_to_quat(T[:3, :3]))

    def update(self, hand: HandView | None, camera: CameraView | None, now: float) -> None:
        """Draw the hand (None hides it) and, if due at `now` [s], the newest camera image."""
        h = hand or HandView()
        self._pose(HAND, h.T_world_hand)
        self._pose(TARGET, h.target)
        lm = h.landmarks_world
        self._show(LANDMARKS, lm is not None)
        self._show(BONES, lm is not None)
        if lm is not None and lm is not self._landmarks:
            lm = np.asarray(lm, float)
            self.scene.set_props(LANDMARKS, points=lm)
            bones = np.array([[lm[a], lm[b]] for a, b in HAND_BONES if max(a, b) < len(lm)])
            self.scene.set_props(BONES, points=bones)
            self._landmarks = h.landmarks_world
        due = now - self._camera_sent_at >= self.camera_period
        if camera is not None and camera is not self._camera and due:
            img = draw_landmarks(camera.image, camera.landmarks_uv, max_width=self.image_max_width)
            if self._camera is None:
                self.gui.set(CAMERA_KEY, visible=True)
            self.gui.set(CAMERA_KEY, image=img)
            self._camera = camera
            self._camera_sent_at = now
            self.images_sent += 1
