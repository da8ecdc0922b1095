"""The paper's fiducial measurement of the housing's pose, in simulation: an ArUco marker
on the housing's top face, seen by a fixed camera, its pose estimated with OpenCV.

Method (documented choice): the session's cell stays as it is. A second, render-only
model is compiled from the same cell configuration (`robots.sim.cell.build_spec`) with two
additions: the marker, a 1 mm thick box textured with the ArUco image (white quiet zone
around it) fixed to the housing body, without collision or mass, and a camera
``fiducial_cam`` behind the unit (the side away from the arms) looking down at it. To take
a frame, the session's joint positions are copied into the render model's data and only
its kinematics is evaluated (the render model is never stepped); the frame is rendered
with `SimulatedCamera` (MuJoCo offscreen, EGL) without shadows, the marker is detected with
`cv2.aruco` (sub-pixel corners) and its pose is solved with `cv2.solvePnP` (SQPnP, then
Levenberg-Marquardt refinement) from the exact pinhole intrinsics of the render. The
camera's pose is known exactly (a perfect extrinsic calibration), so the only error is that
of imaging and pose estimation: pixel discretisation, texture filtering, corner detection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np
from numpy.typing import NDArray

from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import make_transform, matrix_to_quat
from unsnap.perception.intrinsics import CameraIntrinsics
from unsnap.perception.sources.simulated import SimulatedCamera
from unsnap.robots.sim.cell import build_spec
from unsnap.robots.sim.sim import SimCell

F64 = NDArray[np.float64]

MARKER_GEOM = "fiducial_marker"
CAMERA = "fiducial_cam"
_MARKER_THICKNESS = 0.001  # [m]


@dataclass(frozen=True)
class FiducialConfig:
    """Marker and camera of the fiducial measurement.

    body: the body the marker is fixed to (its top face). dictionary / marker_id: the
    ArUco code (a `cv2.aruco.DICT_*` name). marker_length [m]: side of the black square.
    marker_xy [m]: the marker's centre on the top face, in the body frame. The camera looks
    at the marker's centre from camera_distance [m], camera_elevation [rad] above the top
    face, from the horizontal direction camera_azimuth [rad] (about z from the body's +x;
    pi/2 = from +y, behind the unit). fovy [rad], width x height [px]: the camera.
    period [s]: time between frames. max_reprojection_px: a pose whose corners reproject
    worse than this (rms) is rejected as a bad detection.
    """

    body: str = "housing"
    dictionary: str = "DICT_4X4_50"
    marker_id: int = 0
    marker_length: float = 0.12
    marker_xy: tuple[float, float] = (0.15, 0.05)
    camera_distance: float = 0.9
    camera_elevation: float = math.radians(50.0)
    camera_azimuth: float = math.radians(90.0)
    fovy: float = math.radians(40.0)
    width: int = 1280
    height: int = 960
    period: float = 0.2
    max_reprojection_px: float = 1.5

    def __post_init__(self) -> None:
        check_range(
            self.marker_length, field="fiducial.marker_length", low=0.01, high=1.0, unit="m"
        )
        check_range(
            self.camera_distance, field="fiducial.camera_distance", low=0.1, high=10.0, unit="m"
        )
        check_range(
            self.camera_elevation,
            field="fiducial.camera_elevation",
            low=math.radians(10.0),
            high=math.radians(90.0),
            unit="rad",
        )
        check_range(
            self.fovy,
            field="fiducial.fovy",
            low=math.radians(5.0),
            high=math.radians(120.0),
            unit="rad",
        )
        check_range(self.period, field="fiducial.period", low=0.005, high=10.0, unit="s")
        check_range(
            self.max_reprojection_px,
            field="fiducial.max_reprojection_px",
            low=0.0,
            low_inclusive=False,
            unit="px",
        )
        for name in ("width", "height"):
            check_range(getattr(self, name), field=f"fiducial.{name}", low=64, high=4096, unit="px")
        aruco_dictionary(self.dictionary)  # raises for an unknown name
        if not 0 <= self.marker_id < aruco_dictionary(self.dictionary).bytesList.shape[0]:
            raise ConfigError(
                f"marker id {self.marker_id} is not in {self.dictionary}",
                field="fiducial.marker_id",
            )


def aruco_dictionary(name: str) -> cv2.aruco.Dictionary:
    """The predefined ArUco dictionary `name` (e.g. 'DICT_4X4_50')."""
    code = getattr(cv2.aruco, name, None) if name.startswith("DICT_") else None
    if not isinstance(code, int):
        raise ConfigError(
            f"unknown ArUco dictionary {name!r}; use a cv2.aruco.DICT_* name such as DICT_4X4_50",
            field="fiducial.dictionary",
        )
    return cv2.aruco.getPredefinedDictionary(code)


def marker_texture(
    dictionary: str, marker_id: int, *, px_per_cell: int = 32, margin_cells: int = 1
) -> tuple[NDArray[np.uint8], float]:
    """(h, w, 3) RGB image of the marker with a white quiet zone of `margin_cells` cells,
    and the ratio of the image's side to the black square's side."""
    d = aruco_dictionary(dictionary)
    cells = int(d.markerSize) + 2  # code bits + the black border
    img = cv2.aruco.generateImageMarker(d, marker_id, cells * px_per_cell, borderBits=1)
    m = margin_cells * px_per_cell
    img = np.pad(np.asarray(img, dtype=np.uint8), m, constant_values=255)
    return np.repeat(img[..., None], 3, axis=2), (cells + 2 * margin_cells) / cells


def marker_corners(marker_length: float) -> F64:
    """(4, 3) the marker's corners in its own frame [m], in the order ArUco detects them
    (top-left, top-right, bottom-right, bottom-left of the code; z out of the marker)."""
    h = marker_length / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


@dataclass(frozen=True)
class MarkerPose:
    """T_cam_marker: (4, 4) the marker in the camera frame (OpenCV axes) [m];
    rms_px: reprojection error of its four corners [px]."""

    T_cam_marker: F64
    rms_px: float


def estimate_marker_pose(
    image: NDArray[np.uint8],
    intrinsics: CameraIntrinsics,
    *,
    detector: cv2.aruco.ArucoDetector,
    marker_id: int,
    marker_length: float,
) -> MarkerPose | None:
    """The pose of marker `marker_id` in an (h, w, 3) RGB or (h, w) gray image, or None if
    it is not detected."""
    gray = cv2.cvtColor(image, cv2.COLOR_RGB2GRAY) if image.ndim == 3 else image
    corners, ids, _ = detector.detectMarkers(gray)
    if ids is None:
        return None
    hits = [i for i, v in enumerate(ids.reshape(-1)) if int(v) == marker_id]
    if len(hits) != 1:
        return None
    img = np.ascontiguousarray(corners[hits[0]].reshape(4, 2), dtype=np.float64)
    obj = marker_corners(marker_length)
    K, dist = intrinsics.K, intrinsics.opencv_distortion
    # IPPE_SQUARE returned the mirrored solution (115 px reprojection error) for a marker
    # centred on the image's vertical axis (OpenCV 4.11); SQPnP has no such blind spot.
    ok, rvec, tvec = cv2.solvePnP(obj, img, K, dist, flags=cv2.SOLVEPNP_SQPNP)
    if not ok:
        return None
    rvec, tvec = cv2.solvePnPRefineLM(obj, img, K, dist, rvec, tvec)
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    rms = float(np.sqrt(np.mean(np.sum((proj.reshape(4, 2) - img) ** 2, axis=1))))
    R, _ = cv2.Rodrigues(rvec)
    return MarkerPose(make_transform(R, tvec.reshape(3)), rms)


@dataclass(frozen=True)
class MarkerObservation:
    """One fiducial frame at session time t [s]: the marker's estimated world pose (None
    if not detected or rejected), its true world pose, and the fit's rms [px]."""

    t: float
    T_world_marker_est: F64 | None
    T_world_marker_true: F64
    rms_px: float = math.nan

    @property
    def detected(self) -> bool:
        return self.T_world_marker_est is not None


