"""The Drake diagram's load-cell noise follows ``CascadeConfig.noise_seed``: the same seed gives
the same run whatever ran before it, another seed another run."""

import numpy as np

from biped_zmp.simulation.cascade import CascadeConfig, simulate_cascade


def _zmp(seed: int) -> np.ndarray:
    cfg = CascadeConfig(force_noise_std_N=0.5, noise_seed=seed, log_period_s=0.0009)
    return np.asarray(simulate_cascade(cfg, 0.2)["zmp"])[0]


def test_noise_seed_decides_the_draws():
    a, other, again = _zmp(1), _zmp(5), _zmp(1)
    np.testing.assert_array_equal(a, again)
    assert np.max(np.abs(a - other)) > 1e-4  # 0.5 N on 300 N cells moves the ZMP ~1e-3
