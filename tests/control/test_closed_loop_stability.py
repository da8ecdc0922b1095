"""Admittance closed through the wrist F/T sensor on the position-servoed arm, holding a
grasped 1.5 kg plate (40 x 150 x 150 mm, reaching 135 mm past the TCP): a 0.1 s push on
the part (15, -10, 10) N and (0.5, 0.5, 0.5) N m, then 1.4 s of watching. Stable = the TCP
has come to rest (< 5 mm/s, < 0.05 rad/s over the last 0.3 s) and the part has not slipped.

Measured in the simulated cell (MuJoCo 4.0, 1 ms, K = 2000 N/m, zeta = 1 for the scan:
the boundary is reported for a critically damped filter, the default is zeta = 2; run
with `pytest -s` to print the scan):

- translational virtual mass (zeta = 1): the lightest stable setting is 0.3-0.35 kg, with a sustained
  0.07-0.08 m/s oscillation one step lighter (0.2-0.3 kg). The boundary moved by one scan
  step between sim revisions (the gripper's finger end stops, 47b44c2, and the cell's
  appliance work in progress), which is why the test scans for it instead of fixing it. It
  follows the virtual damping D = 2 zeta sqrt(K M), about 45-53 N s/m: K = 1000 N/m loses
  it between M = 1.0 and 0.6 kg, zeta = 0.7 between 0.6 and 0.5 kg. The default
  M = 10 kg is about 30x the lightest stable mass; its damping (zeta = 2, D = 566 N s/m)
  is about 10x.
- rotation: stable down to 0.001 kg m^2 (the lightest tried) at zeta 0.7 and 1; the default
  1 kg m^2 is far from any boundary found.
- documented range, all stable with the production safety limits: K 1000-5000 N/m,
  zeta 0.7-3, M 3-30 kg, part 1.5-3 kg (the corners are tested below).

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

SCAN_MASSES = (1.0, 0.6, 0.4, 0.35, 0.3, 0.2, 0.15)  # [kg], lightest last
SCAN_ZETA = 1.0  # the scan's damping ratio: the boundary of a critically damped filter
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


@pytest.mark.slow
def test_lightest_stable_setting_and_the_margin_of_the_defaults():
    lightest, first_unstable, stable_run = None, None, None
    for m in SCAN_MASSES:
        adm = _adm(m, zeta=SCAN_ZETA)
        r = hold_and_disturb(ArmControllerConfig(admittance=adm, safety=TRANSPARENT))
        if not r.stable:
            first_unstable = (m, r)
            break
        lightest, stable_run = m, r
    print(f"lightest stable translational mass {lightest} kg; unstable at {first_unstable}")
    assert lightest is not None and stable_run is not None, "unstable already at 1 kg"
    assert first_unstable is not None, "no boundary in the scan: extend SCAN_MASSES"
    # A sustained oscillation, orders of magnitude above the settled neighbour.
    assert first_unstable[1].late_speed > 100 * stable_run.late_speed
    assert DEFAULT_MASS[0] >= MARGIN * lightest


@pytest.mark.parametrize(
    "k,zeta,mass,part",
    [
        (1000.0, 0.7, 3.0, 3.0),
        (5000.0, 0.7, 3.0, 1.5),
        (1000.0, 1.5, 30.0, 1.5),
        (5000.0, 1.5, 30.0, 3.0),
        (1000.0, 3.0, 3.0, 3.0),
        (5000.0, 3.0, 30.0, 1.5),
    ],
)
def test_documented_range_around_the_defaults_is_stable(k, zeta, mass, part):
    r = hold_and_disturb(ArmControllerConfig(admittance=_adm(mass, k=k, zeta=zeta)), part_mass=part)
    assert r.stable, r
