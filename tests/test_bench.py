"""The fast simulation paths against the reference path, and the benchmark harness.

Reference: the Drake diagram of :func:`biped_zmp.simulation.cascade.build_cascade_diagram`
(fixed-step RK3, Python LeafSystems).  Fast paths: the C++ variant
(:mod:`biped_zmp.simulation.cxx`), the batch path in floats and vectorised
(:mod:`biped_zmp.simulation.batch`), and the python-control peer
(:mod:`biped_zmp.bench.peer_python_control`).

Stated tolerance (as in tests/test_batch.py): the saturated relay inner loop amplifies a
roundoff difference about 12-fold per unsaturated sample (spectral radius 11.9), so paths
whose arithmetic differs only in rounding (a symbolic expression evaluated in C++, a matrix
product instead of a sum) agree to 1e-9 until a disturbance sets the loop chattering
(measured: to 1e-14 until a few samples after the load, 1e-9 until 3-50 ms after it), and
afterwards statistically: the filtered ZMP within 3 % of the disturbance.  Paths with the
same arithmetic (batch in floats and vectorised) agree to 1e-9 for EXACT_WINDOW_S.
"""

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import control as ct
import numpy as np
import pytest
from pydrake.autodiffutils import ExtractValue, InitializeAutoDiff
from pydrake.systems.analysis import Simulator

from biped_zmp.bench.benchmarks import (
    bench_campaign,
    bench_kernel_batch,
    bench_kernel_sweep,
    identification_sweep,
    perturbed_configs,
    plan_sweep,
    sweep_windows,
)
from biped_zmp.bench.peer_python_control import run_peer
from biped_zmp.bench.suite import TARGETS, run_benchmarks
from biped_zmp.controllers.inner_loop import SlidingModeController
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import PrototypeScalars, evaluate_prototype, static_equilibrium_state
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator
from biped_zmp.simulation.batch import BatchCascade, simulate_batch
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram
from biped_zmp.sysid import identification

LOAD_TIME_S = 0.05
EXACT_WINDOW_S = 0.085


def _config(**kw):
    return CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, LOAD_TIME_S)], log_period_s=0.9e-3, **kw)


@pytest.fixture(scope="module")
def reference():
    return build_cascade_diagram(_config()).simulate(1.0)


def _statistically_equal(t, z_ref, z_fast, fraction=0.03):
    shift = np.abs(z_ref).max()
    assert shift > 0.02  # the load step is in the run
    assert np.abs(z_fast - z_ref).max() < fraction * shift


def _before_load(t):
    return t < LOAD_TIME_S


# ---------------------------------------------------------------------- float fast path
def test_float_path_of_evaluate_prototype_equals_generic_path():
    """The plant's float fast path (Python floats, plain branches) against the same function
    on AutoDiffXd (pydrake.math, where_greater): the same operations, the same values."""
    p = PrototypeParams()
    K = PrototypeScalars(p)
    rng = np.random.default_rng(3)
    x0 = static_equilibrium_state(p, 50.0, 270.0)
    for _ in range(20):
        x = x0 + rng.normal(size=8) * [300, 300, 0.01, 0.01, 50, 50, 0.5, 0.5]
        u, plat = rng.normal(size=2) * 10, rng.normal(size=3) * [0.1, 0.5, 3]
        loads = [1.0, 0.09, 0.5, -0.05]
        fast = evaluate_prototype(K, x, u, plat, loads)
        ad = evaluate_prototype(K, InitializeAutoDiff(x).ravel(), u, plat, loads)
        for key in ("xdot", "cells"):
            np.testing.assert_allclose(
                ExtractValue(np.array(ad[key])).ravel(), np.array(fast[key]), rtol=1e-14, atol=0
            )


