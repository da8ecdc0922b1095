"""Impedance that tunes itself: the pulling arm's admittance gains chosen from what the
affordance predicts and what the wrist measures in the first millimetres of the pull.

Inputs (`ImpedanceTuner.start`): the release direction u (unit, world), the affordance's
predicted release force F_r [N] (nan: unknown) and the mount's rating F_m [N]; then per tick
(`update`) the external force at the TCP [N] and the commanded TCP position [m].

Task frame. The translational axes of the filter are (u, n1, n2), n1 and n2 across the
release direction (`release_frame`); rotations stay on the world axes with the base gains.

Closed forms (per translational task axis i; k_i the environment's stiffness estimate):

    budget      F_B = min(mount_fraction * F_m, release_factor * F_r)
    stiffness   K_u = clip(F_B / lead, K_lo, K_hi)        soft along: the virtual spring
                                                          alone reaches F_B only at a hand
                                                          lead of `lead`
                K_n = clip(across_ratio * K_u, K_lo, K_hi) across (ratio >= 1)
    mass        M_i = clip((K_i + k_i) / (2 pi f_c)^2, M_lo, M_hi)
    damping     D_i = 2 zeta_c sqrt((K_i + k_i) M_i)

In contact the correction sees the environment in parallel with the virtual spring,
M x'' + D x' + (K + k) x = ..., so (K + k, M, D) set the loop's frequency (at most f_c) and
damping ratio (zeta_c, critically damped by default); after the release (k -> 0) the same
D gives zeta = zeta_c sqrt((K + k) / K) > zeta_c: the release transient does not ring.

Estimate. Until the command has moved `probe_distance` along u (or the resisting force
reached half the budget), the tuner keeps the base gains and collects (displacement,
resisting force) along u and across it; the stiffness is the least-squares slope, clipped
to `stiffness_range`; across, with too little lateral motion to identify a slope, it falls
back to the along estimate.

Passivity. For constant gains with M, D > 0 and K >= 0 the zero-order-hold filter satisfies
H[k+1] - H[k] <= F[k] . (x[k+1] - x[k]), H = 1/2 v'Mv + 1/2 x'Kx (F is constant over the
step, so the port's energy is exactly F dx, and the damper only dissipates); its
eigenvalues lie inside the unit circle. A gain change at fixed (x, v) changes H by
dH = 1/2 dK x^2 + 1/2 dM v^2; an energy tank pays for every increase, and a change the
tank cannot pay is not made that tick (decreases always are, their energy goes into the
tank). The tank is filled by exactly what the filter dissipated over the last step,
F . dx - dH (the shaped force, as the filter saw it), and is capped at `tank_max` (the
excess is dissipated). So H + tank never exceeds its start plus the port's input
sum F . dx. Each gain also changes by at most a factor exp(rate dt) per step.

Bad input (a non-finite force or position) holds the gains where they are and says so in
the output; bad configuration raises `ConfigError` naming the field and its range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from unsnap.control.admittance import AdmittanceConfig, shape_wrench
from unsnap.control.input_check import finite_vector
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import F64


@dataclass(frozen=True)
class TunerConfig:
    """mount_fraction, release_factor: the force budget's two bounds (see the module);
    lead [m]: hand lead at which the along spring reaches the budget; across_ratio: K
    across / K along (>= 1: stiffer across); contact_frequency [Hz], contact_damping_ratio:
    the loop in contact; probe_distance [m]; prior_stiffness [N/m]: the environment before
    the estimate; stiffness_range, gain ranges (K [N/m], M [kg]); rate [1/s]: the largest
    |d ln gain / dt|; tank_initial, tank_max [J]: the energy tank."""

    mount_fraction: float = 0.6
    release_factor: float = 1.5
    lead: float = 0.045
    # K across = K along: 2 (stiffer across) turned the cover in the fingers in 2 of 20
    # perturbed trials (the appliance stands up to 10 mm / 5 deg off the pose the arrows
    # assume, and a stiff lateral spring pushes the part against that error); see
    # docs/reproduction.md, "Autotuned impedance"
    across_ratio: float = 1.0
    contact_frequency: float = 6.0
    contact_damping_ratio: float = 1.0
    probe_distance: float = 0.003
    prior_stiffness: float = 2.0e4
    stiffness_range: tuple[float, float] = (1.0e3, 1.0e5)
    stiffness_gain_range: tuple[float, float] = (300.0, 8000.0)
    mass_range: tuple[float, float] = (5.0, 100.0)
    rate: float = 4.0
    tank_initial: float = 0.5
    tank_max: float = 2.0

    def __post_init__(self) -> None:
        r = check_range
        r(self.mount_fraction, field="tuner.mount_fraction", low=0.0, low_inclusive=False, high=1.0)
        r(self.release_factor, field="tuner.release_factor", low=1.0, high=10.0)
        r(self.lead, field="tuner.lead", low=0.0, low_inclusive=False, high=0.5, unit="m")
        r(self.across_ratio, field="tuner.across_ratio", low=1.0, high=100.0)
        r(self.contact_frequency, field="tuner.contact_frequency", low=0.1, high=50.0, unit="Hz")
        r(self.contact_damping_ratio, field="tuner.contact_damping_ratio", low=0.5, high=10.0)
        r(self.probe_distance, field="tuner.probe_distance", low=1e-4, high=0.05, unit="m")
        r(self.rate, field="tuner.rate", low=0.0, low_inclusive=False, high=1000.0, unit="1/s")
        r(self.tank_initial, field="tuner.tank_initial", low=0.0, high=self.tank_max, unit="J")
        r(self.tank_max, field="tuner.tank_max", low=0.0, low_inclusive=False, unit="J")
        for name, unit in (
            ("stiffness_range", "N/m"),
            ("stiffness_gain_range", "N/m"),
            ("mass_range", "kg"),
        ):
            lo, hi = getattr(self, name)
            r(lo, field=f"tuner.{name}[0]", low=0.0, low_inclusive=False, unit=unit)
            r(hi, field=f"tuner.{name}[1]", low=lo, unit=unit)
        r(
            self.prior_stiffness,
            field="tuner.prior_stiffness",
            low=self.stiffness_range[0],
            high=self.stiffness_range[1],
            unit="N/m",
        )


@dataclass(frozen=True)
class Gains:
    """Per-axis admittance gains in the task frame (along, across, across, rx, ry, rz):
    mass (6,) [kg, kg m^2], damping (6,) [N s/m, N m s/rad], stiffness (6,) [N/m, N m/rad]."""

    mass: F64
    damping: F64
    stiffness: F64

    def as_array(self) -> F64:
        """(3, 6): rows mass, damping, stiffness."""
        return np.stack([self.mass, self.damping, self.stiffness])


@dataclass(frozen=True)
class TunerOutput:
    """One tick of the tuner: the gains to use, the task frame R_world_task (3, 3), the
    budget [N], the stiffness estimates (along, across) [N/m], whether they are measured
    yet, the tank [J], and whether this tick's input was refused (gains held)."""

    gains: Gains
    frame: F64
    budget: float
    stiffness_estimate: tuple[float, float]
    estimated: bool
    tank: float
    held: bool = False


