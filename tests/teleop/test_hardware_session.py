"""A teleoperation session on fake hardware, no physics: two iiwas on the fake FRI client
(it checks every command like the controller does) and two Hand-E drivers talking Modbus
over loopback TCP to simulated Hand-Es, driven by the simulated operator at wall-clock pace."""

from __future__ import annotations

import importlib.util
import time
from collections.abc import Iterator

import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.robots.cell_config import CellFile, parse_cell
from unsnap.robots.kuka.bindings import PYFRI_MODULES, FRIBindingsMissingError
from unsnap.robots.kuka.fake_fri import FakeFRISource, FakeRobotScript, default_phases
from unsnap.robots.kuka.iiwa_fri import IiwaFRI
from unsnap.robots.kuka.session import SessionState
from unsnap.robots.robotiq.hande import HandE
from unsnap.robots.robotiq.sim_device import SimulatedHandE
from unsnap.robots.robotiq.sim_model import HandESimModel
from unsnap.teleop.backend import HardwareBackend
from unsnap.teleop.hardware import HardwareCell, build_hardware_session
from unsnap.teleop.operator import OperatorConfig, SimulatedOperator
from unsnap.teleop.phases import Failure, Phase
from unsnap.teleop.session_config import SessionConfig

SAMPLE_TIME = 0.005  # [s]
RUN_S = 2.5  # [s] of wall time under the operator


def _cell(hande_ports: dict[str, int], sample_times: dict[str, float] | None = None) -> CellFile:
    st = sample_times or {}
    arms = {}
    for name, x in (("left", -0.55), ("right", 0.55)):
        arms[name] = {
            "base": {"position": [x, -0.75, 0.0], "rpy_deg": [0.0, 0.0, 90.0]},
            "iiwa": {
                "host": "127.0.0.1",
                "port": 30200 if name == "left" else 30201,
                "sample_time": st.get(name, SAMPLE_TIME),
                "stale_timeout": 1.0,  # two cores shared with the test: no stale-state trips
            },
            "hande": {"transport": "tcp", "host": "127.0.0.1", "port": hande_ports[name]},
        }
    return parse_cell({"name": "fake-cell", "arms": arms}, source="<test>")


@pytest.fixture
def sim_handes() -> Iterator[dict[str, SimulatedHandE]]:
    sims = {
        n: SimulatedHandE(HandESimModel(activation_time=0.03, t0=time.monotonic())).start()
        for n in ("left", "right")
    }
    try:
        yield sims
    finally:
        for s in sims.values():
            s.stop()


def _fake_arms(cell: CellFile) -> tuple[dict[str, IiwaFRI], dict[str, FakeFRISource]]:
    sources, arms = {}, {}
    for n, a in cell.arms.items():
        assert a.iiwa is not None
        script = FakeRobotScript(
            phases=default_phases(commanding=120.0), sample_time=a.iiwa.sample_time, realtime=True
        )
        sources[n] = FakeFRISource(script)
        # the fake lives in this process: the thread runner (a cell file cannot choose it)
        cfg = a.iiwa.model_copy(update={"runner": "thread"})
        arms[n] = IiwaFRI(cfg, name=n, source=sources[n], R_world_base=a.base.rotation())
    return arms, sources


@pytest.mark.slow  # about 5 s: 2.5 s of wall-clock session, the affordances, connecting
def test_the_operator_moves_the_fixation_arm_and_an_estop_holds_every_arm(sim_handes):
    wall0 = time.perf_counter()
    cell = _cell({n: s.port for n, s in sim_handes.items()})
    arms, sources = _fake_arms(cell)
    hw = HardwareCell.from_cell(cell, arms=arms)  # the Hand-E drivers come from the cell file
    assert all(isinstance(g, HandE) for g in hw.grippers.values())
    op = SimulatedOperator(OperatorConfig(jump_rate=0.0), seed=3)
    with hw:
        session = build_hardware_session(hw, SessionConfig(timeout=30.0), op)
        assert isinstance(session.backend, HardwareBackend)
        assert session.backend.control_period == SAMPLE_TIME
        assert session.config.control_period == SAMPLE_TIME
        assert all(g.read_status().activated for g in hw.grippers.values())
        assert all(a.session_state is SessionState.COMMANDING_ACTIVE for a in arms.values())
        assert session.active_arm == "left" and session.phase is Phase.FIXATION_APPROACH
        tcp0 = {n: session.view().T_world_tcp[n][:3, 3].copy() for n in ("left", "right")}
        t_start = session.t
        while session.t - t_start < RUN_S and not session.phase.terminal:
            session.tick()
        assert not session.phase.terminal, session.log.transitions
        reach = op._reach  # the grasp the operator reaches for (the model's ground truth)
        assert reach is not None
        goal = reach.T_goal[:3, 3]
        tcp1 = {n: session.view().T_world_tcp[n][:3, 3].copy() for n in ("left", "right")}
        closer = np.linalg.norm(goal - tcp0["left"]) - np.linalg.norm(goal - tcp1["left"])
        stats = session.backend.stats
        print(
            f"left TCP {np.linalg.norm(tcp1['left'] - tcp0['left']) * 1000:.0f} mm moved, "
            f"{closer * 1000:.0f} mm closer to the grasp; {stats.ticks} ticks, "
            f"{stats.overruns} overruns (worst {stats.worst_lateness * 1000:.1f} ms)"
        )
        assert closer > 0.05
        assert np.linalg.norm(tcp1["right"] - tcp0["right"]) < 0.002  # the idle arm holds

        session.estop()
        session.tick()
        assert session.phase is Phase.FAILED and session.log.failure is Failure.ESTOP
        time.sleep(0.3)  # the guard brakes the arms to a stop
        robots = {n: s.last.robot for n, s in sources.items() if s.last is not None}
        seen = {n: len(r.commands) for n, r in robots.items()}
        time.sleep(0.2)
        for n, r in robots.items():
            later = np.array([c.q for c in r.commands[seen[n] :]])
            assert len(later) >= 20, n  # the FRI loop still commands, every cycle
            assert np.ptp(later, axis=0).max() < 1e-9, n  # and the command stays put
    for n, r in robots.items():
        assert r.violations == [], (n, r.violations[:3])
    assert not any(a.is_connected for a in hw.arms.values())
    assert not any(g.is_connected for g in hw.grippers.values())
    print(f"wall time {time.perf_counter() - wall0:.1f} s")


