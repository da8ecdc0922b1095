"""One trial: a fresh simulated session of one method with one seed, run to its end, with
the fiducial camera sampling the housing, reduced to a picklable `TrialRecord`.

`run_trial` is a module-level function of a picklable `TrialSpec`, so worker processes
started with ``spawn`` can run it; a trial that raises is recorded (failure ``error`` with
the message), not lost.
"""

from __future__ import annotations

import math
import time
import traceback
from dataclasses import asdict, dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from unsnap.assembly.builtin import BUILTIN_NAME, load_assembly_or_builtin
from unsnap.assembly.model import Assembly
from unsnap.errors import ConfigError
from unsnap.experiments.fiducial import FiducialConfig, FiducialRig, observation_arrays
from unsnap.experiments.methods import MethodSpec
from unsnap.experiments.metrics import (
    OSCILLATION_SMOOTHING,
    count_oscillations,
    deviation_series,
    scale_to_duration,
)
from unsnap.teleop.phases import Phase
from unsnap.teleop.session_config import MonitorConfig

ERROR = "error"
"""The failure name of a trial that raised instead of ending."""


@dataclass(frozen=True)
class TrialSpec:
    """What to run: `method` with operator and sensor seed `seed`; timeout [s] of the
    session; fiducial: the marker measurement (None: off); monitors: failure thresholds
    (None: the session's defaults, the same for every method); perturb: the cell's physics
    drawn from the seed (`experiments.perturb`), else nominal; assembly: the file whose
    target part is taken off (None: the built-in unit); the fiducial marker then sits on
    the part the fixation arm holds."""

    method: MethodSpec
    seed: int
    timeout: float = 40.0
    fiducial: FiducialConfig | None = field(default_factory=FiducialConfig)
    monitors: MonitorConfig | None = None
    perturb: bool = False
    assembly: str | None = None  # an assembly file; None: the built-in condenser unit


@dataclass
class TrialRecord:
    """The numbers of one trial, all from the simulation. Units in the names; deviations
    are ||p - p0|| + 2 acos|q . q0| [m + rad]. NaN where a quantity does not apply (the
    fixation arm of a single-arm method, the disassembly time of a trial whose part never
    came off, marker figures without the fiducial)."""

    method: str
    seed: int
    dual_arm: bool
    affordance: bool
    hybrid: bool
    success: bool
    failure: str | None  # Failure name in lower case, "error", or None
    failure_reason: str | None
    failure_note: str | None
    duration_s: float
    disassembly_time_s: float  # start -> part released
    pull_time_s: float  # pull start -> part released
    mount_force_limit_N: float
    mount_torque_limit_Nm: float
    peak_mount_force_disassembly_N: float
    peak_mount_force_fixation_N: float
    peak_mount_torque_disassembly_Nm: float
    peak_mount_torque_fixation_Nm: float
    peak_pull_force_disassembly_N: float  # during the pull phase
    peak_hook_force_N: float
    deviation_max: float
    deviation_final: float
    deviation_mean: float  # mean over the scaled time
    deviation_scaled: list[float]  # on metrics.scaled_time_axis()
    marker_frames: int = 0
    marker_detection_rate: float = math.nan
    marker_deviation_max: float = math.nan
    marker_deviation_final: float = math.nan
    marker_truth_deviation_max: float = math.nan  # truth of the same (marker) frame
    marker_deviation_error_rms: float = math.nan
    marker_deviation_error_max: float = math.nan
    marker_position_error_rms_m: float = math.nan
    marker_angle_error_rms_rad: float = math.nan
    marker_deviation_scaled: list[float] = field(default_factory=list)
    marker_truth_deviation_scaled: list[float] = field(default_factory=list)
    wall_time_s: float = math.nan
    transitions: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    perturbation: dict[str, Any] | None = None  # the drawn PhysicsVariation; None: nominal
    assembly: str = BUILTIN_NAME  # the assembly's name
    assembly_file: str | None = None  # None: the built-in unit
    # the release force: the pull against the hooks and the part's weight along the
    # affordance's direction, measured in the simulation (peak) and predicted by the
    # affordance's quasi-static pull (`teleop.build`, `affordance.directions`)
    peak_release_force_N: float = math.nan
    predicted_release_force_N: float = math.nan
    # swings of more than 5 N of the pulling arm's mount force after the release
    # (metrics.count_oscillations); nan when the part never came off
    post_release_oscillations: float = math.nan

    SERIES: ClassVar[tuple[str, ...]] = (
        "deviation_scaled",
        "marker_deviation_scaled",
        "marker_truth_deviation_scaled",
    )
    NESTED: ClassVar[tuple[str, ...]] = ("transitions", "notes", "perturbation")

    def row(self) -> dict[str, Any]:
        """The scalar fields (one CSV row), the drawn physics flattened as perturb.* columns."""
        d = asdict(self)
        for k in (*self.SERIES, *self.NESTED):
            d.pop(k)
        for k, v in (self.perturbation or {}).items():
            if k == "mass_scale":
                for part, f in v:
                    d[f"perturb.mass_scale.{part}"] = f
            elif k == "housing_offset":
                for name, x in zip(("dx_m", "dy_m", "yaw_rad"), v, strict=True):
                    d[f"perturb.housing_offset.{name}"] = x
            else:
                d[f"perturb.{k}"] = v
        return d


