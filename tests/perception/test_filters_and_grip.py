import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from unsnap.geometry.se3 import quat_angle, quat_from_axis_angle, quat_mul, quat_normalize
from unsnap.perception.config import GripConfig, OneEuroConfig
from unsnap.perception.grip import GripEstimator
from unsnap.perception.one_euro import OneEuroFilter, OneEuroQuaternionFilter, smoothing_factor

DT = 1 / 30


def test_smoothing_factor_is_a_first_order_lowpass():
    # Time constant tau = 1/(2 pi fc): alpha = dt / (dt + tau).
    tau = 1 / (2 * math.pi * 2.0)
    assert smoothing_factor(2.0, 0.01) == pytest.approx(0.01 / (0.01 + tau))


def test_position_filter_reduces_jitter_at_rest_and_converges():
    rng = np.random.default_rng(0)
    f = OneEuroFilter(OneEuroConfig(min_cutoff_hz=1.0, beta=0.5))
    truth = np.array([0.1, -0.2, 0.6])
    raw = truth + rng.normal(0, 0.003, size=(300, 3))
    out = np.array([f(i * DT, x) for i, x in enumerate(raw)])
    assert out[100:].std(axis=0).max() < 0.4 * raw[100:].std(axis=0).min()
    np.testing.assert_allclose(out[100:].mean(axis=0), truth, atol=1e-3)


def test_higher_beta_lags_less_in_fast_motion():
    def lag(beta):
        f = OneEuroFilter(OneEuroConfig(min_cutoff_hz=1.0, beta=beta))
        t = np.arange(60) * DT
        x = np.c_[0.5 * t, 0 * t, 0 * t]  # 0.5 m/s ramp
        out = np.array([f(ti, xi) for ti, xi in zip(t, x, strict=True)])
        return float(x[-1, 0] - out[-1, 0])

    assert lag(10.0) < 0.3 * lag(0.0)


def test_repeated_or_older_timestamp_returns_the_last_output():
    f = OneEuroFilter()
    f(0.0, [0.0])
    y = f(0.1, [1.0])
    np.testing.assert_array_equal(f(0.1, [5.0]), y)
    np.testing.assert_array_equal(f(0.05, [5.0]), y)


def test_reset_passes_the_next_sample_through():
    f = OneEuroFilter()
    f(0.0, [0.0, 0.0])
    f.reset()
    np.testing.assert_array_equal(f(1.0, [3.0, 4.0]), [3.0, 4.0])


@settings(max_examples=50, deadline=None)
@given(
    axis=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(
        lambda v: math.sqrt(sum(c * c for c in v)) > 0.1
    ),
    angle=st.floats(-3.0, 3.0),
    flips=st.lists(st.booleans(), min_size=40, max_size=40),
)
def test_quaternion_filter_ignores_sign_flips_and_stays_unit(axis, angle, flips):
    q_true = quat_from_axis_angle(axis, angle)
    f = OneEuroQuaternionFilter(OneEuroConfig(min_cutoff_hz=2.0, beta=0.3))
    g = OneEuroQuaternionFilter(OneEuroConfig(min_cutoff_hz=2.0, beta=0.3))
    start = quat_from_axis_angle([0, 0, 1], 0.0)
    f(0.0, start)
    g(0.0, start)
    for k, flip in enumerate(flips, start=1):
        a = f(k * DT, -q_true if flip else q_true)
        b = g(k * DT, q_true)
        assert np.linalg.norm(a) == pytest.approx(1.0)
        assert quat_angle(a, b) < 1e-6  # acos resolution near 1
    assert quat_angle(a, q_true) < 0.05 * abs(angle) + 1e-6


def test_quaternion_filter_smooths_orientation_jitter():
    rng = np.random.default_rng(1)
    q0 = quat_normalize([0.9, 0.1, -0.3, 0.2])
    f = OneEuroQuaternionFilter(OneEuroConfig(min_cutoff_hz=1.0, beta=0.2))
    raw_err, out_err = [], []
    for k in range(300):
        noise = quat_from_axis_angle(rng.normal(size=3), math.radians(2.0) * abs(rng.normal()))
        q = quat_mul(q0, noise)
        out = f(k * DT, q)
        if k > 100:
            raw_err.append(quat_angle(q, q0))
            out_err.append(quat_angle(out, q0))
    assert np.mean(out_err) < 0.4 * np.mean(raw_err)


def test_grip_hysteresis_does_not_chatter():
    g = GripEstimator(GripConfig(close_below_m=0.035, open_above_m=0.055))
    states = [
        g.update(d).closed for d in [0.08, 0.05, 0.036, 0.034, 0.04, 0.05, 0.054, 0.056, 0.04]
    ]
    assert states == [False, False, False, True, True, True, True, False, False]


def test_grip_value_spans_open_to_closed_and_holds_when_unmeasured():
    g = GripEstimator(GripConfig(closed_distance_m=0.02, open_distance_m=0.09))
    assert g.update(0.12).value == 0.0
    assert g.update(0.055).value == pytest.approx(0.5)
    r = g.update(0.01)
    assert r.value == 1.0 and r.closed
    held = g.update(None)
    assert held.value == 1.0 and held.closed and held.distance_m is None
    assert g.update(float("nan")).closed