def force_budget(mount_rating: float, release_force: float, config: TunerConfig) -> float:
    """F_B = min(mount_fraction F_m, release_factor F_r) [N]; F_r nan: the mount bound."""
    check_range(mount_rating, field="mount_rating", low=0.0, low_inclusive=False, unit="N")
    mount = config.mount_fraction * float(mount_rating)
    if math.isnan(release_force):
        return mount
    check_range(release_force, field="release_force", low=0.0, low_inclusive=False, unit="N")
    return min(mount, config.release_factor * float(release_force))


def release_frame(direction: ArrayLike) -> F64:
    """R_world_task (3, 3): columns u (the unit release direction), n1, n2 (across it, n1
    as horizontal as u allows), right-handed."""
    u = np.asarray(direction, dtype=float).reshape(-1)
    if u.shape != (3,) or not np.all(np.isfinite(u)) or np.linalg.norm(u) < 1e-9:
        raise ConfigError(f"needs a finite non-zero 3-vector, got {direction!r}", field="direction")
    u = u / np.linalg.norm(u)
    z = np.array([0.0, 0.0, 1.0])
    n1 = np.cross(z, u)
    if np.linalg.norm(n1) < 1e-6:  # vertical pull: any horizontal axis
        n1 = np.cross(np.array([1.0, 0.0, 0.0]), u)
    n1 /= np.linalg.norm(n1)
    n2 = np.cross(u, n1)
    return np.column_stack([u, n1, n2])


