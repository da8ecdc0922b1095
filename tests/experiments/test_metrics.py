"""The pose deviation on known poses, time scaling to 16 s, and the method table."""

import math

import numpy as np
import pytest

from unsnap.errors import ConfigError
from unsnap.experiments.methods import ABLATION, PAPER_METHODS, resolve_methods
from unsnap.experiments.metrics import (
    SCALED_DURATION,
    band,
    deviation_series,
    mean_sd,
    scale_to_duration,
    scaled_time_axis,
)
from unsnap.geometry.se3 import pose_deviation, quat_from_axis_angle

Q0 = np.array([1.0, 0.0, 0.0, 0.0])


def test_deviation_of_known_poses():
    qz90 = quat_from_axis_angle([0, 0, 1], math.pi / 2)
    P = np.array([[0.0, 0.0, 0.0], [0.03, 0.04, 0.0], [0.0, 0.0, 0.0], [0.03, 0.04, 0.0]])
    Q = np.array([Q0, Q0, qz90, qz90])
    np.testing.assert_allclose(
        deviation_series([0, 0, 0], Q0, P, Q), [0.0, 0.05, math.pi / 2, 0.05 + math.pi / 2]
    )


def test_q_and_minus_q_are_the_same_rotation():
    q = quat_from_axis_angle([1, 2, 3], 0.3)
    a = deviation_series([0, 0, 0], q, [[0, 0, 0], [0, 0, 0]], [q, -q])
    np.testing.assert_allclose(a, [0.0, 0.0], atol=1e-7)
    # ... also for the reference and for a rotation near 180 deg (never 2 pi - theta).
    r = quat_from_axis_angle([0, 1, 0], math.radians(170.0))
    for ref in (q, -q):
        d = deviation_series([0, 0, 0], ref, [[0, 0, 0]] * 2, [r, -r])
        expected = pose_deviation([0, 0, 0], q, [0, 0, 0], r)
        np.testing.assert_allclose(d, [expected, expected])
        assert d[0] <= math.pi


def test_deviation_agrees_with_the_geometry_helper_and_ignores_quaternion_scale():
    rng = np.random.default_rng(3)
    p0, q0 = rng.normal(size=3), quat_from_axis_angle(rng.normal(size=3), 0.7)
    P = rng.normal(size=(20, 3))
    Q = np.array([quat_from_axis_angle(rng.normal(size=3), a) for a in rng.uniform(0, 3, 20)])
    ours = deviation_series(p0, 2.0 * q0, P, Q * rng.uniform(0.5, 3.0, (20, 1)))
    ref = [pose_deviation(p0, q0, p, q) for p, q in zip(P, Q, strict=True)]
    np.testing.assert_allclose(ours, ref, atol=1e-9)


def test_deviation_rejects_mismatched_shapes():
    with pytest.raises(ConfigError, match="poses"):
        deviation_series([0, 0, 0], Q0, np.zeros((3, 3)), np.zeros((2, 4)))


def test_time_is_scaled_to_16_s():
    tau = scaled_time_axis()
    assert tau[0] == 0.0 and tau[-1] == SCALED_DURATION == 16.0
    # An 8 s trial whose deviation grows linearly: at scaled time tau it had run tau / 2.
    t = np.linspace(0.0, 8.0, 401)
    tau, y = scale_to_duration(t, 0.01 * t, duration=8.0)
    np.testing.assert_allclose(y, 0.01 * tau / 2.0, atol=1e-12)
    # A 32 s trial stretched the other way; samples need not be sorted.
    t = np.linspace(0.0, 32.0, 65)[::-1]
    _, y = scale_to_duration(t, t**2, duration=32.0, n=17)
    np.testing.assert_allclose(y, (2.0 * np.linspace(0, 16, 17)) ** 2, rtol=0.05, atol=1.0)


def test_scaling_skips_missing_samples_and_holds_the_ends():
    t = np.array([0.5, 1.0, 1.5, 2.0])
    y = np.array([1.0, np.nan, 3.0, 4.0])
    _, s = scale_to_duration(t, y, duration=4.0, n=9)  # tau step 2 s <-> t step 0.5 s
    np.testing.assert_allclose(s, [1.0, 1.0, 2.0, 3.0, 4.0, 4.0, 4.0, 4.0, 4.0])
    _, s = scale_to_duration(t, np.full(4, np.nan), duration=4.0)
    assert np.isnan(s).all()
    with pytest.raises(ConfigError, match="duration"):
        scale_to_duration(t, y, duration=0.0)
    with pytest.raises(ConfigError, match="length"):
        scale_to_duration(t, y[:2], duration=1.0)


