"""The operator's impedance setting: the pulling arm's admittance parameters as the sliders
give them (`ImpedanceParams`), the range an operator may set (`IMPEDANCE_RANGE`: the closed
loop's tested stable range), and `apply_impedance`, the one way a change reaches a session
(clamped, applied through `Session.set_admittance`, noted, kept as an `ImpedanceChange`),
whether it comes from the local viewer (viz/session_viewer.py) or from the operator
station over the link (teleop/transport/control.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from unsnap.control.defaults import DEFAULT_DAMPING_RATIO, DEFAULT_MASS, DEFAULT_STIFFNESS
from unsnap.errors import check_range


@dataclass(frozen=True)
class ImpedanceParams:
    """Admittance parameters per translational axis and for rotation.

    mass [kg], stiffness [N/m], damping_ratio [-]; rot_inertia [kg m^2], rot_stiffness
    [N m/rad], rot_damping_ratio [-]. Defaults: the controller's (`control.defaults`).
    """

    mass: float = DEFAULT_MASS[0]
    stiffness: float = DEFAULT_STIFFNESS[0]
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    rot_inertia: float = DEFAULT_MASS[1]
    rot_stiffness: float = DEFAULT_STIFFNESS[1]
    rot_damping_ratio: float = DEFAULT_DAMPING_RATIO

    def __post_init__(self) -> None:
        for name in ("mass", "stiffness", "damping_ratio", "rot_inertia", "rot_stiffness"):
            check_range(getattr(self, name), field=name, low=0.0, low_inclusive=False)
        check_range(self.rot_damping_ratio, field="rot_damping_ratio", low=0.0, low_inclusive=False)

    @property
    def damping(self) -> float:
        """D = 2 zeta sqrt(K M) [N s/m]."""
        return 2.0 * self.damping_ratio * math.sqrt(self.stiffness * self.mass)

    @property
    def rot_damping(self) -> float:
        """Rotational D [N m s/rad]."""
        return 2.0 * self.rot_damping_ratio * math.sqrt(self.rot_stiffness * self.rot_inertia)

    @classmethod
    def from_gains(cls, mass: Any, damping: Any, stiffness: Any) -> ImpedanceParams:
        """The parameters of per-axis gains (6,) each (the x and rx axes')."""
        M, D, K = mass, damping, stiffness
        return cls(
            mass=float(M[0]),
            stiffness=float(K[0]),
            damping_ratio=float(D[0] / (2.0 * math.sqrt(K[0] * M[0]))),
            rot_inertia=float(M[3]),
            rot_stiffness=float(K[3]),
            rot_damping_ratio=float(D[3] / (2.0 * math.sqrt(K[3] * M[3]))),
        )


# The range an operator may set, per parameter: (low, high). Translation: the range
# tests/control/test_closed_loop_stability.py documents as stable in the closed loop with
# the production safety limits (K 1000-5000 N/m, zeta 0.7-3, M 3-30 kg). Rotation: that
# test found no boundary down to 0.001 kg m^2 at zeta 0.7 and 1; the bounds here keep
# within a factor 10 of the default rotational inertia and 4 of its stiffness.
IMPEDANCE_RANGE: dict[str, tuple[float, float]] = {
    "mass": (3.0, 30.0),
    "stiffness": (1000.0, 5000.0),
    "damping_ratio": (0.7, 3.0),
    "rot_inertia": (0.1, 5.0),
    "rot_stiffness": (12.5, 200.0),
    "rot_damping_ratio": (0.7, 3.0),
}


def clamp_impedance(params: ImpedanceParams) -> tuple[ImpedanceParams, tuple[str, ...]]:
    """`params` with every value outside `IMPEDANCE_RANGE` moved to the nearest bound, and
    one note per value moved (what was asked, what is applied instead)."""
    notes = []
    out = {}
    for key, (low, high) in IMPEDANCE_RANGE.items():
        v = float(getattr(params, key))
        c = min(high, max(low, v))
        if c != v:
            notes.append(f"{key} {v:g} is outside {low:g}-{high:g}: {c:g} applied instead")
        out[key] = c
    return ImpedanceParams(**out), tuple(notes)


def gains_of(p: ImpedanceParams) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(mass, damping, stiffness), 6 values each, of `p` (the same values on x, y, z)."""
    return (
        (p.mass,) * 3 + (p.rot_inertia,) * 3,
        (p.damping,) * 3 + (p.rot_damping,) * 3,
        (p.stiffness,) * 3 + (p.rot_stiffness,) * 3,
    )


@dataclass(frozen=True)
class ImpedanceChange:
    """One operator change of the admittance: session time t [s], the arm, and the gains
    applied per axis (x, y, z, rx, ry, rz): mass [kg, kg m^2], damping [N s/m, N m s/rad],
    stiffness [N/m, N m/rad]; applied: the parameters they come from (after clamping);
    notes: what was clamped (empty when nothing was)."""

    t: float
    arm: str
    mass: tuple[float, ...]
    damping: tuple[float, ...]
    stiffness: tuple[float, ...]
    applied: ImpedanceParams = ImpedanceParams()
    notes: tuple[str, ...] = ()

    def as_dict(self) -> dict[str, Any]:
        return {
            "t": self.t,
            "arm": self.arm,
            "mass": list(self.mass),
            "damping": list(self.damping),
            "stiffness": list(self.stiffness),
        }


def apply_impedance(session: Any, params: ImpedanceParams) -> ImpedanceChange:
    """Give `session`'s pulling arm the gains of `params`, clamped to `IMPEDANCE_RANGE`
    (never applied outside it), from its next tick on; returns the change (session time,
    arm, gains, what was clamped) for the episode's metadata."""
    arm = session.config.disassembly_arm
    applied, notes = clamp_impedance(params)
    M, D, K = gains_of(applied)
    session.set_admittance(arm, M, D, K)
    return ImpedanceChange(float(session.t), arm, M, D, K, applied, tuple(notes))
