"""The compiled IK step against its float form (`DifferentialIK.step_float`, the code the
step was before it was compiled): the same result to the bit on thousands of random
joint states and targets (free, velocity-scaled, damped near singularities, at and past
the joint limits, far targets), on NaN inputs, zero rotations and targets on the TCP, and
the fallback where the 6x6 system is singular. Also: the kernel compiles when the IK is
built, never in a step."""

from __future__ import annotations

import math
from dataclasses import fields

import numpy as np
import pytest

from tests.control.float_reference import numpy_products_are_fma_chains
from unsnap.control.blas import NUMPY_BLAS
from unsnap.control.dls_step import dls_step
from unsnap.control.fast_so3 import exp_rotvec
from unsnap.control.ik import DifferentialIK, IKConfig, IKResult
from unsnap.control.kinematics import ArmKinematics, T_world_base_from_mount
from unsnap.robots.sim.cell import CellConfig

DT = 0.001
bit_for_bit = pytest.mark.skipif(
    not (NUMPY_BLAS and numpy_products_are_fma_chains()),
    reason="numpy's own BLAS not found, or its 3x3 products are not fma chains on this CPU: "
    "the step then agrees to rounding only",
)


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    m = CellConfig().arms[1]
    return ArmKinematics(T_world_base_from_mount(m.base_pos, m.base_yaw))


def _same(a: IKResult, b: IKResult) -> None:
    for f in fields(IKResult):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            np.testing.assert_array_equal(x, y, err_msg=f.name)
        elif isinstance(x, float) and math.isnan(x):
            assert math.isnan(y), f.name
        else:
            assert x == y, f.name


def _cases(kin: ArmKinematics, ik: DifferentialIK, rng: np.random.Generator, n: int):
    lo, hi = ik.joint_bounds
    for i in range(n):
        q = rng.uniform(lo - 0.05, hi + 0.05)
        if i % 11 == 0:  # on a bound exactly
            j = rng.integers(7)
            q[j] = (lo, hi)[i % 2][j]
        if i % 13 == 0:  # stretched: the wrist and shoulder axes align (singular)
            q[[1, 3, 5]] = rng.normal(scale=1e-3, size=3)
        T = kin.fk(q + rng.normal(scale=rng.choice([0.0, 1e-4, 1e-2, 0.3, 2.0]), size=7))
        qp = rng.uniform(lo, hi) if i % 3 else None
        yield q, T, qp


@bit_for_bit
@pytest.mark.parametrize("config", [IKConfig(), IKConfig(posture_gain=0.0, gain=0.5)])
def test_the_compiled_step_is_the_float_step_to_the_bit(kin, config):
    ik = DifferentialIK(kin, config)
    rng = np.random.default_rng(0)
    seen = set()
    for q, T, qp in _cases(kin, ik, rng, 3000):
        a = ik.step(q, T, DT, qp)
        b = ik.step_float(q, T, DT, qp)
        _same(a, b)
        seen.add((a.joint_limited, a.velocity_scaled, a.damped, a.task_clamped))
    assert len(seen) >= 12  # every branch met, most combinations of them


@bit_for_bit
def test_nan_inputs_give_what_the_float_step_gives(kin):
    """A NaN joint or target spreads through the solve (OpenBLAS's dposv goes on past a NaN
    pivot); the speed ratio is then NaN, so nothing is scaled or limited (22dfe01)."""
    ik = DifferentialIK(kin)
    q = np.array([0.0, -0.34, 0.0, -1.82, 0.0, 0.88, 0.0])
    T = kin.fk(q)
    cases = []
    qn = q.copy()
    qn[2] = math.nan
    cases.append((qn, T))
    Tn = T.copy()
    Tn[0, 3] = math.nan
    cases.append((q, Tn))
    Tn = T.copy()
    Tn[:3, :3] = math.nan
    cases.append((q, Tn))
    for qq, TT in cases:
        for qp in (None, q):
            a, b = ik.step(qq, TT, DT, qp), ik.step_float(qq, TT, DT, qp)
            _same(a, b)
            assert not a.velocity_scaled and not a.joint_limited


@bit_for_bit
def test_zero_error_and_exact_repeats(kin):
    """The target on the TCP (zero rotation, zero error), and one far beyond reach."""
    ik = DifferentialIK(kin)
    q = np.array([0.3, 0.5, -0.2, -1.2, 0.4, 0.9, -0.5])
    T = kin.fk(q)
    _same(ik.step(q, T, DT, None), ik.step_float(q, T, DT, None))
    _same(ik.step(q, T, DT, q), ik.step_float(q, T, DT, q))
    far = T.copy()
    far[:3, 3] += (3.0, -2.0, 1.0)
    far[:3, :3] = exp_rotvec(0.0, math.pi, 0.0) @ far[:3, :3]
    for _ in range(50):
        a, b = ik.step(q, far, DT, None), ik.step_float(q, far, DT, None)
        _same(a, b)
        q = a.q


class _FlatKinematics:
    """A stand-in with a Jacobian whose last row is zero: the TCP cannot turn about z."""

    def __init__(self, kin: ArmKinematics):
        self.kin = kin
        self.limits = kin.limits
        self.n = kin.n

    def update(self, q):
        self.kin.update(q)

    def jacobian_rows_into(self, jp, jr):
        self.kin.jacobian_rows_into(jp, jr)
        jr[2] = 0.0

    @property
    def tcp_position_view(self):
        return self.kin.tcp_position_view

    @property
    def tcp_rotation_view(self):
        return self.kin.tcp_rotation_view


@bit_for_bit
def test_a_singular_system_takes_the_float_path(kin):
    """With no damping and a Jacobian of rank 5, A = J J^T is singular: dposv fails, the
    kernel says so, and the step is the float form's (least squares; manipulability 0)."""
    flat = _FlatKinematics(kin)
    ik = DifferentialIK(flat, IKConfig(damping=0.0, singular_damping=0.0))
    q = np.array([0.0, -0.34, 0.0, -1.82, 0.0, 0.88, 0.0])
    T = kin.fk(q)
    T[:3, 3] += 0.001
    a, b = ik.step(q, T, DT, None), ik.step_float(q, T, DT, None)
    _same(a, b)
    assert a.manipulability == 0.0 and a.damped  # the float path's least-squares mark


def test_the_kernel_compiles_when_the_ik_is_built_not_in_a_step(kin):
    ik = DifferentialIK(kin)
    before = len(dls_step.signatures)
    rng = np.random.default_rng(5)
    q = np.array([0.0, -0.34, 0.0, -1.82, 0.0, 0.88, 0.0])
    T = kin.fk(q)
    view = np.eye(5)[:4, :4]
    view[:] = T
    ro = T.copy()
    ro.flags.writeable = False
    for target in (T, view, ro, T.tolist()):
        for qp in (None, q, list(q)):
            ik.step(q + rng.normal(scale=1e-3, size=7), target, DT, qp)
    ik.step(list(q), T, DT)
    assert len(dls_step.signatures) == before == 1
