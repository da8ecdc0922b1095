"""finite_vector's float fast path gives the numpy reduction's answer on every input kind."""

import numpy as np
import pytest

from unsnap.control.input_check import finite_vector
from unsnap.control.wrench_guard import GuardLevel, WrenchGuard


def _reference(x, n):
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        return False
    return a.shape == (n,) and bool(np.isfinite(a).all())


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_one_non_finite_entry_anywhere_is_refused(bad):
    for n in (3, 6, 7):
        for i in range(n):
            x = np.linspace(-1.0, 1.0, n)
            x[i] = bad
            assert not finite_vector(x, n)
            assert not finite_vector(x.tolist(), n)
        assert finite_vector(np.linspace(-1.0, 1.0, n), n)


def test_agrees_with_the_numpy_check_on_shapes_dtypes_and_views():
    rng = np.random.default_rng(0)
    cases = [
        np.zeros(7),
        np.zeros((7, 1)),
        np.zeros((1, 7)),
        np.zeros(8),
        np.zeros(()),
        np.arange(7),  # ints
        np.zeros(7, dtype=np.float32),
        np.full(7, 1e308),
        np.zeros(14)[::2],  # a strided view
        rng.normal(size=7),
        [0.0] * 7,
        (1, 2, 3, 4, 5, 6, 7),
        "seven",
        [[0.0] * 7],
        None,
    ]
    for x in cases:
        assert finite_vector(x, 7) == (x is not None and _reference(x, 7)), x


def test_guard_state_is_immutable():
    s = WrenchGuard().assess([0.0, 70.0, 0.0, 0.0, 0.0, 1.0])
    assert s.level is GuardLevel.BLOCK and s.force_dir == (0.0, 1.0, 0.0)
    with pytest.raises(AttributeError):
        s.level = GuardLevel.OK  # type: ignore[misc]