def target_gains(
    *,
    budget: float,
    stiffness_along: float,
    stiffness_across: float,
    base: AdmittanceConfig,
    config: TunerConfig,
) -> Gains:
    """The closed forms of the module docstring: (M, D, K) per task axis; rotations keep
    the base configuration's gains."""
    c = config
    klo, khi = c.stiffness_gain_range
    mlo, mhi = c.mass_range
    K_u = min(max(budget / c.lead, klo), khi)
    K_n = min(max(c.across_ratio * K_u, klo), khi)
    K = np.array([K_u, K_n, K_n])
    k_env = np.array([stiffness_along, stiffness_across, stiffness_across])
    w2 = (2.0 * math.pi * c.contact_frequency) ** 2
    M = np.clip((K + k_env) / w2, mlo, mhi)
    D = 2.0 * c.contact_damping_ratio * np.sqrt((K + k_env) * M)
    return Gains(
        mass=np.concatenate([M, base.mass[3:]]),
        damping=np.concatenate([D, base.damping[3:]]),
        stiffness=np.concatenate([K, base.stiffness[3:]]),
    )


def gain_range(base: AdmittanceConfig, config: TunerConfig) -> tuple[Gains, Gains]:
    """(lowest, highest) gains the tuner can output per axis: the corners of the closed
    forms over every budget and estimate, and the base gains it starts from."""
    c = config
    klo, khi = c.stiffness_gain_range
    elo, ehi = c.stiffness_range
    lo_k, hi_k = np.array([klo] * 3), np.array([khi] * 3)
    w2 = (2.0 * math.pi * c.contact_frequency) ** 2
    mlo = np.clip((lo_k + elo) / w2, *c.mass_range)
    mhi = np.clip((hi_k + ehi) / w2, *c.mass_range)
    dlo = 2.0 * c.contact_damping_ratio * np.sqrt((lo_k + elo) * mlo)
    dhi = 2.0 * c.contact_damping_ratio * np.sqrt((hi_k + ehi) * mhi)
    b = base
    low = Gains(
        np.concatenate([np.minimum(mlo, b.mass[:3]), b.mass[3:]]),
        np.concatenate([np.minimum(dlo, b.damping[:3]), b.damping[3:]]),
        np.concatenate([np.minimum(lo_k, b.stiffness[:3]), b.stiffness[3:]]),
    )
    high = Gains(
        np.concatenate([np.maximum(mhi, b.mass[:3]), b.mass[3:]]),
        np.concatenate([np.maximum(dhi, b.damping[:3]), b.damping[3:]]),
        np.concatenate([np.maximum(hi_k, b.stiffness[:3]), b.stiffness[3:]]),
    )
    return low, high