def run_trial(spec: TrialSpec) -> TrialRecord:
    """Run one trial to its end (success, failure or timeout)."""
    wall0 = time.perf_counter()
    try:
        rec = _run(spec)
    except Exception as e:  # a crashed trial is a result to report, not the end of a run
        rec = _error_record(spec, e)
    rec.wall_time_s = time.perf_counter() - wall0
    return rec


@lru_cache(maxsize=8)
def _assembly(path: str | None) -> Assembly:
    """One load per file and worker process (its meshes, collision boxes and affordances
    are then reused by every trial on it)."""
    return load_assembly_or_builtin(path)


def _run(spec: TrialSpec) -> TrialRecord:
    from unsnap.teleop.build import build_session

    asm = _assembly(spec.assembly)
    cfg = spec.method.session_config(timeout=spec.timeout, monitors=spec.monitors)
    variation = None
    if spec.perturb:
        from unsnap.experiments.perturb import draw_variation

        variation = draw_variation(spec.seed, list(asm.parts))
    session = build_session(cfg, seed=spec.seed, variation=variation, assembly=asm)
    cfg = session.config
    rig, rig_note = None, None
    if spec.fiducial is not None:
        fid = spec.fiducial
        if spec.assembly is not None:
            fid = replace(fid, body=cfg.fixation_part)
        try:
            rig = FiducialRig(session.cell, fid)
        except ConfigError as e:
            if spec.assembly is None:
                raise
            rig_note = f"no fiducial marker on {cfg.fixation_part}: {e}"
    observations = []
    try:
        if rig is not None:
            period = rig.config.period
            observations.append(rig.observe(session.t))
            next_t = [period]

            def observe(tick: Any) -> None:
                # the marker sees the cell after the tick's step: stamped with that time
                if session.t >= next_t[0] - 1e-9:
                    observations.append(rig.observe(session.t))
                    next_t[0] += period

            session.subscribe(observe)
        after = session.subscribe(_AfterRelease(cfg.disassembly_arm))
        result = session.run()
        if rig is not None and observations[-1].t < result.duration - 1e-9:
            observations.append(rig.observe(session.t))
    finally:
        if rig is not None:
            rig.close()

    duration = float(result.duration)
    dev_t, dev = np.asarray(result.deviation_t), np.asarray(result.deviation)
    if dev.size and duration > 0:
        _, scaled = scale_to_duration(dev_t, dev, duration=duration)
    else:
        scaled = np.array([])
    released = result.phase_log.time_of(Phase.RELEASED)
    pull = result.phase_log.time_of(Phase.PULL)
    dis, fix = cfg.disassembly_arm, cfg.fixation_arm
    failure = result.failure
    note = None
    if failure is not None and result.phase_log.transitions:
        note = result.phase_log.transitions[-1].note
    rec = TrialRecord(
        method=cfg.method,
        seed=spec.seed,
        dual_arm=cfg.dual_arm,
        affordance=cfg.affordance,
        hybrid=cfg.hybrid,
        success=bool(result.success),
        failure=None if failure is None else failure.name.lower(),
        failure_reason=None if failure is None else failure.value,
        failure_note=note,
        duration_s=duration,
        disassembly_time_s=float(result.disassembly_time),
        pull_time_s=(released - pull) if (released is not None and pull is not None) else math.nan,
        mount_force_limit_N=cfg.monitors.mount_force_limit,
        mount_torque_limit_Nm=cfg.monitors.mount_torque_limit,
        peak_mount_force_disassembly_N=float(result.peak_mount_force.get(dis, math.nan)),
        peak_mount_force_fixation_N=(
            float(result.peak_mount_force.get(fix, math.nan)) if cfg.dual_arm else math.nan
        ),
        peak_mount_torque_disassembly_Nm=float(result.peak_mount_torque.get(dis, math.nan)),
        peak_mount_torque_fixation_Nm=(
            float(result.peak_mount_torque.get(fix, math.nan)) if cfg.dual_arm else math.nan
        ),
        peak_pull_force_disassembly_N=float(
            result.peak_force_by_phase.get(f"{dis}/{Phase.PULL.value}", math.nan)
        ),
        peak_hook_force_N=float(result.peak_hook_force),
        deviation_max=float(dev.max()) if dev.size else math.nan,
        deviation_final=float(dev[-1]) if dev.size else math.nan,
        deviation_mean=float(np.mean(scaled)) if scaled.size else math.nan,
        deviation_scaled=[float(v) for v in scaled],
        transitions=result.summary()["transitions"],
        notes=list(result.notes) + ([rig_note] if rig_note else []),
        perturbation=None if variation is None else variation.as_dict(),
        assembly=asm.name,
        assembly_file=spec.assembly,
        peak_release_force_N=float(result.peak_release_force),
        predicted_release_force_N=float(session.affordances[cfg.target_part].peak_force),
    )
    if released is not None:
        n = max(1, round(OSCILLATION_SMOOTHING / session.backend.control_period))
        rec.post_release_oscillations = float(count_oscillations(after.forces, smooth=n))
    if observations:
        _marker_metrics(rec, observations, duration)
    return rec


