"""KUKA LBR iiwa 14 over FRI in joint position mode: the `IiwaFRI` adapter around the
open-source Python FRI bindings (pyFRI, built from source; imported only when connecting),
with our own session handling, command guard and wrench estimate, and a fake FRI client
for tests and benchmarks."""

from unsnap.robots.kuka.bindings import FRIBindingsMissingError
from unsnap.robots.kuka.config import FRIConfig, WrenchEstimateConfig
from unsnap.robots.kuka.guard import GuardLimits, JointCommandGuard
from unsnap.robots.kuka.iiwa_fri import IiwaFRI
from unsnap.robots.kuka.session import SessionState

__all__ = [
    "FRIBindingsMissingError",
    "FRIConfig",
    "GuardLimits",
    "IiwaFRI",
    "JointCommandGuard",
    "SessionState",
    "WrenchEstimateConfig",
]