def test_a_failing_device_disconnects_what_was_connected(sim_handes):
    cell = _cell({"left": sim_handes["left"].port, "right": 1})  # nothing listens on port 1
    arms, _ = _fake_arms(cell)
    hw = HardwareCell.from_cell(cell, arms=arms)
    with pytest.raises(Exception, match="Hand-E"):
        hw.connect()
    assert not hw.grippers["left"].is_connected
    assert not any(a.is_connected for a in arms.values())  # never started


def test_the_arms_must_agree_on_the_fri_sample_time(sim_handes):
    cell = _cell({n: s.port for n, s in sim_handes.items()}, {"right": 0.002})
    hw = HardwareCell.from_cell(cell, arms=_fake_arms(cell)[0])
    with pytest.raises(ConfigError, match=r"left 0\.005 s, right 0\.002 s"):
        hw.control_period(0.002)


@pytest.mark.skipif(
    any(importlib.util.find_spec(m) for m in PYFRI_MODULES), reason="pyFRI is installed here"
)
def test_real_fri_needs_pyfri_before_anything_connects(sim_handes):
    cell = _cell({n: s.port for n, s in sim_handes.items()})
    before = {n: s.requests for n, s in sim_handes.items()}
    with pytest.raises(FRIBindingsMissingError, match="pyFRI"):
        HardwareCell.from_cell(cell)
    assert {n: s.requests for n, s in sim_handes.items()} == before  # no gripper was touched


@pytest.mark.parametrize(
    ("robot", "gripper", "message"),
    [
        ("iiwa", "sim", "simulated gripper needs simulated arms"),
        ("sim", "hande", "not supported"),
        ("sim", "sim", "build_session"),
        ("ur5", "hande", "unknown robot"),
    ],
)
def test_combinations_the_session_cannot_run(robot, gripper, message):
    cell = _cell({"left": 502, "right": 503})
    with pytest.raises(ConfigError, match=message):
        HardwareCell.from_cell(cell, robot=robot, gripper=gripper)


@pytest.mark.slow  # about 5 s: the display model, the affordances, connecting
def test_the_viewer_draws_the_arms_at_the_joint_angles_the_fri_reports(sim_handes):
    from unsnap.assembly.builtin import load_builtin
    from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
    from unsnap.robots.cell_config import sim_mounts
    from unsnap.viz.memory import MemoryScene
    from unsnap.viz.scene_model import cell_model
    from unsnap.viz.session_viewer import SessionViewer
    from unsnap.viz.viewer import Viewer

    cell = _cell({n: s.port for n, s in sim_handes.items()})
    arms, _ = _fake_arms(cell)
    reads: dict[str, list[np.ndarray]] = {n: [] for n in arms}
    for n, arm in arms.items():  # what the fake FRI reports, as the session reads it

        def read(arm=arm, log=reads[n]):
            st = type(arm).read_state(arm)
            log.append(st.q.copy())
            return st

        arm.read_state = read  # type: ignore[method-assign]
    hw = HardwareCell.from_cell(cell, arms=arms)
    mounts = sim_mounts(cell)
    viewer = Viewer(cell_model(mounts, load_builtin()), headless=True)
    assert isinstance(viewer.scene, MemoryScene)
    op = SimulatedOperator(OperatorConfig(jump_rate=0.0), seed=3)
    with hw:
        session = build_hardware_session(hw, SessionConfig(timeout=30.0), op)
        bridge = SessionViewer(session, viewer)
        bridge.attach()
        assert session.last_tick is not None
        q_start = {n: a.q.copy() for n, a in session.last_tick.arms.items()}
        t_start = session.t
        while session.t - t_start < 1.0 and not session.phase.terminal:
            for log in reads.values():
                log.clear()
            tick = session.tick()
        assert tick is not None and not session.phase.terminal, session.log.transitions
        assert tick.truth is None and not tick.parts_measured  # nothing tracks the parts
        viewer.update(bridge.frame())
        session.estop()
        session.tick()
    kin = {m.name: ArmKinematics(T_world_base_from_mount(m.base_pos, m.base_yaw)) for m in mounts}
    moved = {}
    for n in arms:
        q = reads[n][0]  # the tick's own reading (the monitors read again after the step)
        np.testing.assert_array_equal(tick.arms[n].q, q)
        kin[n].update(q)
        T_drawn, _ = viewer.scene.world_pose(f"/robots/{n}/gripper")
        np.testing.assert_allclose(T_drawn, kin[n].T_world_ft(), atol=1e-9)
        kin[n].update(q_start[n])
        moved[n] = float(np.linalg.norm(T_drawn[:3, 3] - kin[n].T_world_ft()[:3, 3]))
    assert moved["left"] > 0.01, moved  # the operator moved the fixation arm: drawn there
    assert moved["right"] < 0.002, moved


