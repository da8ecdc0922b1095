"""The recommended default admittance, chosen by closed-loop tests in the simulated cell
(tests/control/test_closed_loop_stability.py) with a margin from the lightest stable
setting; see that test's docstring for the measured range."""

from __future__ import annotations

from unsnap.control.admittance import AdmittanceConfig

DEFAULT_STIFFNESS = (2000.0, 50.0)  # [N/m], [N m/rad]
DEFAULT_MASS = (10.0, 1.0)  # [kg], [kg m^2]
DEFAULT_DAMPING_RATIO = 1.0


def default_admittance() -> AdmittanceConfig:
    """Critically damped, K = 2000 N/m / 50 N m/rad, M = 10 kg / 1 kg m^2."""
    return AdmittanceConfig.from_stiffness(
        stiffness=DEFAULT_STIFFNESS, damping_ratio=DEFAULT_DAMPING_RATIO, mass=DEFAULT_MASS
    )