def test_statistics():
    assert mean_sd([1.0, 3.0, float("nan")]) == (2.0, math.sqrt(2.0), 2)
    assert mean_sd([5.0]) == (5.0, 0.0, 1)
    m, sd, n = mean_sd([])
    assert math.isnan(m) and math.isnan(sd) and n == 0
    mean, sd = band([[0.0, 1.0, np.nan], [2.0, 3.0, np.nan]])
    np.testing.assert_allclose(mean[:2], [1.0, 2.0])
    np.testing.assert_allclose(sd[:2], [math.sqrt(2.0)] * 2)
    assert np.isnan(mean[2]) and np.isnan(sd[2])


def test_methods_of_the_paper_and_the_ablation():
    b, c, p = PAPER_METHODS
    assert (b.name, b.dual_arm, b.affordance, b.hybrid) == ("baseline", False, True, False)
    assert (c.name, c.dual_arm, c.affordance, c.hybrid) == ("comparison", False, True, True)
    assert (p.name, p.dual_arm, p.affordance, p.hybrid) == ("proposed", True, True, True)
    assert len({m.name for m in ABLATION}) == 8 and ABLATION[:3] == PAPER_METHODS
    assert resolve_methods(None) == list(PAPER_METHODS)
    assert resolve_methods([], ablation=True) == list(ABLATION)
    assert resolve_methods(["Proposed, baseline", "proposed"]) == [p, b]
    name = "single-no_affordance-position"
    (m,) = resolve_methods([name])
    assert (m.dual_arm, m.affordance, m.hybrid) == (False, False, False)
    cfg = p.session_config(timeout=5.0)
    assert cfg.method == "proposed" and cfg.timeout == 5.0


def test_unknown_method_names_the_known_ones():
    with pytest.raises(ConfigError, match=r"unknown method 'fancy'.*baseline.*proposed"):
        resolve_methods(["baseline", "fancy"])


def test_autotune_is_proposed_with_the_impedance_tuner_and_needs_hybrid():
    from unsnap.experiments.methods import AUTOTUNE, PROPOSED, TUNED
    from unsnap.teleop.session_config import SessionConfig

    (a,) = resolve_methods(["autotune"])
    assert a == AUTOTUNE and a.name == "autotune" and a in TUNED and a not in ABLATION
    cfg = a.session_config(timeout=5.0)
    assert cfg.autotune and (cfg.dual_arm, cfg.affordance, cfg.hybrid) == (True, True, True)
    assert not PROPOSED.session_config().autotune  # the paper's method keeps the fixed gains
    assert "autotuned impedance" in a.label
    assert [m.name for m in resolve_methods(["proposed,autotune"])] == ["proposed", "autotune"]
    assert resolve_methods(["comparison-autotune"])[0].session_config().autotune
    assert all(m.hybrid for m in TUNED)
    with pytest.raises(ConfigError, match="autotune"):
        SessionConfig(hybrid=False, autotune=True)


def test_oscillations_are_counted_by_swings_above_the_threshold():
    from unsnap.experiments.metrics import count_oscillations

    t = np.arange(0.0, 0.5, 0.002)
    ring = 30.0 + 20.0 * np.exp(-t / 0.1) * np.sin(2 * np.pi * 6.0 * t)  # 6 Hz, decaying
    # swings of more than 5 N: the envelope 20 e^(-t/0.1) stays over ~2.5 N of half-swing
    # for about 0.2 s, a bit more than one 6 Hz cycle
    n = count_oscillations(ring)
    assert 1 <= n <= 2
    assert count_oscillations(30.0 + 20.0 * np.sin(2 * np.pi * 6.0 * t)) == 3  # 3 full cycles
    assert count_oscillations(np.linspace(0.0, 80.0, 100)) == 0  # a ramp does not ring
    assert count_oscillations(30.0 + 2.0 * np.sin(2 * np.pi * 6.0 * t)) == 0  # under 5 N
    # 250 Hz chatter of +-10 N is gone after a 4-sample (one period) moving mean
    chatter = 30.0 + 10.0 * np.sign(np.sin(2 * np.pi * 125.0 * t + 0.1))
    assert count_oscillations(chatter) > 50 and count_oscillations(chatter, smooth=4) == 0
    assert count_oscillations([np.nan, 1.0, np.nan]) == 0
    with pytest.raises(ConfigError, match="threshold"):
        count_oscillations(ring, threshold=-1.0)
