"""Assemble a ready-to-run simulated session: the cell with the appliance held by its
snap-fits, the affordance computed from the assembly's geometry, a seeded operator."""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from unsnap.affordance.directions import resolve_lateral_modes
from unsnap.assembly.builtin import load_builtin
from unsnap.assembly.model import Assembly
from unsnap.errors import ConfigError
from unsnap.models.hande import HANDE
from unsnap.models.hande_spec import PAD_FRICTION
from unsnap.robots.sim.appliance import appliance_for, attach_snapfits
from unsnap.robots.sim.cell import CellConfig
from unsnap.robots.sim.contact_gate import gate_contacts
from unsnap.robots.sim.sim import SimCell
from unsnap.robots.sim.variation import (
    PhysicsVariation,
    apply_to_bodies,
    apply_to_cell,
    vary_assembly,
)
from unsnap.teleop.affordances import part_affordances
from unsnap.teleop.backend import SimBackend
from unsnap.teleop.fit import check_fit, for_assembly, pull_direction
from unsnap.teleop.operator import OperatorConfig, SimulatedOperator
from unsnap.teleop.recorder import EpisodeRecorder
from unsnap.teleop.session import HookTruth, PartAffordance, Session
from unsnap.teleop.session_config import SessionConfig

# The snap-fit law's penalty springs: softer and better damped than the law's own default
# (0.3 m / (n dt^2), about 6e4 N/m here), which rang against the grippers' contacts in
# the closed teleoperation loop; the peak forces come from the hook mechanics, not these.
SNAPFIT_LAW: dict[str, float] = {"stiffness": 20000.0, "damping_ratio": 1.0}


# Units of the recorded series, by key pattern ({arm} for each arm).
EPISODE_UNITS = {
    "t": "s",
    "obs/{arm}/q": "rad",
    "obs/{arm}/dq": "rad/s",
    "obs/{arm}/wrench_world": "N, N m (world frame, about the mount)",
    "obs/{arm}/gripper_width": "m",
    "obs/{arm}/T_world_tcp": "4x4 transform, m",
    "action/{arm}/q_cmd": "rad",
    "action/{arm}/T_world_cmd": "4x4 transform, m",
    "action/{arm}/gripper_target": "m",
    "action/{arm}/admittance_gains": "rows M [kg, kg m^2], D [N s/m, N m s/rad], K [N/m, "
    "N m/rad] per admittance axis (along, across, across the release direction; rx, ry, rz)",
    "action/{arm}/admittance_frame": "3x3 R_world_task: columns the admittance's axes",
    "action/{arm}/force_budget": "N (the impedance tuner's peak force budget)",
    "obs/hand/T_world_target": "4x4 transform, m (NaN: hand lost)",
    "obs/hand/grip_closed": "0/1",
    "obs/phase": "index into meta.phases",
    "truth/{part}/pose": "position m + quaternion wxyz",
    "camera/{cam}/t": "s",
    "camera/{cam}/rgb": "RGB, uint8",
    "camera/{cam}/depth": "m along the optical axis (0: no return)",
}

RECORD_CAMERA = "overview"  # the cell's fixed RGB-D camera
RECORD_CAMERA_SIZE = (128, 96)  # [px] width, height: ~10x cheaper to render than 640x480


class CellCameraFrames:
    """The cell's simulated RGB-D camera as a recorder's frame source: renders the cell's
    current state (read only, never stepped) every `period` [s]; the renderer starts at
    the first frame."""

    def __init__(
        self,
        cell: SimCell,
        *,
        period: float,
        camera: str = RECORD_CAMERA,
        size: tuple[int, int] = RECORD_CAMERA_SIZE,
        depth: bool = True,
    ) -> None:
        from unsnap.perception.sources.simulated import SimulatedCamera

        self.name = camera
        self.period = period
        self._camera = SimulatedCamera(
            cell.model, cell.data, camera, width=size[0], height=size[1], depth=depth
        )

    def describe(self) -> dict[str, Any]:
        k = self._camera.intrinsics
        return {
            "period_s": self.period,
            "width": k.width,
            "height": k.height,
            "fx_fy_cx_cy": [k.fx, k.fy, k.cx, k.cy],
            "T_world_cam": self._camera.T_world_cam,  # OpenCV axes; the camera is fixed
            "depth": self._camera.has_depth,
        }

    def capture(self) -> dict[str, np.ndarray]:
        if not self._camera.started:
            self._camera.start()
        frame = self._camera.read()
        if frame is None:
            raise ConfigError("the simulated camera gave no frame", field="camera")
        out = {"rgb": frame.color}
        if frame.depth_m is not None:
            out["depth"] = frame.depth_m.astype(np.float32)
        return out

    def close(self) -> None:
        if self._camera.started:
            self._camera.stop()