class StiffnessProbe:
    """Least-squares environment stiffness along u and across it from (commanded
    displacement [m], resisting force [N]) pairs in the task frame."""

    def __init__(self) -> None:
        self._s: list[float] = []
        self._f: list[float] = []
        self._lat2 = 0.0  # sum |s_perp|^2 [m^2]
        self._lat_fs = 0.0  # sum f_perp . s_perp [N m]

    def add(self, s_task: F64, f_task: F64) -> None:
        """s_task (3,) [m]: displacement of the command since the pull began; f_task (3,)
        [N]: the external force (the environment pushes back: -f along s)."""
        self._s.append(float(s_task[0]))
        self._f.append(-float(f_task[0]))
        self._lat2 += float(s_task[1] ** 2 + s_task[2] ** 2)
        self._lat_fs += -float(f_task[1] * s_task[1] + f_task[2] * s_task[2])

    @property
    def n(self) -> int:
        return len(self._s)

    def along(self, min_spread: float = 2.5e-4) -> float:
        """Slope of force on displacement along u [N/m]; nan when the displacements span
        less than `min_spread` [m] (nothing to fit)."""
        if self.n < 3:
            return math.nan
        s, f = np.array(self._s), np.array(self._f)
        ds = s - s.mean()
        if float(np.ptp(s)) < min_spread:
            return math.nan
        return float(ds @ (f - f.mean()) / (ds @ ds))

    def across(self, min_spread: float = 2.5e-4) -> float:
        """Lateral stiffness [N/m] through the origin; nan with too little lateral motion."""
        if self._lat2 < self.n * min_spread**2 or self.n < 3:
            return math.nan
        return self._lat_fs / self._lat2