# ------------------------------------------------------------------------- C++ variant
def test_symbolic_estimator_equals_python_estimator():
    from biped_zmp.simulation.cxx import ESTIMATOR_OUTPUTS, symbolic_estimator  # compiles

    est = ForceSensorZmpEstimator(ForceSensorParams(), initial_cell_forces_N=(140.0, 150.0))
    cxx = symbolic_estimator(est)
    ce, cc = est.CreateDefaultContext(), cxx.CreateDefaultContext()
    x0 = ce.get_continuous_state_vector().CopyToVector()
    rng = np.random.default_rng(0)
    for trial in range(5):
        x = x0 + rng.normal(size=x0.size) * 20.0
        if trial == 4:
            x[:8] = 0.5  # unloaded foot: the hold branch
        forces, noise = rng.normal(size=2) * 30 + 150, rng.normal(size=2)
        ce.SetContinuousState(x)
        cc.SetContinuousState(x - x0)  # the C++ state is the deviation from x0
        for ctx, sys_ in ((ce, est), (cc, cxx)):
            sys_.GetInputPort("load_cell_forces").FixValue(ctx, forces)
            sys_.GetInputPort("force_noise").FixValue(ctx, noise)
        np.testing.assert_allclose(
            cxx.EvalTimeDerivatives(cc).CopyToVector(),
            est.EvalTimeDerivatives(ce).CopyToVector(),
            rtol=1e-12,
            atol=1e-9,
        )
        for name, _ in ESTIMATOR_OUTPUTS:
            np.testing.assert_allclose(
                cxx.GetOutputPort(name).Eval(cc),
                est.GetOutputPort(name).Eval(ce),
                rtol=1e-12,
                atol=1e-12,
            )


