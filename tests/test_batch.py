"""The batched numpy fast path against the Drake diagram (the reference path)."""

import dataclasses

import numpy as np
import pytest

from biped_zmp.model.disturbances import FootLoad, PlatformStep
from biped_zmp.model.params import PrototypeParams
from biped_zmp.simulation import kernel
from biped_zmp.simulation.batch import BatchCascade, simulate_batch
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram


def _config(**kw):
    return CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 0.05)], log_period_s=0.9e-3, **kw)


# The saturated relay inner loop amplifies a roundoff difference about 12-fold per unsaturated
# sample (spectral radius 11.9, biped_zmp.controllers.inner_loop), so two paths that differ only in the
# order of floating-point operations agree to 1e-9 for some tens of milliseconds after the
# first disturbance and then only statistically.
EXACT_WINDOW_S = 0.085


def test_batch_of_one_equals_drake_diagram():
    """Same model functions, same fixed-step RK3, same update order: identical to roundoff
    until the saturated relay loop amplifies roundoff (its chatter sequence is chaotic), then
    the filtered ZMP stays within 2 % of the disturbance."""
    config = _config()
    batch = BatchCascade([config]).simulate(1.5)
    drake = build_cascade_diagram(config).simulate(1.5)
    assert batch.t.shape == drake.t.shape
    zb, zd = batch["zmp"][0, 0], drake["zmp"][0]
    early = batch.t < EXACT_WINDOW_S
    assert np.ptp(zd[early]) > 1e-3  # the window holds the start of the load step
    np.testing.assert_allclose(zb[early], zd[early], rtol=0, atol=1e-9)
    np.testing.assert_allclose(
        batch["state"][0][:, early], drake["state"][:, early], rtol=1e-9, atol=1e-9
    )
    shift = np.abs(zd).max()
    assert shift > 0.02
    assert np.abs(zb - zd).max() < 0.02 * shift


def test_copies_do_not_interact():
    """Each copy of a mixed batch (different trunk masses and platform steps) equals a batch of
    that copy alone, to roundoff: vectorised kernels of different lengths may round the last
    bit differently, which the relay loop's chatter later amplifies, so compare the first
    EXACT_WINDOW_S."""
    base = PrototypeParams()
    configs = []
    for mass, step in ((3.0, 0.0), (3.6, 0.02), (2.4, -0.01)):
        p = dataclasses.replace(base, trunk=dataclasses.replace(base.trunk, mass_kg=mass))
        configs.append(_config(prototype=p, platform_profiles=[PlatformStep(step, 0.0, 0.05)]))
    window = 0.05  # the platform steps start at t = 0: chatter from the first sample
    together = BatchCascade(configs).simulate(window)
    zmps = []
    for i, config in enumerate(configs):
        alone = BatchCascade([config]).simulate(window)
        np.testing.assert_allclose(together["state"][i], alone["state"][0], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(together["zmp"][i], alone["zmp"][0], rtol=0, atol=1e-10)
        zmps.append(alone["zmp"][0, 0, -1])
    assert len(set(np.round(zmps, 9))) == 3  # the copies really differ


def test_batch_rejects_mixed_controllers_and_noise():
    with pytest.raises(ValueError, match="closed_loop"):
        BatchCascade([_config(), _config(closed_loop=False)])
    with pytest.raises(ValueError, match="force_noise_std_N"):
        BatchCascade([_config(force_noise_std_N=1.0)])
    with pytest.raises(ValueError, match="at least one"):
        BatchCascade([])
    with pytest.raises(ValueError, match="duration_s"):
        BatchCascade([_config()]).simulate(-1.0)


# ------------------------------------------------------------------ the kernel backend
def test_simulate_batch_on_the_kernel_equals_each_copy_alone():
    """The kernel backend runs each copy as simulate_kernel does (same bits), with per-copy
    noise, one time grid, and a stopped copy padded with NaN after its stop."""
    base = PrototypeParams()
    configs = [
        _config(force_noise_std_N=1.0, noise_seed=3),
        _config(
            prototype=dataclasses.replace(base, trunk=dataclasses.replace(base.trunk, mass_kg=3.6))
        ),
        # A 0.05 rad platform step in 20 ms throws the true ZMP past the toe.
        _config(platform_profiles=[PlatformStep(0.05, 0.05, 0.02)]),
    ]
    log = simulate_batch(configs, 0.3, workers=1)
    assert log.outcomes is not None and [o.status for o in log.outcomes] == [
        "completed",
        "completed",
        "tipped",
    ]
    assert log["zmp"].shape == (3, 1, log.t.size)
    for i, config in enumerate(configs):
        alone = kernel.simulate_kernel(config, 0.3)
        n = alone.t.size if alone.outcome.completed else int(np.sum(log.t <= alone.outcome.time_s))
        np.testing.assert_array_equal(log["state"][i][:, :n], alone["state"][:, :n])
        assert np.all(np.isnan(log["zmp"][i, 0, n:]))
    assert n < log.t.size  # the tipped copy stopped early
    # The noisy copy differs from the quiet one with the same prototype.
    quiet = kernel.simulate_kernel(_config(), 0.3)
    assert np.abs(log["zmp"][0, 0] - quiet.zmp).max() > 1e-5


def test_simulate_batch_kernel_equals_the_batch_path_until_amplified():
    config = _config()
    k = simulate_batch([config], 0.2, workers=1, backend="kernel")
    b = simulate_batch([config], 0.2, workers=1, backend="batch")
    early = k.t < EXACT_WINDOW_S
    np.testing.assert_allclose(
        k["state"][0][:, early], b["state"][0][:, early], rtol=1e-9, atol=1e-9
    )
    assert b.outcomes is None


def test_simulate_batch_kernel_two_workers_equal_one():
    configs = [_config(force_noise_std_N=0.5, noise_seed=s) for s in range(3)]
    one = simulate_batch(configs, 0.05, workers=1)
    two = simulate_batch(configs, 0.05, workers=2)
    for name in one.signals:
        np.testing.assert_array_equal(one[name], two[name])


def test_simulate_batch_backend_is_checked():
    with pytest.raises(ValueError, match="backend"):
        simulate_batch([_config()], 0.01, backend="gpu")
    with pytest.raises(ValueError, match="mode"):
        simulate_batch([_config()], 0.01, backend="kernel", mode="scalar")
    with pytest.raises(ValueError, match="log_period_s"):
        simulate_batch([_config(), dataclasses.replace(_config(), log_period_s=0.0018)], 0.01)
    with pytest.raises(ValueError, match="log_signals"):
        simulate_batch([_config()], 0.01, log_signals=("torque",))
