"""One outer-loop law on every backend, with an N-region schedule (Caballero et al. 2004,
sec. 10, three regions): the compiled law against the Python law sample by sample, the kernel
against the Drake diagram on an E6-like run through every region, and the batched path."""

from __future__ import annotations

import numpy as np
import pytest

from biped_zmp.controllers.outer_loop_law import outer_loop_law
from biped_zmp.controllers.zmp_controller import ZmpHinfController
from biped_zmp.design.chain import smart_gain_ratio
from biped_zmp.experiments.scenarios import static_zmp
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.params import PrototypeParams
from biped_zmp.simulation.batch import BatchCascade
from biped_zmp.simulation.cascade import (
    CascadeConfig,
    build_cascade_diagram,
    default_outer_loop_params,
    default_regulator,
)
from biped_zmp.simulation.kernel import simulate_cascade_kernel
from biped_zmp.simulation.kernel_outer import outer_loop_step

PROTOTYPE = PrototypeParams()
CENTRE = PROTOTYPE.trunk_smart.motor_angle_centre_rad
OFFSETS = (0.0, 125.0, 250.0)
SAMPLE_S = 0.9e-3
#: The saturated relay inner loop amplifies roundoff (tests/test_kernel.py): two backends
#: agree to 1e-9 for the first tens of milliseconds, then statistically.
EXACT_S = 0.05  # measured: the first 1e-9 difference at 72 ms


def _config(**outer) -> CascadeConfig:
    params = default_outer_loop_params(
        PROTOTYPE,
        switch_thresholds_motor_rad=(62.5, 187.5),
        switch_hysteresis_bands_motor_rad=(20.0, 20.0),
        **outer,
    )
    start = CENTRE + 250.0
    return CascadeConfig(
        prototype=PROTOTYPE,
        outer_loop=params,
        regulators=tuple(default_regulator() / smart_gain_ratio(CENTRE + o) for o in OFFSETS),
        zmp_reference=float(
            static_zmp(PROTOTYPE, PROTOTYPE.ankle_smart.motor_angle_centre_rad, start)
        ),
        foot_loads=[FootLoad(1.0, -0.08, 1.0, 5.0)],
        initial_trunk_motor_rad=start,
        log_period_s=SAMPLE_S,
    )


def _switches(log):
    a = log["active_regulator"][0]
    k = np.flatnonzero(np.diff(a)) + 1
    return [(int(a[i - 1]), int(a[i])) for i in k], log.t[k]


@pytest.mark.parametrize("transfer", ["observability", "conditioning", "none"])
def test_compiled_law_is_the_python_law(transfer):
    """A ZMP error sweeping the trunk through every region and back, fed to the compiled
    step and to the Python law: the same regions, set points and regulator states."""
    config = _config(bumpless_transfer=transfer, speed_limit_motor_rad_per_s=400.0)
    outer = ZmpHinfController(params=config.outer_loop, regulators=list(config.regulators))
    O = outer.law_constants()
    n = O.n
    x_py, x_nb, scratch, work = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    g_py = g_nb = CENTRE
    s_py = s_nb = 0.0
    a_py = a_nb = 0
    rows_py, rows_nb = [], []
    for t in np.arange(12000) * SAMPLE_S:
        zmp = 0.05 * np.sign(np.sin(2 * np.pi * 0.1 * t) + 1e-9)
        e = -(0.0 - zmp)  # error_sign -1 as the cascade's default parameters
        x_next = np.empty(n)
        g_py, s_py, a_py = outer_loop_law(O, t, g_py, s_py, a_py, 0.0, e, x_py, x_next)
        x_py = x_next
        g_nb, s_nb, _, a_nb = outer_loop_step(
            O, x_nb, scratch, work, t, SAMPLE_S, -1.0, 0.0, 0.0, True, zmp, 0.0, g_nb, s_nb, a_nb
        )
        rows_py.append([g_py, s_py, a_py, *x_py])
        rows_nb.append([g_nb, s_nb, a_nb, *x_nb])
    rows_py, rows_nb = np.array(rows_py), np.array(rows_nb)
    np.testing.assert_array_equal(rows_nb[:, 2], rows_py[:, 2])
    np.testing.assert_allclose(rows_nb, rows_py, rtol=1e-9, atol=1e-9)
    regions = set(rows_py[:, 2].astype(int).tolist())
    assert regions == {0, 1, 2}


@pytest.fixture(scope="module")
def n_region_runs():
    config = _config()
    return simulate_cascade_kernel(config, 9.0), build_cascade_diagram(config).simulate(9.0)


def test_kernel_runs_an_n_region_schedule_like_the_drake_diagram(n_region_runs):
    k, d = n_region_runs
    assert k.outcome.completed and d.outcome.completed
    np.testing.assert_allclose(k.t, d.t, rtol=0, atol=1e-12)
    early = k.t < EXACT_S
    for name in ("trunk_motor_reference", "zmp", "state"):
        np.testing.assert_allclose(k[name][:, early], d[name][:, early], rtol=1e-9, atol=1e-9)
    path_k, times_k = _switches(k)
    path_d, times_d = _switches(d)
    # Through every region inward under the load and outward after it.
    assert path_k == path_d == [(2, 1), (1, 0), (0, 1), (1, 2)]
    np.testing.assert_allclose(times_k, times_d, rtol=0, atol=0.01)
    zk, zd = k["zmp"][0], d["zmp"][0]
    print(
        f"kernel vs Drake, three regions: switch times {np.round(times_k, 4)} / "
        f"{np.round(times_d, 4)} s; largest ZMP difference {np.max(np.abs(zk - zd)):.2e} "
        f"(ZMP range {np.ptp(zd):.4f}); largest position set-point difference "
        f"{np.max(np.abs(k['trunk_motor_reference'][0] - d['trunk_motor_reference'][0])):.3f} "
        "motor rad"
    )
    assert np.max(np.abs(zk - zd)) <= 0.05 * np.ptp(zd)


def test_batched_path_runs_an_n_region_schedule_like_the_kernel():
    config = _config()
    duration = 2.5  # the first two switches
    k = simulate_cascade_kernel(config, duration)
    batch = BatchCascade([config, config])
    for mode in ("vectorized", "scalar"):
        log = batch.simulate(duration, mode=mode)
        for copy in range(2):
            active = log["active_regulator"][copy, 0]
            np.testing.assert_allclose(log.t, k.t, atol=1e-12)
            early = k.t < EXACT_S
            np.testing.assert_allclose(
                log["trunk_motor_reference"][copy][:, early],
                k["trunk_motor_reference"][:, early],
                rtol=1e-9,
                atol=1e-9,
            )
            sw_b = np.flatnonzero(np.diff(active)) + 1
            path_k, times_k = _switches(k)
            assert (
                [(int(active[i - 1]), int(active[i])) for i in sw_b]
                == path_k
                == [
                    (2, 1),
                    (1, 0),
                ]
            )
            np.testing.assert_allclose(log.t[sw_b], times_k, rtol=0, atol=0.01)
