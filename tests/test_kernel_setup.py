"""The compiled loop's set-up kept between runs (``simulation.kernel_setup``): what it keeps
by prototype object (resting points, plant constants, default outer loop) and the default
sensors' constants, reused only where they are the numbers a fresh build gives; and
``kernel_batch.run_into`` (a caller's log) against ``run_kernel``."""

import dataclasses
import math

import numpy as np
import pytest

pytest.importorskip("numba")

from biped_zmp.model.disturbances import FootLoad  # noqa: E402
from biped_zmp.model.params import PrototypeParams  # noqa: E402
from biped_zmp.model.prototype import resting_point  # noqa: E402
from biped_zmp.model.sensors import ForceSensorParams, sensor_constants  # noqa: E402
from biped_zmp.simulation import kernel, kernel_setup  # noqa: E402
from biped_zmp.simulation.cascade import CascadeConfig  # noqa: E402
from biped_zmp.simulation.kernel_batch import run_into  # noqa: E402
from biped_zmp.simulation.kernel_log import LOG_COLUMNS  # noqa: E402


def _config(prototype, **kw):
    return CascadeConfig(
        prototype=prototype, foot_loads=[FootLoad(1.0, 0.09, 0.05, 10.0)], log_period_s=0.9e-3, **kw
    )


def _heavier(p, factor):
    # A prototype whose trunk and foot differ (the foot's mass and inertia, not its geometry).
    return dataclasses.replace(
        p,
        trunk=dataclasses.replace(p.trunk, mass_kg=p.trunk.mass_kg * factor),
        foot=dataclasses.replace(p.foot, mass_kg=p.foot.mass_kg * factor),
    )


def _same(a, b):
    assert a.keys() == b.keys()
    for k in a:
        if isinstance(a[k], np.ndarray):
            assert np.array_equal(a[k], b[k]), k
        else:
            assert a[k] == b[k], k


def test_inputs_with_kept_set_up_equal_a_fresh_build():
    nominal = PrototypeParams()
    heavier = _heavier(nominal, 1.07)
    offset = {"initial_ankle_motor_rad": nominal.ankle_smart.motor_angle_centre_rad + 0.5}
    configs = [_config(nominal), _config(heavier), _config(nominal, **offset), _config(nominal)]
    kept = [kernel.kernel_inputs(c) for c in configs]
    for config, inputs in zip(configs, kept):
        kernel_setup._prototype_set_up.clear()
        kernel_setup._default_sensors.clear()
        _same(inputs, kernel.kernel_inputs(config))
    # A prototype's own resting point, not that of the one before it or of other angles.
    assert not np.array_equal(kept[0]["X0"], kept[1]["X0"])
    assert not np.array_equal(kept[0]["X0"], kept[2]["X0"])
    rest = resting_point(heavier)
    assert np.array_equal(kept[1]["X0"][:8], rest.plant_state)


def test_default_sensors_follow_the_foot_geometry():
    nominal = PrototypeParams()
    for foot in (
        dataclasses.replace(nominal.foot, mass_kg=7.0, inertia_about_com_kg_m2=0.007),
        dataclasses.replace(nominal.foot, rear_cell_position_m=-0.09),
        dataclasses.replace(nominal.foot, front_edge_position_m=0.11),
    ):
        config = _config(dataclasses.replace(nominal, foot=foot))
        S, steady = kernel_setup._sensor_chain(config)
        assert S == sensor_constants(ForceSensorParams(foot=foot))
        A, B, _ = ForceSensorParams(foot=foot).filter_state_space()
        assert np.array_equal(steady, np.linalg.solve(A, -B))


def test_run_into_a_callers_log_is_run_kernel():
    config = _config(PrototypeParams(), force_noise_std_N=0.5)
    inputs = kernel.kernel_inputs(config)
    duration_s = 0.5
    T = inputs["loop"][0]
    steps = int(math.floor(duration_s / T + 1e-9))
    log = np.full((LOG_COLUMNS, steps + 2), np.nan)
    rows = run_into(inputs, steps, 1, log)[0]
    alone = kernel.run_kernel(inputs, duration_s, T)
    assert rows == alone.t.size
    assert np.array_equal(log[0, :rows], alone.t)
    for name, cols in kernel.KERNEL_SIGNALS.items():
        assert np.array_equal(log[cols, :rows], alone.signals[name]), name
