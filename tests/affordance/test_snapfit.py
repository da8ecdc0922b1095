"""Snap-fit mechanics: closed forms from the issue, beam theory, a numerical equilibrium
solve of the contact law, and property tests."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import scipy.optimize
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.affordance import snapfit as sf
from unsnap.affordance.snapfit import SnapFitMechanics, mate_force_local

DEG = math.pi / 180
P, MU, A45 = 10.0, 0.4, 45 * DEG


# ----------------------------------------------------------------- closed forms of the issue


def test_straight_pull_force_is_23_33_newton() -> None:
    assert sf.straight_pull_force(P, MU, A45) == pytest.approx(10 * 1.4 / 0.6, rel=1e-12)
    assert sf.straight_pull_force(P, MU, A45) == pytest.approx(23.33, abs=0.005)
    assert sf.pull_force(P, MU, A45, 0.0) == pytest.approx(sf.straight_pull_force(P, MU, A45))


def test_best_angle_is_66_8_deg_with_9_19_newton() -> None:
    phi = sf.best_pull_angle(MU, A45)
    assert phi == pytest.approx(45 * DEG + math.atan(0.4))
    assert math.degrees(phi) == pytest.approx(66.8, abs=0.05)
    assert sf.min_pull_force(P, MU, A45) == pytest.approx(9.19, abs=0.005)
    # it is the minimum: a dense scan finds nothing lower, and it sits at the scan's minimum
    phis = np.linspace(-80, 179, 5181) * DEG
    forces = np.array([sf.pull_force(P, MU, A45, p) for p in phis])
    assert forces.min() >= sf.min_pull_force(P, MU, A45) - 1e-9
    assert abs(phis[forces.argmin()] - phi) < 0.1 * DEG


def test_pure_deflection_at_90_deg_takes_p() -> None:
    assert sf.pull_force(P, MU, A45, 90 * DEG) == pytest.approx(10.0)


def test_self_locking_hook_needs_deflection_not_pulling() -> None:
    a = 70 * DEG  # 70 + atan(0.4) = 91.8 deg
    assert sf.is_self_locking(MU, a) and not sf.is_self_locking(MU, A45)
    assert sf.straight_pull_force(P, MU, a) == math.inf
    assert sf.pull_force(P, MU, a, 1 * DEG) == math.inf
    assert sf.best_pull_angle(MU, a) == pytest.approx(90 * DEG)
    assert sf.min_pull_force(P, MU, a) == pytest.approx(P)


def test_coupled_family_ends() -> None:
    # coupling 0: the part held laterally, only the s component of the pull counts
    for phi in (0, 20, 45, 70):
        assert sf.pull_force(P, MU, A45, phi * DEG, coupling=0.0) == pytest.approx(
            23.333333 / math.cos(phi * DEG), rel=1e-6
        )
    assert sf.best_pull_angle(MU, A45, coupling=0.0) == 0.0
    assert sf.pull_force(P, MU, A45, 90 * DEG, coupling=0.0) == math.inf
    with pytest.raises(ValueError, match=r"\[0, 1\]"):
        sf.pull_force(P, MU, A45, 0.0, coupling=1.5)


# ----------------------------------------------------------------- beam with root springs

PP_TAB = SnapFitMechanics(
    length=0.025, thickness=0.003, width=0.01, undercut=0.0015, entry_angle=30 * DEG, return_angle=45 * DEG,
    youngs_modulus=1.3e9, permissible_strain=0.06, mu=0.3, k_t=1e5, k_a=2e5, k_r=10.0,
)  # fmt: skip


def test_compliance_is_beam_plus_root_springs() -> None:
    m = PP_TAB
    I = 0.01 * 0.003**3 / 12
    beam = 0.025**3 / (3 * 1.3e9 * I)
    assert m.second_moment == pytest.approx(I)
    assert m.beam_compliance == pytest.approx(beam)
    assert m.compliance == pytest.approx(beam + 1 / 1e5 + 0.025**2 / 10.0)
    assert m.magnification == pytest.approx(m.compliance / beam)
    assert m.deflection_force == pytest.approx(0.0015 / m.compliance)
    rigid = replace(m, k_t=math.inf, k_r=math.inf, k_a=math.inf)
    assert rigid.compliance == pytest.approx(beam) and rigid.magnification == pytest.approx(1.0)
    assert rigid.deflection_force > m.deflection_force


def test_root_strain_matches_the_bending_moment() -> None:
    m = PP_TAB
    # the beam's own share of the deflection carries the load P: M = P L, eps = M (h/2) / (E I)
    eps_moment = (
        m.deflection_force * m.length * (m.thickness / 2) / (m.youngs_modulus * m.second_moment)
    )
    assert m.strain_at_release == pytest.approx(eps_moment, rel=1e-12)
    assert m.strain_at_release == pytest.approx(1.5 * 0.003 * (0.0015 / m.magnification) / 0.025**2)
    assert not m.damaged_at_release
    assert m.strain_at(m.deflection_at_permissible_strain) == pytest.approx(m.permissible_strain)


def test_a_short_stiff_hook_breaks_before_it_releases() -> None:
    short = SnapFitMechanics(
        length=0.005, thickness=0.002, width=0.005, undercut=0.001, entry_angle=30 * DEG, return_angle=45 * DEG,
        youngs_modulus=2.3e9, permissible_strain=0.025, mu=0.5,
    )  # fmt: skip
    assert short.strain_at_release == pytest.approx(1.5 * 0.002 * 0.001 / 0.005**2)  # 12 %
    assert short.damaged_at_release
    # compliant root springs magnify the deflection and save it
    saved = replace(short, k_r=0.5)
    assert saved.magnification > 5 and not saved.damaged_at_release


# ----------------------------------------------------------------- numerical equilibrium


def _vector_equilibrium(P_: float, mu: float, a: float, phi: float) -> float:
    """Three forces on the hook tip at release, solved as a linear system with vectors:
    F u + N n + f t - P d = 0, with sliding friction f = -mu N (hook moving outward)."""
    s, d = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    n = -math.sin(a) * s + math.cos(a) * d
    t = math.cos(a) * s + math.sin(a) * d
    u = math.cos(phi) * s + math.sin(phi) * d
    A = np.column_stack([u, n - mu * t])
    F, N = np.linalg.solve(A, P_ * d)
    assert N >= 0.0  # the face pushes, it does not pull
    return float(F)


@pytest.mark.parametrize("phi_deg", [0, 10, 30, 45, 60, 66.8, 80, 90])
def test_closed_form_matches_vector_equilibrium(phi_deg: float) -> None:
    phi = phi_deg * DEG
    assert sf.pull_force(P, MU, A45, phi) == pytest.approx(
        _vector_equilibrium(P, MU, A45, phi), rel=1e-10
    )


HOOK = SnapFitMechanics(
    length=0.02, thickness=0.003, width=0.01, undercut=0.002, entry_angle=30 * DEG, return_angle=45 * DEG,
    youngs_modulus=1.3e9, permissible_strain=0.06, mu=0.4,
)  # fmt: skip


def _law_release_force(phi: float, guided: bool) -> float:
    """Solve the contact law's equilibrium at the point of release: find the pull force F and
    the part's position such that law + F (cos phi, sin phi) = 0 with the tip just at the
    undercut (fsolve on two unknowns)."""
    k = 1e4 / HOOK.compliance  # a very stiff face, seat and guide
    y = HOOK.undercut

    if guided:
        # the tip reaches the undercut when u_s tan a' = y; unknowns F and u_d (the guide)
        u_s = (y - 1e-12) / math.tan(HOOK.return_angle)

        def eqs_guided(x):
            F, ud = x
            lf = mate_force_local(HOOK, u_s, ud * 1e-6, guided=True, stiffness=k)
            return [lf.f_s + F * math.cos(phi), lf.f_d + F * math.sin(phi)]

        F, _ = scipy.optimize.fsolve(eqs_guided, [HOOK.straight_pull_force, 0.0], xtol=1e-10)
        return float(F)

    def eqs(x):
        F, us = x
        lf = mate_force_local(HOOK, us * 1e-3, y - 1e-12, guided=False, stiffness=k)
        return [lf.f_s + F * math.cos(phi), lf.f_d + F * math.sin(phi)]

    F, _ = scipy.optimize.fsolve(eqs, [HOOK.deflection_force, y * 1e3], xtol=1e-12)
    return float(F)


@pytest.mark.parametrize("phi_deg", [0, 20, 45, 66.8, 85])
def test_contact_law_equilibrium_matches_closed_form(phi_deg: float) -> None:
    phi = phi_deg * DEG
    assert _law_release_force(phi, guided=False) == pytest.approx(
        HOOK.pull_force(phi, 1.0), rel=2e-3
    )
    assert _law_release_force(phi, guided=True) == pytest.approx(
        HOOK.pull_force(phi, 0.0), rel=2e-3
    )


def test_contact_law_basics() -> None:
    k = 1e6
    seated = mate_force_local(HOOK, -1e-4, 0.0, guided=True, stiffness=k)
    assert seated.f_s == pytest.approx(100.0)  # the seat pushes back out
    free = mate_force_local(HOOK, 0.0, 0.001, guided=False, stiffness=k)
    assert free.f_d == pytest.approx(-0.001 / HOOK.compliance)  # lateral motion deflects the hook
    assert free.deflection == pytest.approx(0.001) and not free.released
    assert mate_force_local(HOOK, 0.0, 0.0021, guided=False, stiffness=k).released
    half = mate_force_local(HOOK, 0.001, 0.0, guided=True, stiffness=k)  # cammed half-way
    assert half.deflection == pytest.approx(0.001)
    assert half.f_s == pytest.approx(-0.001 / HOOK.compliance * math.tan(HOOK.wedge_angle))
    # stick-slip friction: a small slip sticks (spring), a large one is clipped to mu N
    kf = 1e3
    small = mate_force_local(
        HOOK, 0.001, 0.0, guided=True, stiffness=k, friction_anchor=0.0, friction_stiffness=kf
    )
    assert small.friction == pytest.approx(-kf * small.tangential)
    assert small.next_anchor(kf) == pytest.approx(0.0)
    big = mate_force_local(
        HOOK, 0.001, 0.0, guided=True, stiffness=k, friction_anchor=-1.0, friction_stiffness=1e5
    )
    sliding = mate_force_local(HOOK, 0.001, 0.0, guided=True, stiffness=k)
    assert big.friction == pytest.approx(sliding.friction)
    assert big.friction == pytest.approx(-HOOK.mu * big.normal)
    assert big.f_s == pytest.approx(sliding.f_s)
    assert big.next_anchor(1e5) > -1.0
    # the window's side play, then a stiff side stop
    assert (
        mate_force_local(HOOK, 0, 0, guided=True, stiffness=k, u_w=0.001, side_play=0.002).f_w
        == 0.0
    )
    assert mate_force_local(
        HOOK, 0, 0, guided=True, stiffness=k, u_w=0.003, side_play=0.002
    ).f_w == pytest.approx(-1000.0)


# ----------------------------------------------------------------- properties

angles = st.floats(min_value=1.0, max_value=89.0).map(lambda d: d * DEG)
frictions = st.floats(min_value=0.0, max_value=1.0)
forces = st.floats(min_value=0.01, max_value=1e3)
couplings = st.floats(min_value=0.0, max_value=1.0)


@settings(max_examples=300, deadline=None)
@given(forces, frictions, angles, st.floats(min_value=-89.0, max_value=179.0), couplings)
def test_no_pull_direction_beats_the_minimum(
    P_: float, mu: float, a: float, phi_deg: float, psi: float
) -> None:
    F = sf.pull_force(P_, mu, a, phi_deg * DEG, psi)
    assert sf.min_pull_force(P_, mu, a, psi) * (1 - 1e-9) <= F
    assert sf.min_pull_force(P_, mu, a, psi) <= sf.straight_pull_force(P_, mu, a) * (1 + 1e-9)


stiffness = st.floats(min_value=1.0, max_value=1e9)


@settings(max_examples=300, deadline=None)
@given(stiffness, stiffness, stiffness, stiffness, st.floats(min_value=0.005, max_value=0.05))
def test_stiffer_root_springs_never_lower_p(
    kt1: float, kt_more: float, kr1: float, kr_more: float, L: float
) -> None:
    base = dict(length=L, thickness=0.002, width=0.01, undercut=0.001, entry_angle=30 * DEG,
                return_angle=45 * DEG, youngs_modulus=2e9, permissible_strain=0.05, mu=0.3)  # fmt: skip
    soft = SnapFitMechanics(**base, k_t=kt1, k_r=kr1)
    stiff = SnapFitMechanics(**base, k_t=kt1 + kt_more, k_r=kr1 + kr_more)
    rigid = SnapFitMechanics(**base)
    assert stiff.deflection_force >= soft.deflection_force
    assert rigid.deflection_force >= stiff.deflection_force
    assert stiff.magnification <= soft.magnification and soft.magnification >= 1.0
    # stiffer roots put more of the deflection into the beam: more strain
    assert stiff.strain_at_release >= soft.strain_at_release


@settings(max_examples=200, deadline=None)
@given(forces, frictions, angles)
def test_friction_only_makes_pulling_harder(P_: float, mu: float, a: float) -> None:
    assert sf.straight_pull_force(P_, mu, a) >= P_ * math.tan(a) * (1 - 1e-12)
    assert sf.mating_force(P_, mu, a) == sf.straight_pull_force(P_, mu, a)
