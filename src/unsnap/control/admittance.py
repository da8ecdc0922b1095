"""The admittance filter of the hybrid controller: M x'' + D x' + K x = F per axis.

The state is a 6-vector correction x = (translation [m], rotation vector [rad]) driven by
the external wrench F = (force [N], torque [N m]) in the world frame. The reference pose is
x_ref = x_hat (+) x: translation added, rotation applied on the left in the world frame
(`apply_correction`).

Discretisation. Per axis the state s = (x, v) obeys s' = A s + B F with
A = [[0, 1], [-K/M, -D/M]], B = [0, 1/M]. Holding F constant over a step (zero-order hold):

    s[k+1] = Ad s[k] + Bd F[k],   [[Ad, Bd], [0, 1]] = expm([[A, B], [0, 0]] dt)

which is exact at the samples for piecewise-constant forces and, because the eigenvalues
of Ad are exp(lambda_i dt) with Re(lambda_i) < 0, stable for every M, D > 0, K >= 0 at any
dt. The alternative `IMPLICIT_EULER` (backward Euler: (I - dt A) s[k+1] = s[k] + dt B F[k])
is also unconditionally stable but adds numerical damping; explicit Euler, by contrast,
diverges as soon as dt exceeds 2 zeta / omega_n (see tests/control/test_admittance.py).

Input shaping (`shape_wrench`): the force and the torque are each passed through a
continuous (soft) deadband on their norm, then saturated in norm:
out = F / |F| * min(max(|F| - deadband, 0), saturation). Direction is preserved, so the
shaping does not depend on the world frame's axes.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from enum import StrEnum
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from unsnap.control.compiled import as_c64, compiled
from unsnap.control.config_source import with_source
from unsnap.control.fast_so3 import exp_of, mul, rot_of
from unsnap.errors import ConfigError, check_range
from unsnap.geometry.se3 import F64

AXES = ("x", "y", "z", "rx", "ry", "rz")


class Discretisation(StrEnum):
    """How the continuous filter becomes a per-step update."""

    EXACT = "exact"  # zero-order-hold matrix exponential
    IMPLICIT_EULER = "implicit_euler"  # backward Euler


def _six(value: ArrayLike, *, field: str, low: float, strict: bool) -> F64:
    """A scalar, a (translation, rotation) pair or 6 values -> (6,) array, range-checked."""
    arr = np.atleast_1d(np.asarray(value, dtype=float))
    if arr.shape == (1,):
        arr = np.repeat(arr, 6)
    elif arr.shape == (2,):
        arr = np.repeat(arr, 3)
    elif arr.shape != (6,):
        raise ConfigError(
            f"expected 1, 2 (translation, rotation) or 6 values, got shape {arr.shape}",
            field=field,
        )
    for i, v in enumerate(arr):
        check_range(v, field=f"{field}[{AXES[i]}]", low=low, low_inclusive=not strict)
        if not math.isfinite(v):
            raise ConfigError(f"{v} is not finite", field=f"{field}[{AXES[i]}]")
    return arr


@dataclass(frozen=True)
class AdmittanceConfig:
    """Parameters of the admittance filter, validated on construction.

    mass: (6,) virtual inertia, [kg] for x, y, z and [kg m^2] for the rotations, > 0.
    damping: (6,) [N s/m] and [N m s/rad], > 0.
    stiffness: (6,) [N/m] and [N m/rad], >= 0 (0 = no spring back to the hand target).
    force_deadband, torque_deadband: norm deadband [N], [N m], >= 0.
    force_saturation, torque_saturation: norm saturation after the deadband [N], [N m], > 0.
    discretisation: `Discretisation.EXACT` (default) or `IMPLICIT_EULER`.

    Each of mass, damping, stiffness accepts a scalar (all axes), a pair (translation,
    rotation) or six values. `from_stiffness` builds one from stiffness + damping ratio.
    """

    mass: F64
    damping: F64
    stiffness: F64
    force_deadband: float = 1.0
    torque_deadband: float = 0.1
    force_saturation: float = 80.0
    torque_saturation: float = 8.0
    discretisation: Discretisation = Discretisation.EXACT

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "mass", _six(self.mass, field="mass", low=0.0, strict=True))
        set_(self, "damping", _six(self.damping, field="damping", low=0.0, strict=True))
        set_(self, "stiffness", _six(self.stiffness, field="stiffness", low=0.0, strict=False))
        for name, unit in (("force_deadband", "N"), ("torque_deadband", "N m")):
            set_(self, name, check_range(getattr(self, name), field=name, low=0.0, unit=unit))
        for name, unit in (("force_saturation", "N"), ("torque_saturation", "N m")):
            set_(
                self,
                name,
                check_range(
                    getattr(self, name), field=name, low=0.0, low_inclusive=False, unit=unit
                ),
            )
        try:
            set_(self, "discretisation", Discretisation(self.discretisation))
        except ValueError:
            allowed = ", ".join(d.value for d in Discretisation)
            raise ConfigError(
                f"{self.discretisation!r} is not one of {allowed}", field="discretisation"
            ) from None

    @classmethod
    def from_stiffness(
        cls,
        *,
        stiffness: float | Sequence[float],
        damping_ratio: float | Sequence[float],
        mass: float | Sequence[float],
        **kwargs: Any,
    ) -> AdmittanceConfig:
        """Stiffness K, damping ratio zeta (1 = critical) and mass M -> D = 2 zeta sqrt(K M).

        With K = 0 the damping ratio is undefined; pass raw `damping` to the constructor.
        """
        K = _six(stiffness, field="stiffness", low=0.0, strict=True)
        zeta = _six(damping_ratio, field="damping_ratio", low=0.0, strict=True)
        M = _six(mass, field="mass", low=0.0, strict=True)
        return cls(mass=M, damping=2.0 * zeta * np.sqrt(K * M), stiffness=K, **kwargs)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str | None = None) -> AdmittanceConfig:
        """Build from a mapping (a YAML section). Either mass/damping/stiffness, or
        mass/stiffness/damping_ratio; unknown keys are refused with the allowed ones."""
        allowed = {f.name for f in fields(cls)} | {"damping_ratio"}
        unknown = set(data) - allowed
        if unknown:
            raise ConfigError(
                f"unknown keys {sorted(unknown)}; allowed: {sorted(allowed)}",
                source=source,
                field="admittance",
            )
        try:
            kw = dict(data)
            if "damping_ratio" in kw:
                if "damping" in kw:
                    raise ConfigError("give damping or damping_ratio, not both", field="damping")
                return cls.from_stiffness(**kw)
            return cls(**kw)
        except ConfigError as e:
            raise with_source(e, source) from None
        except TypeError as e:
            raise ConfigError(str(e), source=source, field="admittance") from None

    @property
    def natural_frequency(self) -> F64:
        """(6,) omega_n = sqrt(K / M) [rad/s]."""
        return np.sqrt(self.stiffness / self.mass)

    @property
    def damping_ratio(self) -> F64:
        """(6,) zeta = D / (2 sqrt(K M)); inf where K = 0."""
        with np.errstate(divide="ignore"):
            return self.damping / (2.0 * np.sqrt(self.stiffness * self.mass))


def discretise(
    mass: float, damping: float, stiffness: float, dt: float, method: Discretisation
) -> tuple[F64, F64]:
    """One axis: (Ad (2, 2), Bd (2,)) of s[k+1] = Ad s[k] + Bd F[k], s = (x, v)."""
    A = np.array([[0.0, 1.0], [-stiffness / mass, -damping / mass]])
    B = np.array([0.0, 1.0 / mass])
    if method is Discretisation.EXACT:
        aug = np.zeros((3, 3))
        aug[:2, :2] = A * dt
        aug[:2, 2] = B * dt
        E = scipy.linalg.expm(aug)
        return E[:2, :2], E[:2, 2]
    Ad = np.linalg.inv(np.eye(2) - dt * A)
    return Ad, Ad @ (B * dt)


def shape_wrench(wrench: ArrayLike, config: AdmittanceConfig) -> F64:
    """(6,) -> (6,): soft deadband then norm saturation, separately on force and torque."""
    f = np.array(wrench, dtype=float)
    _shape_into(f, _shape_numbers(config))
    return f


def _shape_numbers(config: AdmittanceConfig) -> tuple[float, float, float, float]:
    return (
        float(config.force_deadband),
        float(config.torque_deadband),
        float(config.force_saturation),
        float(config.torque_saturation),
    )


@compiled
def _shape_into(f: F64, numbers: tuple[float, float, float, float]) -> None:
    """`shape_wrench` in place on f (6,); numbers: the force and torque deadbands, then
    their saturations."""
    fdb, tdb, fsat, tsat = numbers
    fx, fy, fz, tx, ty, tz = f[0], f[1], f[2], f[3], f[4], f[5]
    nf = math.sqrt(fx * fx + fy * fy + fz * fz)
    nt = math.sqrt(tx * tx + ty * ty + tz * tz)
    mf = min(max(nf - fdb, 0.0), fsat)
    mt = min(max(nt - tdb, 0.0), tsat)
    sf = mf / nf if mf > 0.0 else 0.0
    st = mt / nt if mt > 0.0 else 0.0
    f[0], f[1], f[2], f[3], f[4], f[5] = fx * sf, fy * sf, fz * sf, tx * st, ty * st, tz * st


@compiled
def _advance(
    f: F64, shape: bool, numbers: tuple[float, float, float, float], c: F64, x: F64, v: F64
) -> None:
    """One step of the six axes in place: x, v (6,) from the wrench f (6,) (shaped first
    where `shape`, in place) with the per-axis coefficients c (6, 6): rows
    (a11, a12, a21, a22, b1, b2) of s[k+1] = Ad s[k] + Bd F[k]."""
    if shape:
        _shape_into(f, numbers)
    for i in range(6):
        a11, a12, a21, a22, b1, b2 = c[i, 0], c[i, 1], c[i, 2], c[i, 3], c[i, 4], c[i, 5]
        xi, vi, fi = x[i], v[i], f[i]
        x[i] = a11 * xi + a12 * vi + b1 * fi
        v[i] = a21 * xi + a22 * vi + b2 * fi


class AdmittanceFilter:
    """The discretised filter for one arm. `step(wrench)` advances one `dt` and returns x.

    The state (x, v) are (6,) arrays: the correction [m, rad] and its rate [m/s, rad/s].
    The gains may change between steps (`set_gains`, the impedance tuner's), and the
    translational axes may run in a task frame (`set_frame`): K, D, M per axis of that frame.
    """

    def __init__(self, config: AdmittanceConfig, dt: float):
        self.config = config
        self.dt = check_range(dt, field="dt", low=0.0, low_inclusive=False, high=1.0, unit="s")
        self.gains = (config.mass.copy(), config.damping.copy(), config.stiffness.copy())
        # Per axis (a11, a12, a21, a22, b1, b2): the rows of `_advance`'s coefficients.
        self._c = np.array([self._axis(*(float(g[i]) for g in self.gains)) for i in range(6)])
        self._x = np.zeros(6)
        self._v = np.zeros(6)
        # R_world_task of the translational axes (None: the world axes, the state is world)
        self._R: F64 | None = None
        self._numbers = _shape_numbers(config)
        _advance(np.zeros(6), True, self._numbers, self._c, np.zeros(6), np.zeros(6))  # compile
        _correct(np.eye(4), np.zeros(6), np.empty((4, 4)))  # (`apply_correction`'s)

    def _axis(self, m: float, d: float, k: float) -> tuple[float, ...]:
        Ad, Bd = discretise(m, d, k, self.dt, self.config.discretisation)
        return tuple(float(c) for c in (Ad[0, 0], Ad[0, 1], Ad[1, 0], Ad[1, 1], Bd[0], Bd[1]))

    def set_gains(self, mass: ArrayLike, damping: ArrayLike, stiffness: ArrayLike) -> None:
        """New per-axis gains (6,) (in the task frame when one is set), same ranges as
        `AdmittanceConfig`; the state (x, v) is kept. Only changed axes are rediscretised."""
        M = _six(mass, field="mass", low=0.0, strict=True)
        D = _six(damping, field="damping", low=0.0, strict=True)
        K = _six(stiffness, field="stiffness", low=0.0, strict=False)
        m0, d0, k0 = self.gains
        for i in range(6):
            if M[i] != m0[i] or D[i] != d0[i] or K[i] != k0[i]:
                self._c[i] = self._axis(float(M[i]), float(D[i]), float(K[i]))
        self.gains = (M, D, K)

    def set_frame(self, R_world_task: ArrayLike | None) -> None:
        """Run the translational axes in the frame whose columns are R_world_task (3, 3)
        (a rotation; None: the world axes). The state is carried over into the new frame."""
        x, v = self.x, self.v
        if R_world_task is None:
            self._R = None
        else:
            R = np.asarray(R_world_task, dtype=float)
            if R.shape != (3, 3) or not np.allclose(R.T @ R, np.eye(3), atol=1e-9):
                raise ConfigError(f"needs a (3, 3) rotation, got {R!r}", field="frame")
            self._R = R.copy()
            x[:3], v[:3] = R.T @ x[:3], R.T @ v[:3]
        self._x, self._v = x, v

    @property
    def frame(self) -> F64 | None:
        """R_world_task (3, 3) of the translational axes, or None (world axes)."""
        return None if self._R is None else self._R.copy()

    @property
    def state_task(self) -> tuple[F64, F64]:
        """(x, v) (6,) each in the filter's own axes (the task frame when one is set)."""
        return self._x.copy(), self._v.copy()

    @property
    def x(self) -> F64:
        """(6,) the correction [m, rad], world frame."""
        x = self._x.copy()
        if self._R is not None:
            x[:3] = self._R @ x[:3]
        return x

    @property
    def v(self) -> F64:
        """(6,) its rate [m/s, rad/s], world frame."""
        v = self._v.copy()
        if self._R is not None:
            v[:3] = self._R @ v[:3]
        return v

    def reset(self) -> None:
        """Zero correction at rest (entering HYBRID: x_ref = x_hat, no jump)."""
        self._x = np.zeros(6)
        self._v = np.zeros(6)

    def step(self, wrench: ArrayLike, *, shaped: bool = False) -> F64:
        """Advance one step with the external wrench (6,) [N, N m], world frame, about the
        TCP; deadband and saturation are applied unless `shaped` says it already was.
        Returns the new correction x (6,) [m, rad] (a copy)."""
        f = np.array(wrench, dtype=float)  # a copy: the kernel shapes it in place
        if f.shape != (6,):
            raise ValueError(f"wrench must be (6,), got {f.shape}")
        R = self._R
        shape = not shaped
        if R is not None:
            if shape:
                _shape_into(f, self._numbers)
                shape = False
            f[:3] = R.T @ f[:3]
        _advance(f, shape, self._numbers, self._c, self._x, self._v)
        return self._x.copy() if R is None else self.x


def apply_correction(T_world_hat: ArrayLike, x: ArrayLike) -> F64:
    """x_ref = x_hat (+) x: T (4, 4) with the translation x[:3] [m] added and the rotation
    vector x[3:] [rad] applied on the left (about world axes, through the TCP)."""
    Th = as_c64(T_world_hat)
    if Th.shape != (4, 4):
        raise ValueError(f"T_world_hat must be (4, 4), got {Th.shape}")
    xs = as_c64(x)
    if xs.shape != (6,):
        raise ValueError(f"x must be (6,), got {xs.shape}")
    out = np.empty((4, 4))
    _correct(Th, xs, out)
    return out


@compiled
def _correct(Th: F64, x: F64, out: F64) -> None:
    """`apply_correction` into out (4, 4)."""
    for i in range(4):
        for j in range(4):
            out[i, j] = Th[i, j]
    out[0, 3] += x[0]
    out[1, 3] += x[1]
    out[2, 3] += x[2]
    rx, ry, rz = x[3], x[4], x[5]
    if rx != 0.0 or ry != 0.0 or rz != 0.0:
        Rm = mul(exp_of(rx, ry, rz), rot_of(Th))
        for i in range(3):
            for j in range(3):
                out[i, j] = Rm[3 * i + j]
