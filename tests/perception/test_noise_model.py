import numpy as np

from unsnap.geometry.se3 import matrix_to_rotvec
from unsnap.perception.noise_model import MEASURED


def test_perturbation_has_the_measured_statistics():
    rng = np.random.default_rng(0)
    T = np.eye(4)
    T[:3, 3] = [0.1, -0.05, 0.5]
    samples = [MEASURED.perturb(T, rng) for _ in range(4000)]
    dp = np.array([s[:3, 3] - T[:3, 3] for s in samples])
    np.testing.assert_allclose(dp.std(axis=0), MEASURED.position_std_m, rtol=0.08)
    np.testing.assert_allclose(dp.mean(axis=0), 0.0, atol=3e-5)
    angles = np.array([np.linalg.norm(matrix_to_rotvec(s[:3, :3])) for s in samples])
    assert (
        abs(np.sqrt(np.mean(angles**2)) - MEASURED.orientation_std_rad)
        < 0.08 * MEASURED.orientation_std_rad
    )
    for s in samples[:10]:
        np.testing.assert_allclose(s[:3, :3].T @ s[:3, :3], np.eye(3), atol=1e-12)


def test_lateral_jitter_is_the_pixel_jitter_back_projected():
    # At the measurement's distance and lens it reproduces the measured lateral jitter.
    x, y = MEASURED.lateral_std_m(0.42, 1400.0)
    np.testing.assert_allclose([x, y], MEASURED.position_std_m[:2], rtol=0.05)
    x2, _ = MEASURED.lateral_std_m(0.84, 1400.0)
    assert x2 == 2 * x
