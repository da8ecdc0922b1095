"""A teleoperation session on the real cell: the arms (iiwa over FRI) and grippers (Hand-E
over Modbus) of a cell file, connected all or none, behind a `HardwareBackend`.

    hw = HardwareCell.from_cell("cell.yaml")           # builds, checks pyFRI; connects nothing
    with hw:                                           # connects all (or none); disconnects
        session = build_hardware_session(hw, config, operator)
        ...

Nothing tracks the parts on hardware: the session takes the built-in assembly's nominal
part poses (where the cell file's world frame puts the appliance) and the affordances that
`teleop/build.py` computes for the simulator.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from types import TracebackType

from unsnap.assembly.builtin import load_builtin
from unsnap.assembly.model import Assembly
from unsnap.errors import ConfigError, HardwareError, UnsnapError
from unsnap.geometry.se3 import F64
from unsnap.models.hande import HANDE
from unsnap.robots.base import Gripper, Robot
from unsnap.robots.cell_config import (
    CellFile,
    build_arm,
    build_gripper,
    load_cell_file,
    sim_mounts,
)
from unsnap.robots.kuka.bindings import import_pyfri
from unsnap.robots.kuka.iiwa_fri import IiwaFRI
from unsnap.robots.kuka.session import SessionState
from unsnap.robots.robotiq.hande import HandE
from unsnap.teleop.backend import HardwareBackend
from unsnap.teleop.build import EPISODE_UNITS, _affordances
from unsnap.teleop.fit import check_fit, for_assembly
from unsnap.teleop.recorder import EpisodeRecorder
from unsnap.teleop.session import OperatorSource, Session
from unsnap.teleop.session_config import SessionConfig

log = logging.getLogger(__name__)

ROBOTS = ("sim", "iiwa")
GRIPPERS = ("sim", "hande")


def check_backends(robot: str, gripper: str) -> None:
    """ConfigError unless a hardware session can run on these backends (iiwa + hande; the
    rules of `build_backends`, and no Hand-Es on simulated arms yet)."""
    if robot not in ROBOTS:
        raise ConfigError(f"unknown robot backend {robot!r}; use one of {ROBOTS}")
    if gripper not in GRIPPERS:
        raise ConfigError(f"unknown gripper backend {gripper!r}; use one of {GRIPPERS}")
    if robot == "sim" and gripper == "sim":
        raise ConfigError("both backends are simulated: use teleop.build.build_session")
    if gripper == "sim":
        raise ConfigError("a simulated gripper needs simulated arms (--robot sim)")
    if robot == "sim":
        raise ConfigError(
            "real Hand-Es on simulated arms are not supported by the teleoperation session "
            "yet; use --robot iiwa --gripper hande, or --robot sim --gripper sim"
        )


class HardwareCell:
    """The arms and grippers of one cell file, by arm name, and their connection.

    `connect()` connects every device or none (what was connected is disconnected again
    when one fails) and activates Hand-Es that are not active; `disconnect()` holds every
    arm it can and disconnects everything. Use it as a context manager."""

    def __init__(
        self,
        cell: CellFile,
        arms: Mapping[str, Robot],
        grippers: Mapping[str, Gripper],
        *,
        source: str | None = None,
    ):
        names = sorted(cell.arms)
        for what, d in (("arms", arms), ("grippers", grippers)):
            if sorted(d) != names:
                raise ConfigError(
                    f"{what} {sorted(d)} differ from the cell file's arms {names}",
                    source=source,
                    field=what,
                )
        self.cell = cell
        self.source = source
        self.arms = dict(arms)
        self.grippers = dict(grippers)
        self._connected: list[Robot | Gripper] = []

    @classmethod
    def from_cell(
        cls,
        cell: CellFile | str | Path,
        *,
        robot: str = "iiwa",
        gripper: str = "hande",
        arms: Mapping[str, Robot] | None = None,
        grippers: Mapping[str, Gripper] | None = None,
    ) -> HardwareCell:
        """Build (not connect) the devices of `cell` (a CellFile or the path of one).
        arms / grippers: use these instead of building them (tests: fake FRI, simulated
        Hand-E). Raises ConfigError for a combination the session cannot run or a missing
        block, FRIBindingsMissingError when an iiwa is to be built and pyFRI is absent:
        before anything is connected."""
        source = None
        if not isinstance(cell, CellFile):
            source = str(cell)
            cell = load_cell_file(cell)
        check_backends(robot, gripper)
        sim_mounts(cell)  # the session's kinematics need upright bases (names the field)
        if arms is None:
            arms = {n: build_arm(cell, n) for n in cell.arms}
            import_pyfri()  # fail here, not in the FRI loop after the grippers connected
        if grippers is None:
            grippers = {n: build_gripper(cell, n) for n in cell.arms}
        return cls(cell, arms, grippers, source=source)

    # ------------------------------------------------------------------ lifecycle

    @property
    def is_connected(self) -> bool:
        return all(d.is_connected for d in (*self.arms.values(), *self.grippers.values()))

    def connect(self) -> None:
        """Connect the grippers (activation can take seconds), then the arms, so the FRI
        sessions start just before the session reads them; on any failure disconnect what
        was connected and re-raise."""
        try:
            for g in self.grippers.values():
                self._connect(g)
                if isinstance(g, HandE) and not g.read_status().activated:
                    log.info("%s: activating (auto_activate is off)", g.name)
                    g.activate()
            for a in self.arms.values():
                self._connect(a)
            for a in self.arms.values():
                if isinstance(a, IiwaFRI):
                    _wait_commanding(a)
        except BaseException:
            self.disconnect()
            raise

    def _connect(self, device: Robot | Gripper) -> None:
        if not device.is_connected:
            device.connect()
        if device not in self._connected:
            self._connected.append(device)

    def disconnect(self) -> None:
        """Hold the arms (best effort), then disconnect every device this cell connected."""
        for a in self.arms.values():
            if a in self._connected:
                try:
                    a.hold()
                except UnsnapError as exc:
                    log.warning("%s: hold before disconnecting failed: %s", a.name, exc)
        while self._connected:
            d = self._connected.pop()
            try:
                d.disconnect()
            except UnsnapError as exc:
                log.warning("%s: disconnect failed: %s", d.name, exc)

    def __enter__(self) -> HardwareCell:
        self.connect()
        return self

    def __exit__(
        self, t: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.disconnect()

    # ------------------------------------------------------------------ timing

    def control_period(self, fallback: float) -> float:
        """The session's control period [s]: the iiwas' FRI `sample_time` when every arm
        has one and they agree, else `fallback` (arms that are no iiwa). ConfigError when the
        arms' sample times differ."""
        times: dict[str, float] = {}
        for n, a in self.arms.items():
            fri = a.config if isinstance(a, IiwaFRI) else self.cell.arms[n].iiwa
            if fri is not None:
                times[n] = fri.sample_time
        if not times:
            return fallback
        if len(set(times.values())) > 1:
            listed = ", ".join(f"{n} {s:g} s" for n, s in sorted(times.items()))
            raise ConfigError(
                f"the arms' FRI sample times differ ({listed}); one session ticks at one "
                "period: set the same send period in every arm's Sunrise app and here",
                source=self.source,
                field="arms.*.iiwa.sample_time",
            )
        return next(iter(times.values()))