class HookTruthReader:
    """The snap-fits' ground truth as the monitors read it every control tick: each hook's
    state and force, straight from the force laws, and the release force: what the pull
    must supply along the affordance's pull `direction` (3,) (the first arrow, in the world
    at the assembled pose) against the hooks' pull-back on the `target` part and its
    `weight` (3,) [N], the quantity the affordance predicts (`directions.quasi_static_pull`).
    Without a direction the release force is nan. An object, not a closure, so a deep copy
    of a session (branched mid-run) reads its own copy's laws."""

    def __init__(
        self, laws: list[Any], *, target: str, direction: np.ndarray | None, weight: np.ndarray
    ) -> None:
        self.laws = laws
        self.names = [[m.name for m in law.mates] for law in laws]
        d = np.zeros(3) if direction is None else np.asarray(direction, dtype=float)
        self.known = direction is not None
        self.lift = float(-(np.asarray(weight, dtype=float) @ d))
        # per law: the weights of its total force in -d (+ hooks on the target, - catches)
        self.weights = []
        for law in laws:
            m = law.mates[0]
            side = 1.0 if m.hook_part == target else -1.0 if m.catch_part == target else 0.0
            self.weights.append(tuple(float(-side * x) for x in d))

    def __call__(self) -> HookTruth:
        states: dict[str, str] = {}
        forces: dict[str, float] = {}
        release = self.lift
        for law, mates, (wx, wy, wz) in zip(self.laws, self.names, self.weights, strict=True):
            f, st = law.force_per_hook, law.state_values
            for i, name in enumerate(mates):
                states[name] = st[i]
                forces[name] = f[i]
            if (wx or wy or wz) and any(f):
                fx, fy, fz = law.total_force_world_floats
                release += wx * fx + wy * fy + wz * fz
        return HookTruth(states, forces, release if self.known else math.nan)


@lru_cache(maxsize=4)
def _affordances(assembly: Assembly) -> dict[str, PartAffordance]:
    return part_affordances(assembly)


def build_session(
    config: SessionConfig | None = None,
    *,
    seed: int = 0,
    assembly: Assembly | None = None,
    operator: object | None = None,
    operator_config: OperatorConfig | None = None,
    record: bool | str | Path = False,
    snapfits: bool = True,
    snapfit_law: dict[str, float] | None = None,
    ground_truth: bool = True,
    variation: PhysicsVariation | None = None,
    camera_rate: float = 0.0,
    contact_gate: bool = True,
) -> Session:
    """A session on a fresh simulated cell. The same seed gives the same operator and
    the same sensor noise. Without `ground_truth` the session knows only what hardware
    would tell it (joints, wrist wrenches, grippers; the parts at their start poses, no
    hook states): the snap-fits still act in the physics, unseen. A `variation` changes
    the physics of the cell (friction, masses, hooks, grip force, where the appliance
    stands, sensor noise); the session and the operator still see the nominal assembly.
    A recorded session with `camera_rate` [Hz] > 0 also records the cell's camera (colour
    and depth, `RECORD_CAMERA_SIZE`) at that rate; rendering reads the cell, so the
    session runs exactly as without it. `contact_gate` skips MuJoCo's collision test
    between parts that sit on their hooks while they cannot touch (exact: the same physics,
    `robots.sim.contact_gate`); off, every step tests them."""
    if camera_rate < 0 or not np.isfinite(camera_rate):
        raise ConfigError(
            f"camera rate {camera_rate:g} Hz must be 0 (off) or more", field="camera_rate"
        )
    if camera_rate > 0 and record is False:
        raise ConfigError("a camera rate needs a recording (record=...)", field="camera_rate")
    asm = assembly or load_builtin()
    cfg = for_assembly(config or SessionConfig(), asm)
    affordances = dict(_affordances(asm))
    check_fit(
        asm,
        affordances,
        cfg,
        gripper_mass=HANDE.total_mass,
        stroke=HANDE.stroke,
        pad_friction=PAD_FRICTION[0],
    )
    bodies, welds = appliance_for(asm)
    cell_cfg = CellConfig(bodies=bodies, welds=welds, seed=seed)
    physics_asm = asm
    if variation is not None:
        cell_cfg = replace(
            cell_cfg,
            bodies=apply_to_bodies(bodies, variation),
            table_friction=variation.table_friction,
            ft_noise_std=tuple(s * variation.ft_noise_scale for s in cell_cfg.ft_noise_std),  # type: ignore[arg-type]
        )
        physics_asm = vary_assembly(asm, variation)
    cell = SimCell(cell_cfg)
    if variation is not None:
        apply_to_cell(cell, variation)
    law: dict = dict(SNAPFIT_LAW if snapfit_law is None else snapfit_law)
    if physics_asm is not asm:
        law["lateral"] = resolve_lateral_modes(asm)
    laws = attach_snapfits(cell, physics_asm, **law) if snapfits else []
    # the parts that sit nested on their hooks: MuJoCo's collision test between them is
    # skipped, exactly, while they cannot touch (robots.sim.contact_gate)
    if contact_gate:
        gate_contacts(cell, sorted({(m.catch_part, m.hook_part) for m in physics_asm.mates}))

    hook_truth = HookTruthReader(
        laws,
        target=cfg.target_part,
        direction=pull_direction(asm, cfg.target_part, affordances[cfg.target_part]),
        weight=physics_asm.parts[cfg.target_part].mass * cell.model.opt.gravity,
    )

    op = operator if operator is not None else SimulatedOperator(operator_config, seed=seed)
    recorder = None
    if record is not False:
        stream = None if record is True else Path(record)
        recorder = EpisodeRecorder(
            period=cfg.record_period,
            units=dict(EPISODE_UNITS),
            stream_to=stream,
            start_meta={"method": cfg.method, "seed": seed, "assembly": asm.name},
        )
        if camera_rate > 0:
            if 1.0 / camera_rate < cfg.record_period - 1e-9:
                raise ConfigError(
                    f"camera rate {camera_rate:g} Hz is above the recording's "
                    f"{1.0 / cfg.record_period:g} Hz",
                    field="camera_rate",
                )
            recorder.frame_sources.append(CellCameraFrames(cell, period=1.0 / camera_rate))
    return Session(
        SimBackend(cell, cfg.control_period, ground_truth=ground_truth),
        op,  # type: ignore[arg-type]
        affordances,
        cfg,
        hook_truth=hook_truth if laws and ground_truth else None,
        recorder=recorder,
        seed=seed,
    )