class ImpedanceTuner:
    """Chooses the pulling arm's admittance gains (see the module docstring). `start` arms
    it for one pull; `update` every control step returns the gains to use."""

    def __init__(self, config: TunerConfig, base: AdmittanceConfig, dt: float):
        self.config = config
        self.base = base
        self.dt = check_range(dt, field="dt", low=0.0, low_inclusive=False, high=1.0, unit="s")
        self.active = False
        self.frame = np.eye(3)
        self.budget = math.nan
        self.estimate = (config.prior_stiffness, config.prior_stiffness)
        self.estimated = False
        self.tank = config.tank_initial
        self.gains = Gains(base.mass.copy(), base.damping.copy(), base.stiffness.copy())
        self._target = self.gains
        self._probe = StiffnessProbe()
        self._p0: F64 | None = None
        self._prev: tuple[F64, F64, F64] | None = None  # x, v (3,), shaped force (3,)

    def start(self, *, direction: ArrayLike, release_force: float, mount_rating: float) -> None:
        """Arm for a pull along `direction` (3,) against a predicted release force [N] (nan:
        unknown) with a mount rated `mount_rating` [N]. Gains start at the base gains."""
        frame = release_frame(direction)
        budget = force_budget(mount_rating, release_force, self.config)
        c = self.config
        self.frame = frame
        self.budget = budget
        self.estimate = (c.prior_stiffness, c.prior_stiffness)
        self.estimated = False
        self.tank = c.tank_initial
        b = self.base
        self.gains = Gains(b.mass.copy(), b.damping.copy(), b.stiffness.copy())
        self._target = self.gains
        self._probe = StiffnessProbe()
        self._p0 = None
        self._prev = None
        self.active = True

    @property
    def target(self) -> Gains:
        """The gains the tuner moves toward (the base gains until the probe ends)."""
        return self._target

    def stop(self) -> None:
        self.active = False
        self._prev = None

    def energy(self, x: ArrayLike, v: ArrayLike) -> float:
        """H = 1/2 v'Mv + 1/2 x'Kx [J] of the translational task axes at the current gains
        (x, v (6,) or (3,) in the task frame)."""
        xa, va = np.asarray(x, dtype=float)[:3], np.asarray(v, dtype=float)[:3]
        g = self.gains
        return 0.5 * float(np.sum(g.mass[:3] * va * va) + np.sum(g.stiffness[:3] * xa * xa))

    def output(self, held: bool = False) -> TunerOutput:
        return TunerOutput(
            self.gains, self.frame, self.budget, self.estimate, self.estimated, self.tank, held
        )

    def update(self, force_world: ArrayLike, p_cmd_world: ArrayLike, x: F64, v: F64) -> TunerOutput:
        """One step: force_world (3,) [N] external force at the TCP; p_cmd_world (3,) [m]
        the commanded TCP position; x, v (6,) the filter's state in the task frame (for the
        energy of a gain change). Non-finite input: the gains are held."""
        if not self.active:
            raise ConfigError("call start(...) before update", field="tuner")
        if not (finite_vector(force_world, 3) and finite_vector(p_cmd_world, 3)):
            return self.output(held=True)
        if not (finite_vector(x, 6) and finite_vector(v, 6)):
            return self.output(held=True)
        R = self.frame
        p = np.asarray(p_cmd_world, dtype=float)
        if self._p0 is None:
            self._p0 = p.copy()
        f_task = R.T @ np.asarray(force_world, dtype=float)
        x = np.asarray(x, dtype=float)
        v = np.asarray(v, dtype=float)
        if self._prev is not None:
            # What the filter dissipated over the last step (ZOH: the port gave exactly
            # F . dx; the rest of the energy change is the damper's).
            xp, vp, fp = self._prev
            dissipated = float(fp @ (x[:3] - xp)) - (self.energy(x, v) - self.energy(xp, vp))
            self.tank = min(self.config.tank_max, self.tank + max(dissipated, 0.0))
        if not self.estimated:
            s_task = R.T @ (p - self._p0)
            self._probe.add(s_task, f_task)
            resisting = -float(f_task[0])
            if s_task[0] >= self.config.probe_distance or resisting >= 0.5 * self.budget:
                self._finish_probe()
        self._approach(x, v)
        shaped = shape_wrench(np.concatenate([f_task, np.zeros(3)]), self.base)[:3]
        self._prev = (x[:3].copy(), v[:3].copy(), shaped)
        return self.output()

    def _finish_probe(self) -> None:
        c = self.config
        lo, hi = c.stiffness_range
        k_u = self._probe.along()
        if not math.isfinite(k_u):
            k_u = c.prior_stiffness
        k_n = self._probe.across()
        if not math.isfinite(k_n):
            k_n = k_u
        self.estimate = (min(max(k_u, lo), hi), min(max(k_n, lo), hi))
        self.estimated = True
        self._target = target_gains(
            budget=self.budget,
            stiffness_along=self.estimate[0],
            stiffness_across=self.estimate[1],
            base=self.base,
            config=c,
        )

    def _approach(self, x: F64, v: F64) -> None:
        """Move the gains toward the target by at most exp(rate dt) per step; pay each
        increase of stored energy from the tank, or skip that gain's increase this step."""
        step = self.config.rate * self.dt
        g, t = self.gains, self._target

        def toward(cur: F64, tgt: F64) -> F64:
            lr = np.log(tgt / cur)
            return np.where(np.abs(lr) <= step, tgt, cur * np.exp(np.clip(lr, -step, step)))

        M = toward(g.mass, t.mass)
        D = toward(g.damping, t.damping)
        K = g.stiffness.copy()
        pos = g.stiffness > 0
        K[pos] = toward(g.stiffness[pos], np.maximum(t.stiffness[pos], 1e-12))
        dE_k = 0.5 * (K - g.stiffness) * x * x
        dE_m = 0.5 * (M - g.mass) * v * v
        need = float(np.sum(np.maximum(dE_k, 0.0)) + np.sum(np.maximum(dE_m, 0.0)))
        if need > self.tank:
            # Only the changes that release energy this step.
            K = np.where(dE_k > 0.0, g.stiffness, K)
            M = np.where(dE_m > 0.0, g.mass, M)
            dE_k = 0.5 * (K - g.stiffness) * x * x
            dE_m = 0.5 * (M - g.mass) * v * v
        if (
            np.array_equal(M, g.mass)
            and np.array_equal(D, g.damping)
            and np.array_equal(K, g.stiffness)
        ):
            return
        self.tank = min(self.config.tank_max, self.tank - float(np.sum(dE_k) + np.sum(dE_m)))
        self.gains = Gains(M, D, K)