@pytest.mark.slow  # about 5 s: the affordances, connecting, 2 s of wall-clock session
def test_a_paused_hardware_session_keeps_commanding_the_held_pose(sim_handes):
    cell = _cell({n: s.port for n, s in sim_handes.items()})
    arms, sources = _fake_arms(cell)
    hw = HardwareCell.from_cell(cell, arms=arms)
    op = SimulatedOperator(OperatorConfig(jump_rate=0.0), seed=3)
    with hw:
        session = build_hardware_session(hw, SessionConfig(timeout=30.0), op)
        t_start = session.t
        while session.t - t_start < 1.0 and not session.phase.terminal:
            last = session.tick()  # the operator moves the fixation arm
        assert last is not None and not session.phase.terminal
        held = {n: a.command.q.copy() for n, a in last.arms.items() if a.command is not None}
        session.pause()
        robots = {n: s.last.robot for n, s in sources.items() if s.last is not None}
        seen = {n: len(r.commands) for n, r in robots.items()}
        t_paused = session.t
        ticks = [session.tick() for _ in range(100)]  # paced by the FRI's 5 ms period
        assert all(tk is not None and tk.paused and tk.t == t_paused for tk in ticks)
        assert session.t == t_paused and not session.phase.terminal
        for n, r in robots.items():
            during = np.array([c.q for c in r.commands[seen[n] :]])
            assert len(during) >= 20, n  # the FRI loop is commanded all along
            # a bounded step or two onto the last command, then that command: no jump, no brake
            assert np.abs(np.diff(during, axis=0)).max() < 0.01, n
            np.testing.assert_allclose(during[-1], held[n], atol=1e-9)
            np.testing.assert_allclose(ticks[-1].arms[n].q, held[n], atol=1e-6)
        session.resume()
        while session.t - t_paused < 0.5 and not session.phase.terminal:
            after = session.tick()
        assert after is not None and not after.paused and after.t > t_paused
        moved = np.abs(after.arms["left"].q - held["left"]).max()
        assert moved > 1e-3  # the operator drives the fixation arm again
        session.estop()
        session.tick()
    for n, r in robots.items():
        assert r.violations == [], (n, r.violations[:3])


@pytest.mark.slow  # about 6 s: the affordances twice, connecting, 1.5 s of wall-clock session
def test_a_reset_runs_a_new_session_on_the_same_connected_cell(sim_handes):
    # what `unsnap teleop`'s Reset does on hardware: the ended session's arms hold (braked),
    # and a new session on the same, still connected, cell drives them again
    cell = _cell({n: s.port for n, s in sim_handes.items()})
    arms, sources = _fake_arms(cell)
    hw = HardwareCell.from_cell(cell, arms=arms)
    with hw:
        first = build_hardware_session(
            hw,
            SessionConfig(timeout=30.0),
            SimulatedOperator(OperatorConfig(jump_rate=0.0), seed=3),
        )
        for _ in range(50):
            first.tick()
        first.estop()
        first.tick()
        assert first.phase is Phase.FAILED
        again = build_hardware_session(
            hw,
            SessionConfig(timeout=30.0),
            SimulatedOperator(OperatorConfig(jump_rate=0.0), seed=3),
        )
        assert again.phase is Phase.FIXATION_APPROACH and not again.log.transitions
        start = again.last_tick
        assert start is not None
        t0 = again.t
        while again.t - t0 < 1.0 and not again.phase.terminal:
            tick = again.tick()
        assert tick is not None and not again.phase.terminal, again.log.transitions
        moved = np.abs(tick.arms["left"].q - start.arms["left"].q).max()
        assert moved > 1e-3  # the new session drives the fixation arm
        again.estop()
        again.tick()
    for n, s in sources.items():
        assert s.last is not None and s.last.robot.violations == [], n
