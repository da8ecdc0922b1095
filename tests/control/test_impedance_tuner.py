"""The impedance tuner: its closed-form gains, the stability and passivity of the
discretised filter over every gain it can output, bounded rates of change, the energy
tank, and bad input."""

import itertools
import math

import numpy as np
import pytest

from unsnap.control.admittance import AdmittanceFilter, Discretisation, discretise
from unsnap.control.defaults import default_admittance
from unsnap.control.impedance_tuner import (
    ImpedanceTuner,
    TunerConfig,
    force_budget,
    gain_range,
    release_frame,
    target_gains,
)
from unsnap.errors import ConfigError

DT = 0.002
BASE = default_admittance()
U = np.array([0.0, -1.0, 1.0]) / math.sqrt(2.0)  # a diagonal pull, as the cover's first arrow


def test_budget_is_the_smaller_of_the_mount_and_the_release_bound():
    c = TunerConfig()
    assert force_budget(150.0, 62.2, c) == pytest.approx(min(0.6 * 150.0, 1.5 * 62.2)) == 90.0
    assert force_budget(150.0, 40.0, c) == pytest.approx(60.0)
    assert force_budget(150.0, math.nan, c) == pytest.approx(90.0)  # unknown release force


def test_closed_form_gains_for_given_estimates():
    c = TunerConfig(lead=0.045, across_ratio=2.0, contact_frequency=4.0)
    g = target_gains(
        budget=90.0, stiffness_along=2.0e4, stiffness_across=1.0e4, base=BASE, config=c
    )
    K_u, K_n = 90.0 / 0.045, 2.0 * 90.0 / 0.045
    w2 = (2.0 * math.pi * 4.0) ** 2
    M = np.array([(K_u + 2e4) / w2, (K_n + 1e4) / w2, (K_n + 1e4) / w2])
    K = np.array([K_u, K_n, K_n])
    np.testing.assert_allclose(g.stiffness[:3], K)
    np.testing.assert_allclose(g.mass[:3], M)
    np.testing.assert_allclose(g.damping[:3], 2.0 * np.sqrt((K + [2e4, 1e4, 1e4]) * M))
    # soft along, stiff across; rotations keep the base gains
    assert g.stiffness[0] < g.stiffness[1] == g.stiffness[2]
    np.testing.assert_array_equal(g.stiffness[3:], BASE.stiffness[3:])
    np.testing.assert_array_equal(g.mass[3:], BASE.mass[3:])
    # in contact: critically damped at <= 4 Hz; free (k -> 0): more than critically damped
    k_env = np.array([2e4, 1e4, 1e4])
    zeta_contact = g.damping[:3] / (2.0 * np.sqrt((K + k_env) * g.mass[:3]))
    np.testing.assert_allclose(zeta_contact, 1.0)
    np.testing.assert_allclose(np.sqrt((K + k_env) / g.mass[:3]) / (2 * math.pi), 4.0)
    assert np.all(g.damping[:3] / (2.0 * np.sqrt(K * g.mass[:3])) > 1.0)


def test_closed_forms_clip_to_the_gain_ranges():
    c = TunerConfig(contact_frequency=2.0)  # a slow loop on a stiff wall: the heaviest M
    g = target_gains(budget=1e4, stiffness_along=1e5, stiffness_across=1e5, base=BASE, config=c)
    assert g.stiffness[0] == c.stiffness_gain_range[1]
    assert g.mass[0] == c.mass_range[1]
    c = TunerConfig()
    g = target_gains(budget=1.0, stiffness_along=1e3, stiffness_across=1e3, base=BASE, config=c)
    assert g.stiffness[0] == c.stiffness_gain_range[0] and g.mass[0] == c.mass_range[0]


def test_release_frame_is_a_rotation_with_u_first():
    for u in (U, np.array([0.0, 0.0, 1.0]), np.array([1.0, 2.0, -0.5])):
        R = release_frame(u)
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 0], u / np.linalg.norm(u))


def _sampled_gains(n=300):
    """Every corner of the output range, the base gains, and log-uniform samples between."""
    lo, hi = gain_range(BASE, TunerConfig())
    rng = np.random.default_rng(0)
    out = []
    for i in range(3):
        for m in (lo.mass[i], hi.mass[i]):
            for d in (lo.damping[i], hi.damping[i]):
                for k in (lo.stiffness[i], hi.stiffness[i]):
                    out.append((m, d, k))
        for _ in range(n):
            m, d, k = (
                math.exp(rng.uniform(math.log(a[i]), math.log(b[i])))
                for a, b in (
                    (lo.mass, hi.mass),
                    (lo.damping, hi.damping),
                    (lo.stiffness, hi.stiffness),
                )
            )
            out.append((m, d, k))
    out.append((BASE.mass[0], BASE.damping[0], BASE.stiffness[0]))
    return out


