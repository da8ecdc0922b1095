"""The physics robustness sweep: each trial's cell drawn from documented ranges.

A result that holds only at the nominal parameters would not hold on a real cell, where
friction, masses, the hooks' moulding and where the unit stands all differ from the model.
`draw_variation(seed)` draws one `PhysicsVariation` per trial from its seed, independently
of the operator's and the sensors' random streams (so a perturbed trial meets the same
operator as the unperturbed trial of the same seed). The ranges, and why:

- table friction 0.5 x [0.7, 1.3]: sheet steel on a painted or wooden bench, dry;
- finger-pad friction x [0.7, 1.3]: worn or dusty rubber pads against clean ones;
- part masses (and inertias) x [0.8, 1.2]: a unit with or without its fan and compressor
  mass, a thicker or thinner cover moulding;
- snap-fit beam stiffness x [0.8, 1.2] (Young's modulus of the grade, temperature) and
  undercut x [0.8, 1.2] (moulding tolerance, wear);
- the force the grippers deliver x [0.8, 1.2] of their setting (never above the Hand-E's
  130 N: the sim clips there): the Hand-E's force is a motor-current limit, and what its
  pads press with varies with speed, temperature and wear;
- the appliance's start pose: +-10 mm in x and y and +-5 deg of yaw on the table;
- wrist F/T noise x [1, 2].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from unsnap.robots.sim.variation import PhysicsVariation

STREAM = 0x9E57  # the perturbation's own random stream, apart from the operator's


@dataclass(frozen=True)
class PerturbationRanges:
    """Closed ranges (low, high) each value is drawn from, uniformly (see the module)."""

    table_friction: tuple[float, float] = (0.5 * 0.7, 0.5 * 1.3)
    finger_friction_scale: tuple[float, float] = (0.7, 1.3)
    mass_scale: tuple[float, float] = (0.8, 1.2)
    beam_stiffness_scale: tuple[float, float] = (0.8, 1.2)
    undercut_scale: tuple[float, float] = (0.8, 1.2)
    grip_force_scale: tuple[float, float] = (0.8, 1.2)
    offset_xy: float = 0.010  # [m] +- in x and in y
    offset_yaw: float = math.radians(5.0)  # [rad] +-
    ft_noise_scale: tuple[float, float] = (1.0, 2.0)


def draw_variation(
    seed: int, parts: Sequence[str], ranges: PerturbationRanges | None = None
) -> PhysicsVariation:
    """The cell of trial `seed`, each of `parts` with its own mass factor: the same seed
    and parts always give the same values."""
    r = ranges or PerturbationRanges()
    rng = np.random.default_rng([STREAM, seed])

    def u(lo_hi: tuple[float, float]) -> float:
        return float(rng.uniform(*lo_hi))

    return PhysicsVariation(
        table_friction=u(r.table_friction),
        finger_friction_scale=u(r.finger_friction_scale),
        mass_scale=tuple((p, u(r.mass_scale)) for p in parts),
        beam_stiffness_scale=u(r.beam_stiffness_scale),
        undercut_scale=u(r.undercut_scale),
        grip_force_scale=u(r.grip_force_scale),
        housing_offset=(
            u((-r.offset_xy, r.offset_xy)),
            u((-r.offset_xy, r.offset_xy)),
            u((-r.offset_yaw, r.offset_yaw)),
        ),
        ft_noise_scale=u(r.ft_noise_scale),
    )
