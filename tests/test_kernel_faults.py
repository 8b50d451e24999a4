"""Load-cell faults, PlatformProfile and foot-load placement on the compiled loop against the
Drake diagram (biped_zmp.simulation.kernel)."""

import numpy as np
import pytest

pytest.importorskip("numba")

from biped_zmp.model.disturbances import FootLoad, PlatformProfile  # noqa: E402
from biped_zmp.model.sensor_faults import LoadCellFault  # noqa: E402
from biped_zmp.simulation import kernel  # noqa: E402
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram  # noqa: E402

SAMPLE_S = 0.9e-3
START_S = 0.0505  # between two samples (56.1 of them): the injector moves it to the next one
# The relay loop amplifies roundoff about 12-fold per unsaturated sample (tests/test_kernel.py):
# the paths agree to 1e-9 for some tens of milliseconds after a disturbance.
EXACT_S = 0.08

FAULTS = {
    "dropout": LoadCellFault("front", "dropout", START_S, 0.2),
    # Latched one sample before the load lands, so that the held reading misses it: latched
    # after, it equals the moving reading to within the relay's roundoff and the check below
    # that the fault changed the ZMP measured roundoff, not the fault.
    "stuck": LoadCellFault("front", "stuck", START_S - SAMPLE_S),
    "saturate": LoadCellFault("front", "saturate", START_S, saturation_N=5.0),
    "noise_burst": LoadCellFault("rear", "noise_burst", START_S, 0.3, noise_std_N=20.0, seed=7),
}


def _compare(config, duration_s, exact_s=EXACT_S):
    k = kernel.simulate_kernel(config, duration_s)
    d = build_cascade_diagram(config).simulate(duration_s)
    assert k.outcome.status == d.outcome.status
    np.testing.assert_allclose(k.t, d.t, rtol=0, atol=1e-12)
    early = k.t < exact_s
    for name in ("state", "zmp", "motor_voltage_V", "trunk_motor_reference", "foot_loads"):
        np.testing.assert_allclose(
            k[name][:, early], d[name][:, early], rtol=1e-9, atol=1e-9, err_msg=name
        )
    return k, d


@pytest.mark.parametrize("name", sorted(FAULTS))
def test_load_cell_faults_equal_the_injector(name):
    # A 1 kg load on the toe at the same instant: the fault acts on a moving reading.
    config = CascadeConfig(
        foot_loads=[FootLoad(1.0, 0.09, START_S)], faults=[FAULTS[name]], log_period_s=SAMPLE_S
    )
    k, d = _compare(config, 0.12)
    # The fault changed the measured ZMP (else the comparison shows nothing).
    plain = kernel.simulate_kernel(
        CascadeConfig(foot_loads=config.foot_loads, log_period_s=SAMPLE_S), 0.12
    )
    plain_zmp = np.interp(k.t, plain.t, plain.zmp)
    assert np.abs(k.zmp - plain_zmp)[k.t < EXACT_S].max() > 2e-5


def test_non_finite_reading_stops_both_paths_at_the_injector():
    config = CascadeConfig(
        faults=[LoadCellFault("rear", "non_finite", START_S)], log_period_s=SAMPLE_S
    )
    k = kernel.simulate_kernel(config, 0.2)
    d = build_cascade_diagram(config).simulate(0.2)
    assert k.outcome.status == d.outcome.status == "numerical_failure"
    assert k.outcome.system == d.outcome.system == "load_cell_fault_injector"
    assert k.outcome.time_s == pytest.approx(d.outcome.time_s, abs=1e-12)
    assert k.outcome.time_s == pytest.approx(57 * SAMPLE_S, abs=1e-12)  # START_S on the grid


def test_platform_profile_equals_the_drake_source():
    profile = PlatformProfile([0.03, 0.1, 0.2, 0.5], [0.0, 0.004, -0.002, 0.0])
    config = CascadeConfig(platform_profiles=[profile], log_period_s=SAMPLE_S)
    # The cubic is evaluated in other operations than Drake's (equal to roundoff), and the
    # motion starts at 0.03 s: 20 ms of agreement before the relay loop amplifies it.
    k, d = _compare(config, 0.1, exact_s=0.05)
    assert k.outcome.completed
    assert np.ptp(d["platform_motion"][0][k.t < 0.05]) > 1e-4
    np.testing.assert_allclose(k["platform_motion"], d["platform_motion"], rtol=0, atol=1e-13)


@pytest.mark.parametrize("shape", ["ramp", "cosine"])
def test_foot_load_placement_equals_the_drake_source(shape):
    load = FootLoad(1.5, 0.08, 0.03, placement_s=0.04, placement_shape=shape)
    config = CascadeConfig(foot_loads=[load], log_period_s=SAMPLE_S)
    k, d = _compare(config, 0.1, exact_s=0.06)
    np.testing.assert_array_equal(k["foot_loads"], d["foot_loads"])
    mass = k["foot_loads"][0]
    assert np.sum((mass > 0.01) & (mass < 1.49)) >= 40  # 44 samples on the way
