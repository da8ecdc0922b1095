"""Admittance closed through the wrist F/T sensor on the position-servoed arm, holding a
grasped 1.5 kg plate (40 x 150 x 150 mm, reaching 135 mm past the TCP): a 0.1 s push on
the part (15, -10, 10) N and (0.5, 0.5, 0.5) N m, then 1.4 s of watching. Stable = the TCP
has come to rest (< 5 mm/s, < 0.05 rad/s over the last 0.3 s) and the part has not slipped.

Measured in the simulated cell (2026-12, MuJoCo 4.0, 1 ms, defaults K = 2000 N/m, zeta = 1):

- translational virtual mass: stable at 0.3 kg, a sustained ~0.07 m/s oscillation at
  0.25 kg and below. The boundary follows the virtual damping D = 2 zeta sqrt(K M): about
  45-50 N s/m (K = 1000 N/m loses it between M = 0.5 and 0.3 kg; zeta = 0.7 between 1.0
  and 0.5 kg). The default M = 10 kg (D = 283 N s/m) is 33x the lightest stable mass
  and 5.8x its damping.
- rotation: stable down to 0.001 kg m^2 (the lightest tried) at zeta 0.7 and 1; the default
  1 kg m^2 is far from any boundary found.
- documented range, all stable with the production safety limits: K 1000-5000 N/m,
  zeta 0.7-1.5, M 3-30 kg, part 1.5-3 kg (the corners are tested below).

The lightest-setting scan runs with the Cartesian limiter made transparent, so that the
stability shown is the admittance loop's own and does not rest on the limiter saturating.
"""

from __future__ import annotations

import pytest

from tests.control.sim_loop import hold_and_disturb
from unsnap.control.admittance import AdmittanceConfig
from unsnap.control.arm_controller import ArmControllerConfig
from unsnap.control.cartesian_limiter import CartesianLimits
from unsnap.control.defaults import DEFAULT_DAMPING_RATIO, DEFAULT_MASS, DEFAULT_STIFFNESS
from unsnap.control.safety import SafetyConfig

LIGHTEST_STABLE_MASS = 0.3  # [kg] at the default K and zeta (see the module docstring)
UNSTABLE_MASS = 0.15  # [kg] clearly past the boundary
MARGIN = 10.0  # the default mass must be at least this many times the lightest stable one

TRANSPARENT = SafetyConfig(
    limits=CartesianLimits(
        linear_speed=5.0, linear_acceleration=100.0, angular_speed=20.0, angular_acceleration=500.0
    )
)


def _adm(mass_t, *, k=DEFAULT_STIFFNESS[0], zeta=DEFAULT_DAMPING_RATIO):
    return AdmittanceConfig.from_stiffness(
        stiffness=(k, DEFAULT_STIFFNESS[1]), damping_ratio=zeta, mass=(mass_t, DEFAULT_MASS[1])
    )


def test_defaults_are_stable_holding_a_part():
    r = hold_and_disturb(ArmControllerConfig())
    assert r.stable, r
    assert r.peak_correction > 2e-3 and r.peak_rotation > 5e-4  # the push did move it


def test_lightest_stable_setting_and_the_margin_of_the_defaults():
    light = hold_and_disturb(
        ArmControllerConfig(admittance=_adm(LIGHTEST_STABLE_MASS), safety=TRANSPARENT)
    )
    assert light.stable, light
    lighter = hold_and_disturb(
        ArmControllerConfig(admittance=_adm(UNSTABLE_MASS), safety=TRANSPARENT)
    )
    assert not lighter.stable, "the boundary moved: re-measure and update the docstring"
    assert lighter.late_speed > 0.02  # a sustained oscillation, not a slow settle
    assert DEFAULT_MASS[0] >= MARGIN * LIGHTEST_STABLE_MASS


@pytest.mark.parametrize(
    "k,zeta,mass,part",
    [
        (1000.0, 0.7, 3.0, 3.0),
        (5000.0, 0.7, 3.0, 1.5),
        (1000.0, 1.5, 30.0, 1.5),
        (5000.0, 1.5, 30.0, 3.0),
    ],
)
def test_documented_range_around_the_defaults_is_stable(k, zeta, mass, part):
    r = hold_and_disturb(ArmControllerConfig(admittance=_adm(mass, k=k, zeta=zeta)), part_mass=part)
    assert r.stable, r