def test_the_tuners_output_range_contains_what_it_outputs():
    lo, hi = gain_range(BASE, TunerConfig())
    for k_u, k_n, budget in ((1e3, 1e5, 30.0), (1e5, 1e3, 500.0), (2e4, 2e4, 90.0)):
        g = target_gains(
            budget=budget,
            stiffness_along=k_u,
            stiffness_across=k_n,
            base=BASE,
            config=TunerConfig(),
        )
        for a, b, x in ((lo.mass, hi.mass, g.mass), (lo.damping, hi.damping, g.damping)):
            assert np.all(a <= x + 1e-9) and np.all(x <= b + 1e-9)
        assert np.all(lo.stiffness <= g.stiffness) and np.all(g.stiffness <= hi.stiffness)


@pytest.mark.parametrize("method", list(Discretisation))
def test_discrete_filter_is_stable_for_every_gain_the_tuner_can_output(method):
    worst = 0.0
    for m, d, k in _sampled_gains():
        Ad, _ = discretise(m, d, k, DT, method)
        worst = max(worst, float(np.max(np.abs(np.linalg.eigvals(Ad)))))
    assert worst < 1.0


def test_discrete_filter_is_passive_for_every_gain_the_tuner_can_output():
    """ZOH: H[k+1] - H[k] <= F[k] (x[k+1] - x[k]), H = 1/2 M v^2 + 1/2 K x^2."""
    rng = np.random.default_rng(1)
    for m, d, k in _sampled_gains(100):
        Ad, Bd = discretise(m, d, k, DT, Discretisation.EXACT)
        for _ in range(20):
            s = rng.normal(size=2) * (0.01, 0.05)
            f = rng.normal() * 50.0
            s1 = Ad @ s + Bd * f
            H0 = 0.5 * m * s[1] ** 2 + 0.5 * k * s[0] ** 2
            H1 = 0.5 * m * s1[1] ** 2 + 0.5 * k * s1[0] ** 2
            port = f * (s1[0] - s[0])
            assert H1 - H0 - port <= 1e-9 * max(1.0, H0)


class _Wall:
    """A stiff wall along u from the start point on (the hooks and pads in series), a
    softer spring across; the hand moves at a constant speed."""

    def __init__(self, k_along=1.5e4, k_across=8e3):
        self.k_along, self.k_across = k_along, k_across

    def force(self, p, R):
        s = R.T @ p
        f = np.array([-self.k_along * max(s[0], 0.0), -self.k_across * s[1], -self.k_across * s[2]])
        return R @ f


def _pull(tuner, filt, *, steps=1500, speed=0.04, wall=None, nan_at=()):
    wall = wall or _Wall()
    tuner.start(direction=U, release_force=62.2, mount_rating=150.0)
    filt.set_frame(tuner.frame)
    g = tuner.gains
    filt.set_gains(g.mass, g.damping, g.stiffness)
    R = tuner.frame
    log = []
    for i in range(steps):
        # the hand drifts sideways as it pulls (0.2 rad off the arrow)
        p_hat = (U + 0.2 * R[:, 1]) * speed * i * DT
        p_cmd = p_hat + filt.x[:3]
        f = wall.force(p_cmd, R)
        if i in nan_at:
            f = np.full(3, np.nan)
        xt, vt = filt.state_task
        before = (tuner.gains, tuner.tank, tuner.energy(xt, vt))
        out = tuner.update(f, p_cmd, xt, vt)
        after = (tuner.tank, tuner.energy(xt, vt))  # H + tank with this step's gains
        if out.gains is not before[0]:
            filt.set_gains(out.gains.mass, out.gains.damping, out.gains.stiffness)
        if np.all(np.isfinite(f)):
            filt.step(np.concatenate([f, np.zeros(3)]))
        log.append((before, out, xt, vt, f, after))
    return log


def test_tuner_estimates_the_wall_and_converges_to_its_closed_form_gains():
    tuner = ImpedanceTuner(TunerConfig(), BASE, DT)
    filt = AdmittanceFilter(BASE, DT)
    wall = _Wall(k_along=1.5e4, k_across=8e3)
    _pull(tuner, filt, wall=wall)
    assert tuner.estimated
    # the command's displacement against the force: the wall in series with nothing else
    assert tuner.estimate[0] == pytest.approx(1.5e4, rel=0.1)
    assert tuner.estimate[1] == pytest.approx(8e3, rel=0.1)
    want = target_gains(
        budget=90.0,
        stiffness_along=tuner.estimate[0],
        stiffness_across=tuner.estimate[1],
        base=BASE,
        config=TunerConfig(),
    )
    np.testing.assert_allclose(tuner.gains.stiffness, want.stiffness)
    np.testing.assert_allclose(tuner.gains.mass, want.mass)
    np.testing.assert_allclose(tuner.gains.damping, want.damping)


