"""Resampling a 500 Hz recording to 20 Hz on its own timeline: states linear, rotations by
slerp, the gripper command, the phase and the grip held, a lost hand never blended."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from unsnap.errors import ConfigError
from unsnap.teleop.export.resample import how, output_times, resample
from unsnap.teleop.recorder import Episode, load_episode

from .episodes import make_smooth_episode, smooth_pose


@pytest.fixture
def ep(tmp_path):
    return load_episode(make_smooth_episode(tmp_path / "e", n=501, t0=1.25))


def test_output_times_are_regular_from_the_first_sample(ep):
    r = resample(ep, 20.0)
    t = r.series["t"]
    assert len(t) == 21 and t[0] == 1.25 and t[-1] == pytest.approx(2.25)
    np.testing.assert_allclose(np.diff(t), 0.05, atol=1e-12)
    assert r.meta["period_s"] == 0.05 and r.meta["recorded_period_s"] == 0.002
    assert all(len(v) == 21 for v in r.series.values())


def test_states_are_linear_and_held_series_keep_the_last_sample_at_or_before(ep):
    r = resample(ep, 20.0)
    t = r.series["t"]
    np.testing.assert_allclose(r.series["obs/right/q"], np.arange(7) * 0.1 + 2 * (t[:, None] - 0))
    # the gripper command steps at t0 + 0.5 s, an output time: held means the new value there
    want = np.where(t < 1.75 - 1e-9, 0.05, 0.01)
    np.testing.assert_array_equal(r.series["action/right/gripper_target"], want)
    assert set(np.unique(r.series["obs/phase"])) == {2.0, 3.0}
    assert set(np.unique(r.series["obs/hand/grip_closed"])) == {0.0, 1.0}


def test_a_time_between_samples_blends_states_but_holds_commands():
    t = np.array([0.0, 0.1])
    R1 = Rotation.from_rotvec([0, 0, 1.0]).as_matrix()
    T = np.stack([np.eye(4), np.eye(4)])
    T[1, :3, :3], T[1, :3, 3] = R1, [1.0, 0, 0]
    ep = Episode(
        {
            "t": t,
            "obs/x": np.array([[0.0], [1.0]]),
            "obs/phase": np.array([1.0, 2.0]),
            "action/a/gripper_target": np.array([0.05, 0.0]),
            "action/a/T_world_cmd": T,
            "truth/p/pose": np.array(
                [
                    [0, 0, 0, 1, 0, 0, 0],
                    [2, 0, 0, *Rotation.from_rotvec([0, 0, 1.0]).as_quat(scalar_first=True)],
                ]
            ),
        },
        {"period_s": 0.025},
    )
    r = resample(ep, 40.0)  # 0, 0.025, 0.05, 0.075, 0.1
    np.testing.assert_allclose(r.series["obs/x"][:, 0], [0, 0.25, 0.5, 0.75, 1.0])
    np.testing.assert_array_equal(r.series["obs/phase"], [1, 1, 1, 1, 2])
    np.testing.assert_array_equal(r.series["action/a/gripper_target"], [0.05] * 4 + [0.0])
    mid = r.series["action/a/T_world_cmd"][2]
    np.testing.assert_allclose(mid[:3, 3], [0.5, 0, 0])
    np.testing.assert_allclose(
        Rotation.from_matrix(mid[:3, :3]).as_rotvec(), [0, 0, 0.5], atol=1e-12
    )
    q = r.series["truth/p/pose"][1]
    np.testing.assert_allclose(q[0], 0.5)
    np.testing.assert_allclose(
        Rotation.from_quat(q[3:], scalar_first=True).as_rotvec(), [0, 0, 0.25], atol=1e-12
    )


def test_rotations_are_slerped_onto_the_true_curve(ep):
    r = resample(ep, 20.0)
    for k, t in enumerate(r.series["t"]):
        want = smooth_pose(t, 1)
        got = r.series["action/right/T_world_cmd"][k]
        np.testing.assert_allclose(got[:3, 3], want[:3, 3], atol=1e-6)
        err = Rotation.from_matrix(got[:3, :3].T @ want[:3, :3]).magnitude()
        assert err < 1e-5


def test_a_lost_hand_stays_lost_and_never_leaks_into_its_neighbours(ep):
    r = resample(ep, 20.0)
    t, T = r.series["t"], r.series["obs/hand/T_world_target"]
    lost = ~np.all(np.isfinite(T.reshape(len(T), -1)), axis=1)
    rec_t = ep.series["t"]
    rec_lost = ~np.all(
        np.isfinite(ep.series["obs/hand/T_world_target"].reshape(len(rec_t), -1)), axis=1
    )
    i = np.searchsorted(rec_t, t + 1e-9, side="right") - 1
    np.testing.assert_array_equal(lost, rec_lost[i])
    assert lost.sum() == 2  # 1.35 and 1.40 s of the lost 1.35-1.45 s


def test_rates_above_the_recording_or_not_positive_are_refused(ep):
    with pytest.raises(ConfigError, match="rate: 600 Hz is above the recorded 500 Hz"):
        resample(ep, 600.0)
    with pytest.raises(ConfigError, match="not a positive rate"):
        resample(ep, 0.0)
    assert len(output_times(np.array([0.0]), 10.0)) == 1


def test_which_series_are_held():
    f = np.dtype(np.float64)
    assert how("action/right/gripper_target", (), f) == "held"
    assert how("obs/phase", (), f) == "held"
    assert how("obs/camera/rgb", (4, 4, 3), f) == "held"
    assert how("obs/right/T_world_tcp", (4, 4), f) == "transform"
    assert how("truth/cover/pose", (7,), f) == "pose"
    assert how("obs/right/gripper_width", (), f) == "linear"
