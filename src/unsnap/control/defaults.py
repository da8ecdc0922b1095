"""The recommended default admittance, chosen by closed-loop tests in the simulated cell
(tests/control/test_closed_loop_stability.py) with a margin from the lightest stable
setting; see that test's docstring for the measured range.

Damping ratio 2, not 1. Against the snap-fitted cover the loop sees the hooks and the
gripper pads in series with the virtual spring, a far stiffer environment than K alone,
and with the position servo's lag a critically damped (zeta = 1) filter rang at about
3.5 Hz while it pulled: +-30 N (sd) at the mount while the arm held still, a 4 mm limit
cycle set by the Cartesian limiter's acceleration bound. At zeta = 2 the same hold has
1.2 N (sd), and the pull's peak mount force fell (measured over seeds and input faults,
see tests/teleop/test_session_faults.py)."""

from __future__ import annotations

from unsnap.control.admittance import AdmittanceConfig

DEFAULT_STIFFNESS = (2000.0, 50.0)  # [N/m], [N m/rad]
DEFAULT_MASS = (10.0, 1.0)  # [kg], [kg m^2]
DEFAULT_DAMPING_RATIO = 2.0


def default_admittance() -> AdmittanceConfig:
    """Overdamped (zeta = 2), K = 2000 N/m / 50 N m/rad, M = 10 kg / 1 kg m^2."""
    return AdmittanceConfig.from_stiffness(
        stiffness=DEFAULT_STIFFNESS, damping_ratio=DEFAULT_DAMPING_RATIO, mass=DEFAULT_MASS
    )
