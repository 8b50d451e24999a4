"""The batched numpy fast path against the Drake diagram (the reference path)."""

import dataclasses

import numpy as np
import pytest

from biped_zmp.model.disturbances import FootLoad, PlatformStep
from biped_zmp.model.params import PrototypeParams
from biped_zmp.simulation.batch import BatchCascade
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram


def _config(**kw):
    return CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 0.05)], log_period_s=0.9e-3, **kw)


# The saturated relay inner loop amplifies a roundoff difference about 12-fold per unsaturated
# sample (spectral radius 11.9, biped_zmp.control.inner_loop), so two paths that differ only in the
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
