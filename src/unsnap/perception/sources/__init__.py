"""Camera sources and `open_camera`, which builds one from a short text spec (for the CLI).

Specs:
    ``realsense`` or ``realsense:SERIAL``  Intel RealSense (extra ``realsense``)
    ``orbbec``                             Orbbec Femto/Astra (extra ``orbbec``)
    ``webcam``, ``webcam:1``, ``webcam:VIDEO_FILE``   OpenCV capture, colour only
    ``recorded:DIR``                       a recording folder (see `recorded`)
    ``sim:MODEL.xml:CAMERA``               a static MuJoCo scene rendered from CAMERA

Each module is imported only when its spec is used, so optional SDKs stay optional.
"""

from __future__ import annotations

from unsnap.errors import ConfigError
from unsnap.perception.camera import CameraSource

SPEC_HELP = (
    "realsense[:SERIAL] | orbbec | webcam[:INDEX|:VIDEO] | recorded:DIR | sim:MODEL.xml:CAMERA"
)


def open_camera(
    spec: str, *, width: int = 640, height: int = 480, fps: int = 30, loop: bool = False
) -> CameraSource:
    """A (not yet started) camera source for `spec` (see the module docstring)."""
    kind, _, rest = spec.partition(":")
    kind = kind.strip().lower()
    if kind == "realsense":
        from unsnap.perception.sources.realsense import RealSenseCamera

        return RealSenseCamera(rest or None, width=width, height=height, fps=fps)
    if kind == "orbbec":
        from unsnap.perception.sources.orbbec import OrbbecCamera

        return OrbbecCamera(width=width, height=height, fps=fps)
    if kind == "webcam":
        from unsnap.perception.sources.webcam import WebcamCamera

        device: int | str = int(rest) if rest.isdigit() else (rest or 0)
        return WebcamCamera(device, width=width, height=height, fps=fps)
    if kind == "recorded":
        from unsnap.perception.sources.recorded import RecordedCamera

        if not rest:
            raise ConfigError("recorded:DIR needs a folder", field="source")
        return RecordedCamera(rest, loop=loop)
    if kind == "sim":
        import mujoco

        from unsnap.perception.sources.simulated import SimulatedCamera

        path, sep, camera = rest.rpartition(":")
        if not sep or not path or not camera:
            raise ConfigError(f"expected sim:MODEL.xml:CAMERA, got {spec!r}", field="source")
        try:
            model = mujoco.MjModel.from_xml_path(path)
        except ValueError as e:
            raise ConfigError(f"cannot load MuJoCo model: {e}", source=path) from None
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        return SimulatedCamera(model, data, camera, width=width, height=height)
    raise ConfigError(f"unknown camera {spec!r}; expected {SPEC_HELP}", field="source")