def _look_at_xyaxes(eye: F64, target: F64) -> list[float]:
    """MuJoCo camera axes (image right, image up) for a camera at eye looking at target."""
    z = eye - target
    z /= np.linalg.norm(z)
    x = np.cross([0.0, 0.0, 1.0], z)
    if np.linalg.norm(x) < 1e-9:  # looking straight down
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return [*x.tolist(), *y.tolist()]


def top_face_height(
    model: mujoco.MjModel, body: str, xy: tuple[float, float], half: float
) -> float:
    """Highest point [m], in the body frame, of the body's geoms over the square of half
    side `half` [m] centred at xy (body frame)."""
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
    if bid < 0:
        raise ConfigError(f"the cell has no body {body!r}", field="fiducial.body")
    top = -math.inf
    for g in np.flatnonzero(model.geom_bodyid == bid):
        R = np.empty(9)
        mujoco.mju_quat2Mat(R, model.geom_quat[g])
        R = R.reshape(3, 3)
        c = model.geom_pos[g] + R @ model.geom_aabb[g, :3]
        h = np.abs(R) @ model.geom_aabb[g, 3:]
        if abs(c[0] - xy[0]) < h[0] + half and abs(c[1] - xy[1]) < h[1] + half:
            top = max(top, float(c[2] + h[2]))
    if not math.isfinite(top):
        raise ConfigError(
            f"no geometry of {body!r} under the marker at {xy} [m]", field="fiducial.marker_xy"
        )
    return top