class _AfterRelease:
    """A Tick subscriber: per tick from the release on, the arm's mount force [N] as the
    monitors took it (the physical load at the mount, less the gripper's weight)."""

    def __init__(self, arm: str):
        self.arm = arm
        self.forces: list[float] = []

    def __call__(self, tick: Any) -> None:
        if tick.phase in (Phase.RELEASED, Phase.DONE):
            self.forces.append(tick.arms[self.arm].mount_force)


def _marker_metrics(rec: TrialRecord, observations: list[Any], duration: float) -> None:
    """Marker-based deviation (relative to the first frame the marker was seen in), the
    true deviation of the same marker frame from the same frame on, and their difference."""
    a = observation_arrays(observations)
    det = a["detected"]
    rec.marker_frames = len(observations)
    rec.marker_detection_rate = float(det.mean())
    if not det.any():
        return
    i0 = int(np.flatnonzero(det)[0])
    t = a["t"][det]
    est = deviation_series(a["p_est"][i0], a["q_est"][i0], a["p_est"][det], a["q_est"][det])
    tru = deviation_series(a["p_true"][i0], a["q_true"][i0], a["p_true"][det], a["q_true"][det])
    err = est - tru
    rec.marker_deviation_max = float(est.max())
    rec.marker_deviation_final = float(est[-1])
    rec.marker_truth_deviation_max = float(tru.max())
    rec.marker_deviation_error_rms = float(np.sqrt(np.mean(err**2)))
    rec.marker_deviation_error_max = float(np.abs(err).max())
    dp = np.linalg.norm(a["p_est"][det] - a["p_true"][det], axis=1)
    qd = np.abs(np.sum(a["q_est"][det] * a["q_true"][det], axis=1))
    ang = 2.0 * np.arccos(np.clip(qd, 0.0, 1.0))
    rec.marker_position_error_rms_m = float(np.sqrt(np.mean(dp**2)))
    rec.marker_angle_error_rms_rad = float(np.sqrt(np.mean(ang**2)))
    if duration > 0:
        rec.marker_deviation_scaled = [
            float(v) for v in scale_to_duration(t, est, duration=duration)[1]
        ]
        rec.marker_truth_deviation_scaled = [
            float(v) for v in scale_to_duration(t, tru, duration=duration)[1]
        ]


def _error_record(spec: TrialSpec, e: BaseException) -> TrialRecord:
    m = spec.method
    nan = math.nan
    name = BUILTIN_NAME if spec.assembly is None else Path(spec.assembly).stem
    return TrialRecord(
        method=m.name,
        seed=spec.seed,
        dual_arm=m.dual_arm,
        affordance=m.affordance,
        hybrid=m.hybrid,
        success=False,
        failure=ERROR,
        failure_reason=f"{type(e).__name__}: {e}",
        failure_note=traceback.format_exc(limit=8),
        duration_s=nan,
        disassembly_time_s=nan,
        pull_time_s=nan,
        mount_force_limit_N=nan,
        mount_torque_limit_Nm=nan,
        peak_mount_force_disassembly_N=nan,
        peak_mount_force_fixation_N=nan,
        peak_mount_torque_disassembly_Nm=nan,
        peak_mount_torque_fixation_Nm=nan,
        peak_pull_force_disassembly_N=nan,
        peak_hook_force_N=nan,
        deviation_max=nan,
        deviation_final=nan,
        deviation_mean=nan,
        deviation_scaled=[],
        assembly=name,
        assembly_file=spec.assembly,
    )
