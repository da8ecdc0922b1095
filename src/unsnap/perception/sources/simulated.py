"""A simulated RGB-D camera: renders any MuJoCo model/data from one of its named cameras
(colour, depth in metres along the optical axis, intrinsics from the camera's fovy).

Rendering is headless through EGL on Linux (see `mj_offscreen`), whatever ``MUJOCO_GL``
was when `mujoco` was imported; ``MUJOCO_GL=osmesa`` fails on our machines. A 640x480
colour + depth frame of a small scene costs tens of milliseconds on the CPU: render at the
camera's rate, never inside the 1 kHz control loop.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numpy.typing import NDArray

from unsnap.errors import ConfigError, HardwareError, check_range
from unsnap.perception.camera import CameraSource
from unsnap.perception.frame import CameraFrame
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.sources.mj_offscreen import OffscreenRenderer

# MuJoCo cameras look along their -z with y up; OpenCV cameras look along +z with y down.
_R_MJCAM_CVCAM = np.diag([1.0, -1.0, -1.0])


def camera_id(model: mujoco.MjModel, camera: str | int) -> int:
    """Index of a camera given by name or index; `ConfigError` listing the cameras if unknown."""
    if isinstance(camera, str):
        cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    else:
        cid = int(camera)
    if not 0 <= cid < model.ncam:
        names = [
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or str(i)
            for i in range(model.ncam)
        ]
        raise ConfigError(
            f"no camera {camera!r}; the model has {names or 'no cameras'}", field="camera"
        )
    return cid


def intrinsics_from_model(
    model: mujoco.MjModel, cid: int, width: int, height: int
) -> CameraIntrinsics:
    """Pinhole intrinsics of MuJoCo camera `cid` rendered at width x height [px]."""
    if float(np.max(model.cam_sensorsize[cid])) > 0:
        raise ConfigError(
            "cameras defined by sensorsize/focal are not supported; give the camera a fovy",
            field="camera",
        )
    if int(model.cam_projection[cid]) != 0:
        raise ConfigError("orthographic cameras are not supported", field="camera")
    return CameraIntrinsics.from_fovy(
        width=width, height=height, fovy_rad=math.radians(float(model.cam_fovy[cid]))
    )


def T_world_cam_of(data: mujoco.MjData, cid: int) -> NDArray[np.float64]:
    """(4, 4) pose of camera `cid` in MuJoCo's world frame, OpenCV camera axes (x right,
    y down, z forward), from the data's last forward kinematics."""
    T = np.eye(4)
    T[:3, :3] = data.cam_xmat[cid].reshape(3, 3) @ _R_MJCAM_CVCAM
    T[:3, 3] = data.cam_xpos[cid]
    return T


class SimulatedCamera(CameraSource):
    """Render `data` (as the caller last stepped it) from a named MuJoCo camera.

    Args:
        model, data: the simulation; the camera never steps it.
        camera: camera name or index.
        width, height: image size [px] (the model's offscreen buffer is enlarged if needed).
        depth: also render depth.
        max_depth_m: depths at or beyond this [m] (and the far plane) read as 0, like a
            sensor's range limit; None keeps everything nearer than the far plane.
        depth_noise_std_m: Gaussian noise added to valid depths [m] (0 = exact).
        seed: of the noise generator.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        data: mujoco.MjData,
        camera: str | int,
        *,
        width: int = 640,
        height: int = 480,
        depth: bool = True,
        max_depth_m: float | None = 6.0,
        depth_noise_std_m: float = 0.0,
        seed: int = 0,
    ) -> None:
        super().__init__()
        self.model = model
        self.data = data
        self.camera_id = camera_id(model, camera)
        self.has_depth = depth
        self.max_depth_m = (
            None
            if max_depth_m is None
            else check_range(
                max_depth_m, field="max_depth_m", low=0.0, low_inclusive=False, unit="m"
            )
        )
        self.depth_noise_std_m = check_range(
            depth_noise_std_m, field="depth_noise_std_m", low=0.0, unit="m"
        )
        self._rng = np.random.default_rng(seed)
        self._intrinsics = intrinsics_from_model(model, self.camera_id, int(width), int(height))
        self._renderer: OffscreenRenderer | None = None

    @property
    def intrinsics(self) -> CameraIntrinsics:
        return self._intrinsics

    @property
    def T_world_cam(self) -> NDArray[np.float64]:
        """Ground-truth camera pose (OpenCV axes) at the data's current state."""
        return T_world_cam_of(self.data, self.camera_id)

    def _start(self) -> None:
        self._renderer = OffscreenRenderer(
            self.model, self._intrinsics.width, self._intrinsics.height
        )

    def _stop(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
        self._renderer = None

    def _read(self) -> CameraFrame | None:
        r = self._renderer
        if r is None:
            raise HardwareError("simulated camera not started")
        color, depth = r.render(self.data, self.camera_id, depth=self.has_depth)
        if depth is not None:
            far = r.near_far_m[1]
            limit = far * 0.999 if self.max_depth_m is None else min(far * 0.999, self.max_depth_m)
            invalid = ~np.isfinite(depth) | (depth >= limit) | (depth <= 0)
            if self.depth_noise_std_m > 0:
                depth += self._rng.normal(0.0, self.depth_noise_std_m, depth.shape).astype(
                    np.float32
                )
            depth[invalid] = 0.0
        return CameraFrame(
            timestamp_s=float(self.data.time),
            color=color,
            depth_m=depth,
            intrinsics=self._intrinsics,
        )
