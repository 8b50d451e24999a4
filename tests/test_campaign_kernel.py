"""Campaigns on the compiled loop against the batched path: a 200-sample summary within its
Monte Carlo error, and the load-cell noise's statistics against the Drake diagram's."""

import numpy as np
import pytest

from biped_zmp.experiments.campaign import (
    CampaignSpec,
    ParameterRanges,
    read_results,
    run_campaign,
    summarize,
)
from biped_zmp.simulation import kernel
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram

NO_NOISE = ParameterRanges(force_noise_max_N=0.0)


def _metric(runs, name):
    return np.array([r["metrics"][name] for r in runs.values() if r["metrics"][name] is not None])


@pytest.mark.slow
def test_kernel_campaign_summary_equals_the_batched_path_within_monte_carlo_error(tmp_path):
    """200 sampled prototypes on E1 (1 kg at the front, 9 s) on both paths, no noise (the
    batched path has none).  Each summary number of the kernel lies within two standard
    errors of the batched path's (the sampling error of 200 runs: std / sqrt(n) for means,
    sqrt(p (1 - p) / n) for fractions); being the same samples, the paths are much closer."""
    spec = CampaignSpec(scenarios=("E1",), n_samples=200, seed=7, chunk_size=25, ranges=NO_NOISE)
    paths = {}
    for path in ("kernel", "batch"):
        s = CampaignSpec(**{**spec.__dict__, "path": path})
        run_campaign(s, tmp_path / f"{path}.jsonl", max_workers=2)
        paths[path] = read_results(tmp_path / f"{path}.jsonl")[1]
        assert len(paths[path]) == 200
        assert all(r["path"] == path for r in paths[path].values())
    k, b = paths["kernel"], paths["batch"]
    for name in ("settling_time_s", "margin", "true_margin", "final_abs_error"):
        xk, xb = _metric(k, name), _metric(b, name)
        assert xk.size >= 150 and abs(xk.size - xb.size) <= 6, name
        se = np.std(xb, ddof=1) / np.sqrt(xb.size)
        print(f"{name}: kernel {xk.mean():.5g}, batch {xb.mean():.5g}, SE {se:.3g}")
        assert abs(xk.mean() - xb.mean()) < 2 * se, name
    for flag in ("stable", "fell"):
        pk = np.mean([r["metrics"][flag] for r in k.values()])
        pb = np.mean([r["metrics"][flag] for r in b.values()])
        se = max(np.sqrt(pb * (1 - pb) / 200), 1 / 200)
        assert abs(pk - pb) <= 2 * se, (flag, pk, pb)
    sk = summarize(tmp_path / "kernel.jsonl", small_gain=False)["scenarios"]["E1"]
    sb = summarize(tmp_path / "batch.jsonl", small_gain=False)["scenarios"]["E1"]
    assert sk["n_runs"] == sb["n_runs"] == 200
    assert sk["numerical_failures"] == sb["numerical_failures"] == 0


def test_load_cell_noise_has_the_drake_diagrams_statistics():
    """The kernel draws its own normal numbers (not the RandomSource's), held over each
    sample as the Drake diagram's: the measured ZMP's fluctuation at rest (zero without
    noise) has the same standard deviation.  One 5.5 s window's standard deviation scatters
    by about 9.4 % between realisations (measured over 40 seeds: the noise excites the relay
    loop's chatter in bursts), so 40 kernel runs against 4 Drake runs compare with a standard
    error of about 5 %; the test allows three."""

    def spread(log):
        return np.std(np.asarray(log["zmp"])[0][log.t > 0.5])

    def config(seed):
        return CascadeConfig(force_noise_std_N=3.0, noise_seed=seed, log_period_s=0.9e-3)

    mine = np.array([spread(kernel.simulate_kernel(config(s), 6.0)) for s in range(40)])
    drake = np.array([spread(build_cascade_diagram(config(s)).simulate(6.0)) for s in range(4)])
    quiet = kernel.simulate_kernel(CascadeConfig(log_period_s=0.9e-3), 6.0)
    print(f"zmp std from noise: kernel {mine.mean():.4g} (40 runs), Drake {drake} (4 runs)")
    assert drake.mean() > 1e-4
    # At rest the fluctuation is the noise's.  Without noise the relay loop still amplifies
    # the resting point's last-bit residual (its accelerations are 1e-29 rad/s^2, or exactly
    # zero, as fsolve's roundoff falls): 1.5e-5 here, 1 % of the noise's.
    assert spread(quiet) < 0.05 * mine.mean()
    assert abs(mine.mean() / drake.mean() - 1) < 0.15
