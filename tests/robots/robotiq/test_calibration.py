"""mm <-> count and speed/force <-> byte conversions."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given
from hypothesis import strategies as st

from unsnap.errors import ConfigError
from unsnap.robots.robotiq.calibration import HandECalibration

CAL = HandECalibration()


def test_ends_map_to_the_register_ends_and_back():
    assert CAL.width_to_count(0.05) == 0 and CAL.width_to_count(0.0) == 255
    assert CAL.count_to_width(13) == pytest.approx(0.05)
    assert CAL.count_to_width(230) == pytest.approx(0.0)
    assert CAL.count_to_width(0) == pytest.approx(0.05)  # clipped, not 53 mm
    assert CAL.count_to_width(255) == 0.0


@given(st.floats(1e-4, 0.0499))
def test_width_round_trip_within_half_a_count(w):
    c = CAL.width_to_count(w)
    assert abs(CAL.count_to_width(c) - w) <= 0.5 * CAL.metres_per_count + 1e-12


def test_width_to_count_is_monotonic():
    counts = [CAL.width_to_count(w / 1000) for w in range(0, 51)]
    assert all(a >= b for a, b in itertools.pairwise(counts))


def test_speed_and_force_bytes():
    assert CAL.speed_to_byte(0.150) == 255 and CAL.speed_to_byte(0.0) == 0
    assert CAL.force_to_byte(185.0) == 255 and CAL.force_to_byte(20.0) == 0
    assert CAL.force_to_byte(1000.0) == 255
    assert CAL.byte_to_force(CAL.force_to_byte(100.0)) == pytest.approx(100.0, abs=0.5)
    assert CAL.byte_to_speed(CAL.speed_to_byte(0.08)) == pytest.approx(0.08, abs=0.0005)


def test_bad_calibration_names_the_field():
    with pytest.raises(ConfigError, match="calibration"):
        HandECalibration(count_open=200, count_closed=100)
