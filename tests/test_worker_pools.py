"""The process pools of the impulse study and the sine sweep: their workers start fresh (a
fork server or spawn, not a fork of a caller that runs Drake's and numba's threads) and
return what the serial path returns, to the bit."""

import math
import multiprocessing
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from biped_zmp.experiments import impulse_study
from biped_zmp.sysid import sine_sweep
from biped_zmp.sysid.sine_point import SineExperimentConfig
from biped_zmp.util.processes import worker_context


def _recording(methods: list):
    """A ProcessPoolExecutor that notes the start method of each pool made."""

    class Recording(ProcessPoolExecutor):
        def __init__(self, *args, mp_context=None, **kwargs):
            ctx = multiprocessing.get_context() if mp_context is None else mp_context
            methods.append(ctx.get_start_method())
            super().__init__(*args, mp_context=mp_context, **kwargs)

    return Recording


def _run_fields(run) -> tuple:
    return (
        run.impulse_N_s,
        run.rotated,
        run.rotation_time_s,
        run.max_abs_true_zmp,
        run.max_abs_foot_angle_rad,
    )


def test_the_context_is_a_fresh_interpreters():
    assert worker_context().get_start_method() in ("forkserver", "spawn")


def test_the_duration_table_in_fresh_workers_is_the_serial_table(monkeypatch):
    """A 0.1 s push's thresholds, both loops (the default regulator: designed here and sent
    to the workers as its state-space matrices), serially and in two workers: every run the
    same to the bit."""
    methods = []
    monkeypatch.setattr(impulse_study, "ProcessPoolExecutor", _recording(methods))
    kw = dict(rel_tol=0.5, settle_s=0.3, peak_forces_N=(40.0, 55.0), trajectory_bound=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a grid/system_norm discrepancy note
        (serial,) = impulse_study.push_duration_table((0.1,), **kw)
        assert methods == []
        (pooled,) = impulse_study.push_duration_table((0.1,), jobs=2, **kw)
    assert methods and all(m in ("forkserver", "spawn") for m in methods)
    for a, b in ((serial.open_loop, pooled.open_loop), (serial.closed_loop, pooled.closed_loop)):
        assert (a.largest_survived_N_s, a.first_failing_N_s) == (
            b.largest_survived_N_s,
            b.first_failing_N_s,
        )
        fa = np.array([_run_fields(r) for r in a.runs], float)
        fb = np.array([_run_fields(r) for r in b.runs], float)
        assert np.array_equal(fa, fb, equal_nan=True)
    # Not a table any two runs share: the loops' thresholds differ and a push tipped the foot.
    assert serial.closed_loop.runs != serial.open_loop.runs
    assert any(r.rotated for r in serial.open_loop.runs)
    assert math.isfinite(serial.open_loop.first_failing_N_s)


@pytest.fixture(scope="module")
def tiny_sweep_config():
    return SineExperimentConfig(
        amplitudes_motor_rad=(20.0,),
        frequencies_rad_s=(3.0, 10.0),
        settle_time_s=1.0,
        min_measure_time_s=1.0,
    )


def test_the_sweep_in_fresh_workers_is_the_serial_sweep(monkeypatch, tiny_sweep_config):
    """Two points (no cache), in this process and in two workers: the same responses and
    quality indices to the bit."""
    methods = []
    monkeypatch.setattr(sine_sweep, "ProcessPoolExecutor", _recording(methods))
    serial = sine_sweep.identify_prototype(tiny_sweep_config, max_workers=1)
    assert methods == []
    pooled = sine_sweep.identify_prototype(tiny_sweep_config, max_workers=2)
    assert methods and all(m in ("forkserver", "spawn") for m in methods)
    for which in ("families", "families_motor", "servo"):
        assert np.array_equal(serial.response_array(which), pooled.response_array(which))
    assert np.array_equal(serial.fundamental_fraction, pooled.fundamental_fraction)
    assert np.array_equal(serial.residual_fraction, pooled.residual_fraction)
    g = serial.response_array()
    assert np.all(np.abs(g) > 0) and g[0, 0] != g[0, 1]
