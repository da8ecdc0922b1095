"""The simulated RGB-D camera on tiny MuJoCo scenes of our own, and the hand pipeline fed by it."""

import cv2
import mujoco
import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.geometry.se3 import transform_points
from unsnap.perception.hand_landmarks import WRIST
from unsnap.perception.hand_tracker import HandTracker
from unsnap.perception.sources.simulated import SimulatedCamera

SCENE = """
<mujoco>
  <visual><map znear="0.02" zfar="20"/></visual>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1"/>
    <geom name="floor" type="plane" size="3 3 0.1" rgba="0.6 0.6 0.6 1"/>
    <geom name="box" type="box" size="0.1 0.1 0.1" pos="0.3 0.2 0.1" rgba="0.2 0.4 0.8 1"/>
    <body name="ball" pos="0 0 0.5">
      <freejoint/>
      <geom type="cylinder" size="0.015 0.0005" rgba="1 0 0 1" contype="0" conaffinity="0"/>
    </body>
    <camera name="down" pos="0 0 1.5" xyaxes="1 0 0 0 1 0" fovy="50"/>
    <camera name="oblique" pos="-1.2 -0.8 1.0" xyaxes="0.55 -0.83 0 0.45 0.3 0.84" fovy="58"/>
  </worldbody>
</mujoco>
"""


@pytest.fixture
def scene():
    model = mujoco.MjModel.from_xml_string(SCENE)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_depth_deprojects_onto_the_known_geometry(scene):
    model, data = scene
    with SimulatedCamera(model, data, "oblique", width=320, height=240) as cam:
        frame = cam.read()
        T_world_cam = cam.T_world_cam
    assert frame.color.shape == (240, 240 // 3 * 4, 3) and frame.depth_m.dtype == np.float32
    K = frame.intrinsics
    vv, uu = np.nonzero(frame.depth_m > 0)
    pts_cam = K.deproject(np.c_[uu, vv].astype(float), frame.depth_m[vv, uu])
    pts_world = transform_points(T_world_cam, pts_cam)
    off_box = (np.abs(pts_world[:, 0] - 0.3) > 0.12) | (np.abs(pts_world[:, 1] - 0.2) > 0.12)
    on_floor = off_box & (
        np.linalg.norm(pts_world - [0.0, 0.0, 0.5], axis=1) > 0.02
    )  # not the ball
    # Every floor pixel lands on z = 0: intrinsics, camera pose and depth agree to 0.1 mm
    # (a half-pixel principal point error, or depth sampled off the pixel centre as with
    # multisampling, shows as several mm at this range).
    assert np.abs(pts_world[on_floor, 2]).max() < 1e-4
    top = (
        (np.abs(pts_world[:, 0] - 0.3) < 0.09)
        & (np.abs(pts_world[:, 1] - 0.2) < 0.09)
        & (pts_world[:, 2] > 0.1)
    )
    assert top.sum() > 50 and np.abs(pts_world[top, 2] - 0.2).max() < 1e-4


def test_projection_of_a_point_hits_its_pixel(scene):
    model, data = scene
    for xy in [(0.0, 0.0), (0.25, -0.2), (-0.3, 0.15)]:
        data.qpos[:3] = (*xy, 0.5)
        mujoco.mj_forward(model, data)
        with SimulatedCamera(model, data, "down", width=640, height=480, depth=False) as cam:
            frame = cam.read()
            uv = frame.intrinsics.project(
                transform_points(np.linalg.inv(cam.T_world_cam), data.qpos[:3])
            )
        c = frame.color.astype(int)
        red = (c[..., 0] - c[..., 1] > 80) & (c[..., 0] - c[..., 2] > 80)
        vv, uu = np.nonzero(red)
        # A disc parallel to the image plane images as a circle centred on its centre's projection.
        np.testing.assert_allclose([uu.mean(), vv.mean()], uv, atol=0.1)
        assert frame.depth_m is None


def test_timestamp_noise_and_range(scene):
    model, data = scene
    data.time = 1.25
    with SimulatedCamera(
        model, data, "down", width=160, height=120, depth_noise_std_m=0.003, seed=1
    ) as cam:
        noisy = cam.read()
    with SimulatedCamera(model, data, "down", width=160, height=120, max_depth_m=1.0) as cam:
        clipped = cam.read()
    assert noisy.timestamp_s == 1.25
    floor = noisy.depth_m[noisy.depth_m > 1.45]
    assert abs(float(floor.std()) - 0.003) < 0.0008
    assert (clipped.depth_m[clipped.depth_m > 0] < 1.0).all() and (clipped.depth_m == 0).any()


def test_unknown_camera_lists_the_cameras(scene):
    model, data = scene
    with pytest.raises(ConfigError, match="down"):
        SimulatedCamera(model, data, "front")


def test_reports_no_hand_in_a_scene_without_one(scene):
    model, data = scene
    with SimulatedCamera(model, data, "oblique") as cam, HandTracker() as tracker:
        results = [tracker.process(cam.read()) for _ in range(2)]
    assert all(r.status == "no_hand" and r.pose is None for r in results)


def _photo_scene(texture_png, distance):
    """A vertical board textured with a hand photo, `distance` in front of a camera."""
    xml = f"""
    <mujoco>
      <visual><map znear="0.02" zfar="20"/><headlight ambient="1 1 1" diffuse="0 0 0" specular="0 0 0"/></visual>
      <asset>
        <texture name="hand" type="2d" file="{texture_png}"/>
        <material name="hand" texture="hand" emission="0" specular="0" shininess="0"/>
      </asset>
      <worldbody>
        <geom name="board" type="box" size="0.096 0.0005 0.072" pos="0 {distance} 0" material="hand"
              euler="0 0 0"/>
        <camera name="cam" pos="0 0 0" xyaxes="1 0 0 0 0 1" fovy="30"/>
      </worldbody>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def test_pipeline_through_the_simulated_camera_on_a_photo_board(opencv_doc, tmp_path):
    png = tmp_path / "hand.png"  # MuJoCo reads PNG textures
    cv2.imwrite(str(png), cv2.imread(str(opencv_doc("handDst.jpg"))))
    model, data = _photo_scene(png, 0.30)
    with SimulatedCamera(model, data, "cam") as cam, HandTracker() as tracker:
        frames = [cam.read() for _ in range(3)]
        results = [tracker.process(f) for f in frames]
    assert [r.status for r in results][-1] == "ok", [r.status for r in results]
    pose = results[-1].pose
    # Every keypoint lies on the board: depth = 0.30 m minus its half thickness.
    z = pose.keypoints_cam[pose.valid, 2]
    assert pose.valid.sum() >= 18 and np.abs(z - 0.2995).max() < 0.002
    assert pose.handedness == "left"
    uv = results[-1].hands[0].landmarks.uv[WRIST]
    np.testing.assert_allclose(
        pose.T_cam_hand_raw[:3, 3], frames[-1].intrinsics.deproject(uv, 0.2995), atol=0.002
    )
