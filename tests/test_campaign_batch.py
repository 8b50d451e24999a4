"""A campaign task's runs on the compiled loop against one run at a time: the configuration
from the scenario's once (``campaign_setup``) against ``scenario_to_config`` on each sample,
the run into the process's log with compiled metrics (``campaign_kernel``,
``campaign_metrics``) against ``simulate_kernel`` and the Python ``run_metrics``: the same
records, bit for bit."""

import dataclasses

import numpy as np
import pytest

from biped_zmp.experiments import campaign_setup
from biped_zmp.experiments.campaign import (
    SCENARIO_ALIASES,
    CampaignSpec,
    ParameterRanges,
    run_chunk,
    sample_prototypes,
)
from biped_zmp.experiments.campaign_metrics import _median_spacing, log_metrics, run_metrics
from biped_zmp.experiments.campaign_results import run_record
from biped_zmp.experiments.campaign_setup import (
    campaign_config,
    error_outcome,
    nominal_outer_loop,
    scenario_info,
    task_scenario,
)
from biped_zmp.simulation.kernel import regulator_key, simulate_kernel
from biped_zmp.simulation.monitors import RunOutcome
from biped_zmp.util.jsonio import to_jsonable

NO_NOISE = ParameterRanges(force_noise_max_N=0.0)

_REGULATOR_FIELDS = ("regulator_centre", "regulator_end")


def _same_config(a, b):
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name in _REGULATOR_FIELDS:
            assert regulator_key(x) == regulator_key(y), f.name
        elif f.name == "regulators":
            assert (x is None) == (y is None), f.name
            if x is not None:
                assert [regulator_key(r) for r in x] == [regulator_key(r) for r in y]
        else:
            assert x == y, f.name


@pytest.mark.parametrize("name", sorted(SCENARIO_ALIASES))
def test_config_from_the_scenarios_once_is_scenario_to_config_on_the_sample(name):
    # Every built-in scenario (E6 has no reference: the sample's static ZMP), both paths.
    spec = CampaignSpec(scenarios=(name,), n_samples=50, seed=3)
    scenario = task_scenario(spec, name)
    for sample in sample_prototypes(spec, [0, 17, 42]):
        for batch in (False, True):
            fast = campaign_config(spec, scenario, sample, batch=batch)
            full = campaign_setup._full_config(spec, scenario, sample, batch)
            _same_config(fast, full)
            assert fast.prototype is sample.prototype


def _one_at_a_time(spec, name, sample_ids):
    """The records of ``run_chunk`` on the kernel, one ``simulate_kernel`` run and the
    Python metrics per sample, the configuration from ``scenario_to_config``."""
    scenario = task_scenario(spec, name)
    duration = spec.duration_s if spec.duration_s is not None else scenario.duration_s
    info = scenario_info(scenario, duration)
    outer = nominal_outer_loop(scenario)
    limits = (outer.trunk_min_motor_rad, outer.trunk_max_motor_rad)
    out = []
    for s in sample_prototypes(spec, sample_ids):
        try:
            cfg = campaign_setup._full_config(spec, scenario, s, False)
            with np.errstate(all="ignore"):
                log = simulate_kernel(cfg, duration)
        except (ValueError, RuntimeError) as error:
            outcome = error_outcome(f"run failed: {error}")
            out.append(run_record(name, s, "kernel", outcome, {}, 0.0, str(error)))
            continue
        m = run_metrics(
            spec,
            info,
            log.t,
            log.zmp,
            log.true_zmp,
            log.trunk_reference[0],
            cfg.zmp_reference,
            limits,
            log.outcome,
        )
        out.append(run_record(name, s, "kernel", log.outcome, m, 0.0))
    return [to_jsonable(r) for r in out]


def _without_wall(records):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


@pytest.mark.parametrize(
    "name, ranges, duration_s",
    [
        ("E1", ParameterRanges(), 4.0),  # a load step, noise: the averaged settling time
        ("E1", NO_NOISE, 4.0),  # no noise: the relay loop amplifies any roundoff
        ("E3", NO_NOISE, 5.0),  # a platform sinusoid: the running mean's settling time
        ("E6", NO_NOISE, 3.0),  # no reference: the static ZMP of the sample's posture
    ],
)
def test_chunk_records_are_the_one_at_a_time_records(name, ranges, duration_s):
    spec = CampaignSpec(
        scenarios=(name,), n_samples=20, seed=5, ranges=ranges, duration_s=duration_s
    )
    ids = [0, 1, 2]
    chunk = _without_wall(run_chunk(spec, name, ids))
    single = _without_wall(_one_at_a_time(spec, name, ids))
    assert [r["path"] for r in chunk] == ["kernel"] * 3
    assert all(r["metrics"]["margin"] is not None for r in chunk)
    assert chunk == single


