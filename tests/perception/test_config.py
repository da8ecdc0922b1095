import pytest

from unsnap.errors import ConfigError
from unsnap.perception.config import HandTrackerConfig, load_tracker_config


def _write(tmp_path, text):
    p = tmp_path / "teleop.yaml"
    p.write_text(text)
    return p


def test_defaults_and_a_partial_file(tmp_path):
    p = _write(
        tmp_path,
        "hand_tracking:\n  mirrored: true\n  filter:\n    position: {min_cutoff_hz: 0.8, beta: 2.0}\n",
    )
    cfg = load_tracker_config(p)
    assert cfg.mirrored and cfg.filter.position.min_cutoff_hz == 0.8
    assert cfg.filter.orientation == HandTrackerConfig().filter.orientation
    assert load_tracker_config(_write(tmp_path, "other: 1\n")) == HandTrackerConfig()


@pytest.mark.parametrize(
    ("text", "field", "allowed"),
    [
        (
            "hand_tracking:\n  filter:\n    position: {min_cutoff_hz: -1}\n",
            "hand_tracking.filter.position.min_cutoff_hz",
            "greater than 0",
        ),
        ("hand_tracking:\n  depth: {window_px: 8}\n", "hand_tracking.depth", "odd"),
        (
            "hand_tracking:\n  landmarks: {max_num_hands: 3}\n",
            "hand_tracking.landmarks.max_num_hands",
            "less than or equal to 2",
        ),
        ("hand_tracking:\n  hand: both\n", "hand_tracking.hand", "'left', 'right' or 'any'"),
        (
            "hand_tracking:\n  grip: {close_below_m: 0.06, open_above_m: 0.05}\n",
            "hand_tracking.grip",
            "hysteresis",
        ),
        (
            "hand_tracking:\n  stale_after_seconds: 1\n",
            "hand_tracking.stale_after_seconds",
            "Extra inputs",
        ),
        ("hand_tracking:\n  hand_scale_range: [1.2, 1.5]\n", "hand_tracking", "0 < low < 1 < high"),
    ],
)
def test_errors_name_the_file_the_field_and_what_is_allowed(tmp_path, text, field, allowed):
    p = _write(tmp_path, text)
    with pytest.raises(ConfigError) as e:
        load_tracker_config(p)
    assert e.value.source == str(p) and e.value.field == field
    assert allowed in str(e.value)