def add_fiducial(spec: mujoco.MjSpec, model: mujoco.MjModel, config: FiducialConfig) -> None:
    """Add the marker (texture, material, geom on `config.body`) and the camera to `spec`.
    `model` is the compiled cell, for the body's geometry and pose at rest."""
    tex_img, ratio = marker_texture(config.dictionary, config.marker_id)
    tex = spec.add_texture(
        name="fiducial_aruco",
        type=mujoco.mjtTexture.mjTEXTURE_2D,
        width=tex_img.shape[1],
        height=tex_img.shape[0],
        nchannel=3,
    )
    tex.data = tex_img.tobytes()
    mat = spec.add_material(name="fiducial_aruco", specular=0.0, shininess=0.0, reflectance=0.0)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "fiducial_aruco"
    half = 0.5 * config.marker_length * ratio
    z = top_face_height(model, config.body, config.marker_xy, half) + 0.5 * _MARKER_THICKNESS + 1e-4
    body = spec.body(config.body)
    if body is None:
        raise ConfigError(f"the cell has no body {config.body!r}", field="fiducial.body")
    body.add_geom(
        name=MARKER_GEOM,
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[half, half, 0.5 * _MARKER_THICKNESS],
        pos=[config.marker_xy[0], config.marker_xy[1], z],
        material="fiducial_aruco",
        contype=0,
        conaffinity=0,
        mass=1e-6,
    )
    # The camera's place from the body's pose at rest (it is fixed in the world).
    data = mujoco.MjData(model)
    key = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "home")
    if key >= 0:
        mujoco.mj_resetDataKeyframe(model, data, key)
    mujoco.mj_kinematics(model, data)
    b = data.body(config.body)
    R_wb = b.xmat.reshape(3, 3)
    target = b.xpos + R_wb @ np.array([*config.marker_xy, z])
    el, az = config.camera_elevation, config.camera_azimuth
    direction = R_wb @ np.array(
        [math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)]
    )
    eye = target + config.camera_distance * direction
    spec.worldbody.add_camera(
        name=CAMERA,
        pos=eye.tolist(),
        xyaxes=_look_at_xyaxes(eye, target),
        fovy=math.degrees(config.fovy),
    )
    for light in spec.lights:
        # Shadow maps cost ~8x the render time on the CPU and change no geometry.
        light.castshadow = False