def test_a_fall_and_a_shorter_run_reuse_the_log_without_leaking_rows():
    """A run that tips stops early: its metrics are on its own rows of the process's log,
    not on a longer earlier run's, and a run after it has its full length again.  The tip:
    E1's load step takes the ZMP about 0.04 from its reference, past a limit of 0.03."""
    long = CampaignSpec(scenarios=("E1",), n_samples=4, seed=1, ranges=NO_NOISE, duration_s=3.0)
    tip = CampaignSpec(**{**long.__dict__, "zmp_limit": 0.03})
    first = run_chunk(long, "E1", [0])
    fell = _without_wall(run_chunk(tip, "E1", [0, 1]))
    again = run_chunk(long, "E1", [0])
    for r in fell:
        assert r["outcome"]["status"] == "tipped" and r["metrics"]["fell"]
        assert 1.0 < r["outcome"]["time_s"] < 1.5  # after the load step at 1 s
    assert fell == _without_wall(_one_at_a_time(tip, "E1", [0, 1]))
    assert _without_wall(again) == _without_wall(first)
    assert first[0]["outcome"]["status"] == "completed"


class _Spec:
    settling_band = 0.02
    stability_window_s = 0.5
    stability_bound = 0.3


_INFO = {
    "t_event": 1.0,
    "t_next": None,
    "period_s": None,
    "analysis_start": 1.0,
    "analysis_end": None,
}


def _both(t, zmp, outcome, info=_INFO, trunk=None):
    trunk = np.zeros_like(t) if trunk is None else trunk
    args = (_Spec(), info, t, zmp, zmp + 0.001, trunk, 0.0, (-100.0, 100.0), outcome)
    return log_metrics(*args), run_metrics(*args)


def test_compiled_metrics_equal_the_python_on_the_edge_cases():
    t = np.arange(0, 3000) * 1e-3
    rng = np.random.default_rng(0)
    # A settling transient with ripple after the event, the trunk at a limit part of the time.
    zmp = np.where(t > 1.0, 0.2 * np.exp(-(t - 1.0) / 0.3), 0.0) + 0.003 * rng.standard_normal(
        t.size
    )
    trunk = np.where((t > 2.6) & (t < 2.8), 99.5, 0.0)
    done = RunOutcome("completed", float(t[-1]))
    fast, slow = _both(t, zmp, done, trunk=trunk)
    assert fast == slow and slow["trunk_at_limit_s"] > 0.1 and slow["settling_time_s"] > 0
    # Stopped early (a tip at 2 s): the samples after it are not read.
    tipped = RunOutcome("tipped", 2.0, "tipped", "toe_edge", "tipping_monitor")
    fast, slow = _both(t, zmp, tipped)
    assert fast == slow and slow["fell"] and not slow["stable"]
    # Never settles (still outside the band at the end): None.
    fast, slow = _both(t, np.where(t > 1.0, 0.5, 0.0), done)
    assert fast == slow and slow["settling_time_s"] is None
    # A sinusoid's period: the running mean, and a period longer than the run.
    for period in (0.5, 10.0):
        info = {**_INFO, "period_s": period}
        fast, slow = _both(t, zmp, done, info)
        assert fast == slow
    # Fewer than two samples, a non-finite sample.
    fast, slow = _both(t, zmp, RunOutcome("tipped", 0.0, "tipped", "toe_edge", "x"))
    assert fast == slow and slow["margin"] is None
    bad = zmp.copy()
    bad[100] = np.nan
    fast, slow = _both(t, bad, done)
    assert fast == slow and slow["numerical_failure"]
    # An event window that holds no samples: the Python raises, so does the compiled path.
    info = {**_INFO, "t_event": 1.0, "t_next": 0.5}
    with pytest.raises(ValueError, match="holds no samples"):
        _both(t, zmp, done, info)


def test_the_compiled_median_spacing_is_numpys_median_of_the_differences():
    # Hoare's selection against numpy's sort-based median, odd and even counts, runs of equal
    # spacings with roundoff between them (a log's time axis) and spacings all different.
    rng = np.random.default_rng(7)
    for n in (2, 3, 4, 5, 8, 101, 1000, 1001):
        for steps in ([1e-3, 1e-3 + 1e-18, 1.1e-3], [5e-3]):
            t = np.cumsum(rng.choice(steps, size=n))
            assert _median_spacing(t, 0, n) == np.median(np.diff(t))
            if n > 2:
                assert _median_spacing(t, 1, n) == np.median(np.diff(t[1:]))
        t = np.cumsum(rng.random(n))
        assert _median_spacing(t, 0, n) == np.median(np.diff(t))
    assert _median_spacing(np.array([0.0, 1.0]), 0, 1) == 1.0  # one sample: no spacing
