"""A minimal MuJoCo offscreen renderer that returns colour and metric depth from one render
pass, and that works headless whatever `MUJOCO_GL` said when `mujoco` was imported.

`mujoco.Renderer` binds its OpenGL backend when `mujoco` is first imported (glfw by
default, which needs a display) and renders twice for colour + depth. On Linux we create an
EGL context directly (Mesa's EGL renders on the CPU headless); elsewhere mujoco's own
configured context is used.
"""

from __future__ import annotations

import platform
from typing import Any

import mujoco
import numpy as np
from numpy.typing import NDArray

from unsnap.errors import HardwareError


def _make_gl_context(width: int, height: int) -> Any:
    if platform.system() == "Linux":
        try:
            from mujoco.egl import GLContext
        except Exception as e:  # ImportError, or PyOpenGL already bound to another platform
            raise HardwareError(
                f"cannot create an EGL context for offscreen rendering ({e}); "
                "export MUJOCO_GL=egl and PYOPENGL_PLATFORM=egl before Python starts"
            ) from None
        return GLContext(width, height)
    from mujoco.gl_context import GLContext as Configured

    return Configured(width, height)


class OffscreenRenderer:
    """Render (h, w, 3) uint8 RGB and (h, w) float32 depth along the optical axis [m].

    Rendering is without anti-aliasing so that each pixel's colour and depth are sampled at
    its centre. Depth is the distance along the camera's viewing axis: the reversed-Z depth buffer
    value b in [0, 1] (1 at the near plane, 0 at the far plane) maps to
    z = n f / (b (f - n) + n) with n, f the near and far planes [m]. Pixels showing nothing
    read the far-plane distance.
    """

    def __init__(
        self, model: mujoco.MjModel, width: int, height: int, *, max_geom: int = 10000
    ) -> None:
        vis = model.vis.global_
        vis.offwidth = max(int(vis.offwidth), width)
        vis.offheight = max(int(vis.offheight), height)
        self.model = model
        self.width, self.height = width, height
        # No multisampling: with MSAA the depth read back is one sample's (Mesa: sample 0,
        # 3/8 px off the pixel centre), not the centre's. The model keeps its own setting.
        samples = int(model.vis.quality.offsamples)
        model.vis.quality.offsamples = 0
        try:
            self._gl = _make_gl_context(width, height)
            self._gl.make_current()
            self._ctx = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
        except HardwareError:
            raise
        except Exception as e:
            raise HardwareError(f"MuJoCo offscreen rendering is unavailable: {e}") from None
        finally:
            model.vis.quality.offsamples = samples
        mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._ctx)
        self._ctx.readDepthMap = mujoco.mjtDepthMap.mjDEPTH_ZEROFAR
        self._scene = mujoco.MjvScene(model, maxgeom=max_geom)
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)
        self._zbuf = np.empty((height, width), dtype=np.float32)

    @property
    def near_far_m(self) -> tuple[float, float]:
        extent = float(self.model.stat.extent)
        return float(self.model.vis.map.znear) * extent, float(self.model.vis.map.zfar) * extent

    def render(
        self, data: mujoco.MjData, camera_id: int, *, depth: bool = True
    ) -> tuple[NDArray[np.uint8], NDArray[np.float32] | None]:
        """Colour and (optionally) depth of `data` seen from camera `camera_id`, both copies."""
        if self._gl is None:
            raise HardwareError("renderer is closed")
        self._gl.make_current()
        self._camera.fixedcamid = camera_id
        mujoco.mjv_updateScene(
            self.model,
            data,
            self._option,
            None,
            self._camera,
            mujoco.mjtCatBit.mjCAT_ALL,
            self._scene,
        )
        mujoco.mjr_render(self._rect, self._scene, self._ctx)
        mujoco.mjr_readPixels(self._rgb, self._zbuf if depth else None, self._rect, self._ctx)
        rgb = np.flipud(self._rgb).copy()  # OpenGL rows start at the bottom
        if not depth:
            return rgb, None
        n, f = self.near_far_m
        b = np.flipud(self._zbuf).astype(np.float64)
        z = (n * f) / (b * (f - n) + n)
        return rgb, z.astype(np.float32)

    def close(self) -> None:
        """Free the GL resources. Safe to call twice."""
        if self._gl is not None:
            self._gl.make_current()
            self._ctx.free()
            self._gl.free()
            self._gl = None