def _wait_commanding(arm: IiwaFRI) -> None:
    """Wait (up to the arm's `connect_timeout`) until its FRI session is COMMANDING_ACTIVE:
    before that every joint command is refused, and a session would start on an arm that
    does not follow it."""
    deadline = time.monotonic() + arm.config.connect_timeout
    while (state := arm.session_state) is not SessionState.COMMANDING_ACTIVE:
        if time.monotonic() > deadline:
            raise HardwareError(
                f"{arm.name}: the FRI session is {state.name}, not COMMANDING_ACTIVE, after "
                f"{arm.config.connect_timeout:g} s: start the FRI joint position overlay in "
                "the robot's Sunrise application"
            )
        time.sleep(0.002)


def hardware_recorder(
    config: SessionConfig, *, seed: int | None = None, assembly: Assembly | None = None
) -> EpisodeRecorder:
    """The episode recorder of a hardware session (saved by the caller): the simulated
    session's series at `config.record_period`, without ground truth (nothing tracks the
    parts) and without camera frames."""
    asm = assembly or load_builtin()
    return EpisodeRecorder(
        period=config.record_period,
        units=dict(EPISODE_UNITS),
        start_meta={
            "method": config.method,
            "seed": seed,
            "assembly": asm.name,
            "cell": "hardware",
        },
    )


def build_hardware_session(
    hardware: HardwareCell,
    config: SessionConfig,
    operator: OperatorSource,
    *,
    assembly: Assembly | None = None,
    recorder: EpisodeRecorder | None = None,
    seed: int | None = None,
) -> Session:
    """A session on `hardware` (connected here if it is not yet; the caller disconnects it).

    The control period is the arms' FRI sample time (`HardwareCell.control_period`; the
    config's own for arms that are no iiwa); `config` is otherwise used as given. Parts
    stand at `assembly`'s (default: the built-in appliance's) assembled poses."""
    asm = assembly or load_builtin()
    period = hardware.control_period(config.control_period)
    cfg = replace(for_assembly(config, asm), control_period=period)
    affordances = dict(_affordances(asm))  # before connecting: nothing waits on it
    # the pads' friction on hardware is not known here: the grip is not checked
    check_fit(asm, affordances, cfg, gripper_mass=HANDE.total_mass, stroke=HANDE.stroke)
    part_poses: dict[str, F64] = {n: p.T_world_part for n, p in asm.parts.items()}
    hardware.connect()
    backend = HardwareBackend(
        hardware.arms,
        hardware.grippers,
        sim_mounts(hardware.cell),
        part_poses,
        control_period=period,
    )
    return Session(
        backend,
        operator,
        affordances,
        cfg,
        recorder=recorder,
        seed=seed,
    )