class FiducialRig:
    """Renders the cell from the fiducial camera and estimates the marker's pose.

    Use as a context manager (it holds an offscreen GL context), or call `close()`.
    """

    def __init__(self, cell: SimCell, config: FiducialConfig | None = None) -> None:
        self.config = cfg = config or FiducialConfig()
        self.cell = cell
        spec = build_spec(cell.config)
        add_fiducial(spec, cell.model, cfg)
        self.model = spec.compile()
        if self.model.nq != cell.model.nq:
            raise ConfigError(
                f"the render model has {self.model.nq} joint positions, the cell {cell.model.nq}: "
                "the cell's model is not the one its configuration builds",
                field="fiducial",
            )
        self.data = mujoco.MjData(self.model)
        self._geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, MARKER_GEOM)
        self.camera = SimulatedCamera(
            self.model, self.data, CAMERA, width=cfg.width, height=cfg.height, depth=False
        )
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        self._detector = cv2.aruco.ArucoDetector(aruco_dictionary(cfg.dictionary), params)
        self.camera.start()

    def sync(self) -> None:
        """Take the cell's current joint positions (kinematics only)."""
        self.data.qpos[:] = self.cell.data.qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)

    def T_world_marker_true(self) -> F64:
        """Ground truth: the marker's pose in the world at the last `sync()`."""
        return (
            make_transform(
                self.data.geom_xmat[self._geom].reshape(3, 3), self.data.geom_xpos[self._geom]
            )
            @ _T_geom_marker()
        )

    def render(self) -> NDArray[np.uint8]:
        """(h, w, 3) RGB frame of the fiducial camera at the last `sync()`."""
        frame = self.camera.read()
        if frame is None:
            raise ConfigError("the fiducial camera returned no frame", field="fiducial")
        return frame.color

    def observe(self, t: float) -> MarkerObservation:
        """Sync, render, detect and estimate; `t` is the session time to stamp it with [s]."""
        self.sync()
        truth = self.T_world_marker_true()
        pose = estimate_marker_pose(
            self.render(),
            self.camera.intrinsics,
            detector=self._detector,
            marker_id=self.config.marker_id,
            marker_length=self.config.marker_length,
        )
        if pose is None:
            return MarkerObservation(t, None, truth)
        if pose.rms_px > self.config.max_reprojection_px:
            return MarkerObservation(t, None, truth, pose.rms_px)
        return MarkerObservation(t, self.camera.T_world_cam @ pose.T_cam_marker, truth, pose.rms_px)

    def close(self) -> None:
        self.camera.stop()

    def __enter__(self) -> FiducialRig:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _T_geom_marker() -> F64:
    """The marker frame in the marker geom's frame: on its top face. MuJoCo maps the 2D
    texture onto the box's +z face with the image's rows along -y and columns along +x,
    which is ArUco's own marker frame (tests/experiments/test_fiducial.py checks it)."""
    T = np.eye(4)
    T[2, 3] = 0.5 * _MARKER_THICKNESS
    return T


def observation_arrays(obs: list[MarkerObservation]) -> dict[str, F64]:
    """Stack observations: t (k,), detected (k,), est/true positions (k, 3), quaternions
    (k, 4) wxyz (nan rows where not detected), rms_px (k,)."""
    k = len(obs)
    out = {
        "t": np.array([o.t for o in obs], dtype=float),
        "detected": np.array([o.detected for o in obs], dtype=bool),
        "p_est": np.full((k, 3), np.nan),
        "q_est": np.full((k, 4), np.nan),
        "p_true": np.zeros((k, 3)),
        "q_true": np.zeros((k, 4)),
        "rms_px": np.array([o.rms_px for o in obs], dtype=float),
    }
    for i, o in enumerate(obs):
        out["p_true"][i] = o.T_world_marker_true[:3, 3]
        out["q_true"][i] = matrix_to_quat(o.T_world_marker_true[:3, :3])
        if o.T_world_marker_est is not None:
            out["p_est"][i] = o.T_world_marker_est[:3, 3]
            out["q_est"][i] = matrix_to_quat(o.T_world_marker_est[:3, :3])
    return out