def test_gain_changes_are_rate_limited():
    c = TunerConfig(rate=4.0)
    tuner = ImpedanceTuner(c, BASE, DT)
    log = _pull(tuner, AdmittanceFilter(BASE, DT), steps=800)
    bound = c.rate * DT + 1e-12
    changed = 0
    for (g0, _, _), out, *_ in log:
        g1 = out.gains
        for a, b in ((g0.mass, g1.mass), (g0.damping, g1.damping), (g0.stiffness, g1.stiffness)):
            r = np.abs(np.log(b / a))
            assert np.all(r <= bound)
            changed += int(np.any(r > 0))
    assert changed > 50  # the gains did move, many steps, each within the bound


def test_energy_tank_keeps_the_variable_gain_filter_passive():
    """H + tank grows by at most the port's input F . dx each step, the tank stays >= 0."""
    tuner = ImpedanceTuner(TunerConfig(tank_initial=0.0), BASE, DT)
    filt = AdmittanceFilter(BASE, DT)
    log = _pull(tuner, filt, steps=1500)
    R = tuner.frame
    for (_, out, xt, _, f, (tank0, H0)), nxt in itertools.pairwise(log):
        assert out.tank >= 0.0
        xt1, (tank1, H1) = nxt[2], nxt[5]
        fs = R.T @ f  # below the saturation, as here, shaping is the soft deadband
        n = np.linalg.norm(fs)
        shaped = fs * max(n - BASE.force_deadband, 0.0) / n if n > 0 else fs
        port = float(shaped @ (xt1[:3] - xt[:3]))
        assert (H1 + tank1) - (H0 + tank0) <= port + 1e-9


def test_an_empty_tank_refuses_energy_injecting_changes():
    tuner = ImpedanceTuner(TunerConfig(across_ratio=2.0, tank_initial=0.0, tank_max=1e-9), BASE, DT)
    tuner.start(direction=U, release_force=62.2, mount_rating=150.0)
    K0 = tuner.gains.stiffness.copy()
    x = np.array([0.0, 0.01, 0.0, 0.0, 0.0, 0.0])  # stretched across: raising K costs energy
    # a resisting force over half the budget ends the probe at once
    out = tuner.update(-U * 50.0, np.zeros(3), x, np.zeros(6))
    assert out.estimated and tuner.target.stiffness[1] > K0[1]
    assert tuner.gains.stiffness[1] == K0[1]  # refused: nothing in the tank
    # the same change with energy in the tank is made (rate-limited)
    tuner = ImpedanceTuner(TunerConfig(across_ratio=2.0, tank_initial=1.0), BASE, DT)
    tuner.start(direction=U, release_force=62.2, mount_rating=150.0)
    tuner.update(-U * 50.0, np.zeros(3), x, np.zeros(6))
    assert tuner.gains.stiffness[1] > K0[1] and tuner.tank < 1.0


def test_nan_wrench_holds_the_gains():
    tuner = ImpedanceTuner(TunerConfig(), BASE, DT)
    log = _pull(tuner, AdmittanceFilter(BASE, DT), steps=400, nan_at=set(range(300, 310)))
    for i in range(300, 310):
        (g0, _, _), out, *_ = log[i]
        assert out.held and out.gains is g0
    assert not log[310][1].held


def test_bad_inputs_name_the_field_and_range():
    tuner = ImpedanceTuner(TunerConfig(), BASE, DT)
    with pytest.raises(ConfigError, match=r"mount_rating.*\(0, inf\]"):
        tuner.start(direction=U, release_force=60.0, mount_rating=-1.0)
    with pytest.raises(ConfigError, match="release_force"):
        tuner.start(direction=U, release_force=-5.0, mount_rating=150.0)
    with pytest.raises(ConfigError, match="direction"):
        tuner.start(direction=[0.0, 0.0, 0.0], release_force=60.0, mount_rating=150.0)
    with pytest.raises(ConfigError, match="start"):
        ImpedanceTuner(TunerConfig(), BASE, DT).update(
            np.zeros(3), np.zeros(3), np.zeros(6), np.zeros(6)
        )
    with pytest.raises(ConfigError, match=r"tuner.mount_fraction"):
        TunerConfig(mount_fraction=1.5)
    with pytest.raises(ConfigError, match=r"tuner.across_ratio"):
        TunerConfig(across_ratio=0.5)
