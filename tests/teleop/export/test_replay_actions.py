"""Replaying the exported ee_delta actions (20 Hz) through a fresh simulated cell's arm
controllers from the first recorded joints reproduces the recorded TCP path: a free-motion
segment (the fixation arm's approach, no contact with the appliance), where an open-loop
replay is expected to match; a contact-rich pull is not."""

import h5py
import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.teleop.export import ActionSpace, export_episodes
from unsnap.teleop.export.replay_actions import replay_ee_delta
from unsnap.teleop.export.rotations import matrix_from_rot6d
from unsnap.teleop.recorder import load_episode

APPROACH_TICKS = 750  # 1.5 s at 500 Hz: the fixation approach reaches its grasp at ~1.75 s
MAX_POSITION_ERROR = 5e-3  # [m]
MAX_ORIENTATION_ERROR = np.radians(1.0)


@pytest.mark.slow
def test_exported_ee_delta_actions_replay_the_recorded_tcp_path(tmp_path):
    from unsnap.assembly.builtin import load_builtin
    from unsnap.robots.sim.appliance import appliance_for
    from unsnap.robots.sim.cell import CellConfig
    from unsnap.teleop.build import build_session
    from unsnap.teleop.phases import Phase

    s = build_session(seed=0, record=True)
    for _ in range(APPROACH_TICKS):
        s.tick()
    assert s.phase is Phase.FIXATION_APPROACH  # free motion: nothing grasped or touched
    assert s.recorder is not None
    path = s.recorder.save(tmp_path / "ep", {**s.record_meta(), **s.result(0.0).summary()})
    ep = load_episode(path)
    truth = [k for k in ep.series if k.startswith("truth/") and k.endswith("/pose")]
    assert truth
    for k in truth:  # no part moved (beyond settling, ~0.1 mm): nothing touched the appliance
        assert np.abs(ep.series[k] - ep.series[k][0]).max() < 1e-3, k
    out = tmp_path / "ds"
    export_episodes([path], out=out, rate=20.0, action_space=ActionSpace("ee_delta"))

    arms = ("left", "right")
    with h5py.File(out / "demos.hdf5", "r") as f:
        g = f["data/demo_0"]
        t = g["timestamps"][()]
        actions = {
            a: np.concatenate(
                [g[f"action_dict/{a}_{c}"][()] for c in ("rel_pos", "rel_rot_6d", "gripper")],
                axis=1,
            )
            for a in arms
        }
        q0 = {a: g[f"obs/{a}_q"][0] for a in arms}
        p_rec = {a: g[f"obs/{a}_T_world_tcp_pos"][()] for a in arms}
        R_rec = {a: matrix_from_rot6d(g[f"obs/{a}_T_world_tcp_rot_6d"][()]) for a in arms}
    assert len(t) == 30 and np.allclose(np.diff(t), 0.05)
    travel = np.linalg.norm(p_rec["left"][-1] - p_rec["left"][0])
    assert travel > 0.2  # the fixation arm really moves (~0.4 m)

    bodies, welds = appliance_for(load_builtin())
    replayed = replay_ee_delta(
        t, actions, q0, cell_config=CellConfig(bodies=bodies, welds=welds, seed=0)
    )
    for a in arms:
        dp = replayed.position_error(a, p_rec[a])
        dR = replayed.orientation_error(a, R_rec[a])
        print(f"{a}: max TCP error {dp.max() * 1e3:.2f} mm, {np.degrees(dR.max()):.2f} deg")
        assert dp.max() < MAX_POSITION_ERROR, (a, dp)
        assert dR.max() < MAX_ORIENTATION_ERROR, (a, dR)


def test_replay_checks_its_inputs():
    t = np.array([0.0, 0.05])
    ok = np.zeros((2, 10))
    q0 = {"left": np.zeros(7)}
    with pytest.raises(ConfigError, match="unknown arm"):
        replay_ee_delta(t, {"middle": ok}, {"middle": np.zeros(7)})
    with pytest.raises(ConfigError, match=r"\(2, 10\)"):
        replay_ee_delta(t, {"left": np.zeros((2, 9))}, q0)
    with pytest.raises(ConfigError, match="first joint state"):
        replay_ee_delta(t, {"left": ok}, {})
    with pytest.raises(ConfigError, match="increasing"):
        replay_ee_delta(t[::-1], {"left": ok}, q0)