def test_symbolic_sliding_mode_law_equals_control():
    from biped_zmp.simulation.cxx import symbolic_sliding_mode  # compiles

    smc = SlidingModeController()
    cxx = symbolic_sliding_mode(smc)
    rng = np.random.default_rng(1)
    for _ in range(10):
        ref = np.array([50, 270, 0, 0, 0, 0]) + rng.normal(size=6) * [5, 30, 20, 50, 100, 100]
        state = np.array([50, 270, 0, 0]) + rng.normal(size=4) * [2, 3, 30, 30]
        sim = Simulator(cxx)
        ctx = sim.get_mutable_context()
        cxx.GetInputPort("motor_reference").FixValue(ctx, ref)
        cxx.GetInputPort("motor_state").FixValue(ctx, state)
        np.testing.assert_array_equal(cxx.GetOutputPort("motor_voltage_V").Eval(ctx), 0.0)
        sim.AdvanceTo(1e-6)  # the zero-order hold samples at t = 0
        expected = smc.control(ref, state)
        np.testing.assert_allclose(
            cxx.GetOutputPort("motor_voltage_V").Eval(ctx), expected[:2], rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(
            cxx.GetOutputPort("sliding_variables").Eval(ctx), expected[2:], rtol=1e-12, atol=1e-12
        )


def test_cxx_cascade_matches_reference_diagram(reference):
    """Same loop, ports, loggers and time grid; same trajectory to 1e-9 until the load sets
    the relay loop chattering, then statistically (stated tolerance above)."""
    from biped_zmp.simulation.cxx import build_cascade_diagram_cxx  # compiles

    fast = build_cascade_diagram_cxx(_config()).simulate(1.0)
    np.testing.assert_array_equal(fast.t, reference.t)
    assert set(fast.signals) == set(reference.signals)
    early = _before_load(reference.t)
    np.testing.assert_allclose(
        fast["state"][:, early], reference["state"][:, early], rtol=1e-9, atol=1e-9
    )
    np.testing.assert_allclose(fast["zmp"][0, early], reference["zmp"][0, early], rtol=0, atol=1e-9)
    for name in ("foot_loads", "platform_motion", "ankle_reference"):
        np.testing.assert_array_equal(fast[name], reference[name])
    _statistically_equal(reference.t, reference["zmp"][0], fast["zmp"][0])


def test_cxx_cascade_rejects_noise():
    from biped_zmp.simulation.cxx import build_cascade_diagram_cxx  # compiles

    with pytest.raises(ValueError, match="force_noise_std_N"):
        build_cascade_diagram_cxx(_config(force_noise_std_N=1.0))


# -------------------------------------------------------------------------- batch path
def test_scalar_and_vectorized_batch_agree_and_match_drake(reference):
    """The float path and the numpy path of one copy: the same operations, so equal to 1e-9
    for EXACT_WINDOW_S; the vectorised one against the Drake diagram as in test_batch."""
    cascade = BatchCascade([_config()])
    scalar = cascade.simulate(1.0, mode="scalar")
    vector = cascade.simulate(1.0, mode="vectorized")
    np.testing.assert_array_equal(scalar.t, vector.t)
    np.testing.assert_array_equal(scalar.t, reference.t)
    exact = scalar.t < EXACT_WINDOW_S
    for name in ("state", "zmp", "true_zmp", "motor_voltage_V", "trunk_motor_reference"):
        np.testing.assert_allclose(
            scalar[name][0][:, exact], vector[name][0][:, exact], rtol=1e-9, atol=1e-9
        )
        np.testing.assert_allclose(
            vector[name][0][:, exact], reference[name][:, exact], rtol=1e-9, atol=1e-9
        )
    _statistically_equal(reference.t, reference["zmp"][0], vector["zmp"][0, 0], 0.02)
    _statistically_equal(reference.t, reference["zmp"][0], scalar["zmp"][0, 0], 0.02)


def test_vectorized_copies_do_not_interact():
    base = PrototypeParams()
    configs = [
        _config(
            prototype=dataclasses.replace(base, trunk=dataclasses.replace(base.trunk, mass_kg=m))
        )
        for m in (3.0, 3.3, 2.7)
    ]
    together = BatchCascade(configs).simulate(0.06, mode="vectorized")
    for i, config in enumerate(configs):
        alone = BatchCascade([config]).simulate(0.06, mode="scalar")
        np.testing.assert_allclose(together["state"][i], alone["state"][0], rtol=1e-9, atol=1e-9)


def test_batch_log_signals_and_mode_checks():
    cascade = BatchCascade([_config()])
    log = cascade.simulate(0.01, log_signals=("zmp",))
    assert set(log.signals) == {"zmp"}
    with pytest.raises(ValueError, match="log_signals"):
        cascade.simulate(0.01, log_signals=("nope",))
    with pytest.raises(ValueError, match="mode"):
        cascade.simulate(0.01, mode="fast")


def test_excited_batch_scalar_equals_vectorized():
    """The identification experiment (trunk excitation, outer loop off) in both modes."""
    configs = [CascadeConfig(closed_loop=False, log_period_s=0.9e-3) for _ in range(2)]
    exc = ([50.0, 100.0], [5.0, 20.0])
    cascade = BatchCascade(configs, trunk_excitation=exc)
    a = cascade.simulate(0.05, mode="scalar")
    b = cascade.simulate(0.05, mode="vectorized")
    np.testing.assert_allclose(a["state"], b["state"], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(
        a["trunk_motor_reference"], b["trunk_motor_reference"], rtol=1e-12, atol=1e-9
    )


def test_perturbed_configs_are_seeded_and_within_spread():
    a, b = perturbed_configs(5, seed=4), perturbed_configs(5, seed=4)
    base = PrototypeParams()
    for ca, cb in zip(a, b):
        assert ca.prototype == cb.prototype
        r = ca.prototype.trunk.mass_kg / base.trunk.mass_kg
        assert 0.9 <= r <= 1.1
    assert len({c.prototype.trunk.mass_kg for c in a}) == 5


def test_simulate_batch_two_workers_equals_one():
    configs = perturbed_configs(4, seed=1)
    one = simulate_batch(configs, 0.02, workers=1, mode="vectorized")
    two = simulate_batch(configs, 0.02, workers=2, mode="vectorized")
    np.testing.assert_allclose(one["state"], two["state"], rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------------ the peer (b)
def test_python_control_peer_matches_reference(reference):
    t, zmp, states = run_peer(1.0, _config())
    np.testing.assert_allclose(t, reference.t, rtol=0, atol=1e-12)
    early = _before_load(t)
    np.testing.assert_allclose(states[:, early], reference["state"][:, early], rtol=1e-9, atol=1e-9)
    _statistically_equal(t, reference["zmp"][0], zmp)


# -------------------------------------------------------------------- the sweep (c)
def test_sweep_plan_covers_every_point_once():
    w = np.logspace(-1, math.log10(30.0), 20)
    windows = sweep_windows(w)
    for (t0, n, t1), wi in zip(windows, w):
        assert n >= 1 and t1 - t0 >= 4.0 - 1e-9
        assert abs((t1 - t0) * wi / (2 * math.pi) - n) < 1e-9  # whole periods
    points = [(a, wi, windows[j][2]) for j, wi in enumerate(w) for a in (20, 50, 100)]
    jobs, makespan = plan_sweep(points, 2)
    covered = sorted(i for _, idx, _ in jobs for i in idx)
    assert covered == list(range(len(points)))
    assert all(d >= max(points[i][2] for i in idx) for _, idx, d in jobs)
    total = sum(len(idx) for _, idx, _ in jobs)
    assert total == 60 and makespan > 0


def test_quick_sweep_reads_eq9_at_low_frequency():
    """At 2 rad/s and small amplitude the inner loop follows (servo ~ 1) and the plant's
    response is eq. 9's within 10 % (README: model within 0.1 dB of eq. 9 up to 2 rad/s,
    the ankle coupling adds a few per cent at small amplitude)."""
    sweep = identification_sweep(
        (20.0, 100.0), [2.0, 30.0], workers=1, settle_time_s=1.0, min_measure_time_s=1.0
    )
    assert sweep["points"] == 4 and len(sweep["rows"]) == 4
    eq9 = ct.tf([7.1, 0.0, -144.1], [1.0, 86.2, 3718.0, 93908.0, 1.185e6])
    g9 = complex(eq9(2.0j))
    row = next(
        r for r in sweep["rows"] if r["frequency_rad_s"] == 2.0 and r["amplitude_motor_rad"] == 20.0
    )
    servo = complex(*row["servo"])
    assert abs(servo - 1) < 0.02
    g = complex(*row["g_motor"])
    assert abs(g / g9 - 1) < 0.1


# ------------------------------------------------------------------ the harness itself
def test_run_benchmarks_quick_writes_json(tmp_path):
    out = tmp_path / "bench.json"
    report = run_benchmarks(out, quick=True, parts="ab", print_table=False)
    data = json.loads(out.read_text())
    assert data["machine"]["cores"] >= 1 and "drake" in data["machine"]
    figs = data["figures"]
    for key in (
        "a_e1_real_time_factor",
        "a_e1_rtf_drake_reference",
        "a_e1_rtf_drake_cxx",
        "a_e1_rtf_batch_scalar",
        "b_peer_rtf",
        "a_over_b",
    ):
        assert figs[key]["value"] > 0 and figs[key]["unit"]
    assert figs["a_e1_real_time_factor"]["target"] == ">= 25"
    assert set(TARGETS) >= {"a_over_b", "c_sweep_wall_s"}
    # The kernel's figures in the same run as the peer; a smoke run skips the cold compile.
    for key in ("kernel_rtf", "kernel_over_peer", "kernel_compile_warm_s"):
        assert figs[key]["value"] > 0, key
    assert figs["kernel_over_peer"]["value"] == pytest.approx(
        figs["kernel_rtf"]["value"] / figs["b_peer_rtf"]["value"]
    )
    assert figs["kernel_rtf"]["target"] == ">= 1000"
    # The loop's sample beside its floor, measured the same way: the loop takes three plant
    # evaluations per sample, the floor one, so the loop cannot be under the floor.
    assert figs["kernel_ns_per_sample"]["value"] > figs["kernel_floor_ns_per_sample"]["value"]
    assert set(TARGETS) >= {
        "kernel_rtf",
        "kernel_over_peer",
        "kernel_sweep_wall_s",
        "kernel_batch_copy_s_per_wall_s",
        "campaign_10000_wall_s",
        "e_reproduce_wall_s",
        "cli_help_wall_s",
    }
    assert "kernel_compile_cold_s" not in figs
    assert report["figures"].keys() == figs.keys()


def test_batch_sweep_point_matches_drake_identification_experiment():
    """One sweep point on the batch path against identification.py's Drake experiment
    (C++ Sine set point, fixed-step RK2): the same G_ref and G_motor within 0.5 % and 0.3 deg
    (the integrators differ; identification.py measured RK2 against error control to 1.5e-3).
    On the full default sweep the two agree at 0.1 rad/s to 0.01 dB and 0.1 deg."""
    a, w = 50.0, 5.0
    cfg = identification.SineExperimentConfig(
        amplitudes_motor_rad=(a,), frequencies_rad_s=(w,), settle_time_s=1.0, min_measure_time_s=1.0
    )
    drake = identification.run_prototype_sine_point(a, w, cfg)
    sweep = identification_sweep((a,), [w], workers=1, settle_time_s=1.0, min_measure_time_s=1.0)
    row = sweep["rows"][0]
    for mine, theirs in (
        (complex(*row["g_ref"]), drake.g_ref),
        (complex(*row["g_motor"]), drake.g_motor),
    ):
        assert abs(abs(mine) / abs(theirs) - 1) < 5e-3
        assert abs(np.degrees(np.angle(mine / theirs))) < 0.3


def test_benchmark_scripts_are_thin_wrappers_of_the_package(tmp_path):
    """benchmarks/*.py run the installed package (no file of the source tree is loaded by
    path): run.py is ``biped-zmp bench``, peer_python_control.py times the peer."""
    root = Path(__file__).resolve().parents[1]
    opts = dict(cwd=tmp_path, capture_output=True, text=True, timeout=600)
    peer = subprocess.run(
        [sys.executable, str(root / "benchmarks" / "peer_python_control.py"), "0.05"], **opts
    )
    assert peer.returncode == 0, peer.stderr
    assert "python-control peer: 0.05 s simulated" in peer.stdout
    run = subprocess.run(
        [
            sys.executable,
            str(root / "benchmarks" / "run.py"),
            "--quick",
            "--parts",
            "b",
            "--out",
            str(tmp_path / "bench"),
        ],
        **opts,
    )
    assert run.returncode == 0, run.stderr
    assert "b_peer_rtf" in run.stdout
    assert json.loads((tmp_path / "bench" / "bench.json").read_text())["figures"]["b_peer_rtf"]
    for path in (root / "biped_zmp" / "bench").glob("*.py"):
        assert "spec_from_file_location" not in path.read_text(), path


def test_kernel_sweep_batch_and_campaign_benchmarks_run_small():
    sweep = bench_kernel_sweep(workers=1, quick=True)
    assert sweep["points"] == 9 and sweep["wall_s"] > 0 and "RK3" in sweep["integration"]
    batch = bench_kernel_batch(n=3, duration_s=0.5, workers=1, repeats=1)
    assert batch["completed"] == 3 and batch["copy_s_per_wall_s"] > 0
    camp = bench_campaign(n_samples=6, duration_s=0.5, workers=1)
    assert camp["runs"] == 6 and camp["paths"] == ["kernel"]
    assert 0.0 < camp["first_records_s"] <= camp["wall_s"]
