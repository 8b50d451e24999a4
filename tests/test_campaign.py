"""Monte Carlo campaigns (docs/faults_and_campaigns.md): seeded sampling inside the documented
ranges, any Executor (process pool, Dask LocalCluster, inline), results appended run by run,
resume after a SIGKILL without losses or repeats, summary beside the small-gain prediction."""

import json
import math
import os
import signal
import subprocess
import sys
import time

import control as ct
import numpy as np
import pytest

from biped_zmp.experiments.campaign import (
    CampaignSpec,
    InlineExecutor,
    ParameterRanges,
    read_results,
    run_campaign,
    run_chunk,
    sample_prototypes,
    small_gain_prediction,
    summarize,
    trunk_zmp_model,
)
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.paper.equations import G_P_DEN, G_P_NUM
from biped_zmp.report.campaign_figures import summarize_with_figure

NO_NOISE = ParameterRanges(force_noise_max_N=0.0)


def _small_spec(**kw):
    base = dict(
        scenarios=("E1",), n_samples=4, seed=11, chunk_size=2, duration_s=2.0, ranges=NO_NOISE
    )
    base.update(kw)
    return CampaignSpec(**base)


def _comparable(path):
    """Runs of a results file without the wall times."""
    _, runs = read_results(path)
    return {
        k: {f: v[f] for f in ("factors", "outcome", "metrics", "path", "error")}
        for k, v in runs.items()
    }


def _run_lines(path):
    if not os.path.exists(path):
        return []
    with open(path, "rb") as fh:
        return [line for line in fh.read().split(b"\n") if b'"type": "run"' in line]


# ------------------------------------------------------------------ sampling
def test_samples_are_seeded_independent_and_inside_their_ranges():
    spec = CampaignSpec(n_samples=30, seed=5)
    a = sample_prototypes(spec)
    b = sample_prototypes(spec)
    assert [s.factors for s in a] == [s.factors for s in b]
    # Sample i does not depend on n_samples nor on which other samples are drawn.
    c = sample_prototypes(CampaignSpec(n_samples=100, seed=5), [29, 3])
    assert c[0].factors == a[29].factors and c[1].factors == a[3].factors
    assert sample_prototypes(CampaignSpec(n_samples=30, seed=6))[0].factors != a[0].factors
    nom = PrototypeParams()
    r = spec.ranges
    f = {k: np.array([s.factors[k] for s in a]) for k in a[0].factors}
    for key, nominal in (
        ("leg_mass_kg", nom.leg.mass_kg),
        ("trunk_mass_kg", nom.trunk.mass_kg),
        ("foot_mass_kg", nom.foot.mass_kg),
    ):
        assert np.all(np.abs(f[key] / nominal - 1) <= r.mass_rel + 1e-12)
    assert np.all(
        np.abs(f["trunk_inertia_kg_m2"] / nom.trunk.inertia_about_com_kg_m2 - 1)
        <= r.inertia_rel + 1e-12
    )
    assert np.all(
        np.abs(
            f["trunk_friction_N_m_s_per_rad"] / nom.trunk_motor.viscous_friction_N_m_s_per_rad - 1
        )
        <= r.friction_rel + 1e-12
    )
    # Structural modes: the nominal trunk mode is 4.2 Hz (README), damping about 0.08.
    nominal_hz = math.sqrt((12.4 - 0.15 * 9.81) / 0.0155) / (2 * math.pi)
    assert np.all(np.abs(f["trunk_mode_hz"] / nominal_hz - 1) <= r.mode_frequency_rel + 1e-9)
    assert np.all((f["trunk_backlash_rad"] >= 0) & (f["trunk_backlash_rad"] <= r.backlash_max_rad))
    assert np.all((f["force_noise_std_N"] >= 0) & (f["force_noise_std_N"] <= r.force_noise_max_N))
    d = np.array([s.factors["trunk_smart_dlengths_m"] for s in a])
    assert np.all(np.abs(d) <= r.smart_length_tol_m) and np.ptp(d) > 0
    for s in a:  # every sampled linkage passed the SMART validation and builds
        SmartLinkage(s.prototype.trunk_smart)
        SmartLinkage(s.prototype.ankle_smart)
        assert s.prototype.trunk_compliance.backlash_rad == s.factors["trunk_backlash_rad"]
    # The sampled mode is the one the prototype has.
    p = a[0].prototype
    J2 = p.trunk.inertia_about_com_kg_m2 + p.trunk.mass_kg * p.trunk.com_distance_m**2
    k_eff = (
        p.trunk_compliance.stiffness_N_m_per_rad - p.trunk.mass_kg * 9.81 * p.trunk.com_distance_m
    )
    assert math.sqrt(k_eff / J2) / (2 * math.pi) == pytest.approx(a[0].factors["trunk_mode_hz"])


def test_trunk_zmp_model_is_eq9_at_low_frequency_and_small_gain_prediction():
    g = trunk_zmp_model()
    # Eq. 9: DC gain -144.1 / 1.185e6 = -1.216e-4, zeros +-4.505 rad/s (README calibration).
    assert ct.dcgain(g) == pytest.approx(G_P_NUM[-1] / G_P_DEN[-1], rel=2e-3)
    zeros = np.sort(np.abs(g.zeros().real[np.abs(g.zeros()) < 10]))
    np.testing.assert_allclose(zeros, [4.505, 4.505], rtol=2e-3)
    sg = small_gain_prediction([PrototypeParams()])
    # No controller passes the eq. 10 small-gain test (README, hinf): eq. 16's peak is > 1.
    assert sg["test"]["nominal_stable"] and not sg["test"]["passes"] and sg["test"]["peak"] > 1
    assert sg["index"][0] == pytest.approx(sg["nominal_index"])


# ------------------------------------------------------------------ running
def test_inline_campaign_writes_each_run_resumes_and_summarizes(tmp_path):
    spec = _small_spec()
    path = tmp_path / "results.jsonl"
    seen = []
    info = run_campaign(
        spec,
        path,
        InlineExecutor(),
        progress=lambda done, total, recs: seen.append((done, total, len(recs))),
    )
    assert info["n_run"] == 4 and info["n_before"] == 0
    assert seen == [(2, 4, 2), (4, 4, 2)]  # appended task by task
    header, runs = read_results(path)
    assert header["fingerprint"] == spec.fingerprint and len(runs) == 4
    for r in runs.values():
        assert r["path"] == "kernel" and r["outcome"]["status"] == "completed"
        m = r["metrics"]
        assert not m["fell"] and 0.0 < m["settling_time_s"] < 1.0  # the 1 kg step at 1 s
        assert m["settling_band"] == spec.settling_band  # the band is stated
        assert 0.02 < m["margin"] < 0.06
    again = run_campaign(spec, path, InlineExecutor())
    assert again["n_run"] == 0 and again["n_before"] == 4
    assert len(_run_lines(path)) == 4
    summary = summarize_with_figure(path, tmp_path / "summary")
    s = summary["scenarios"]["E1"]
    assert s["n_runs"] == 4 and s["falls"] == 0 and s["numerical_failures"] == 0
    assert s["settling_time_s"]["n"] == 4 and s["margin"]["n"] == 4
    assert "small_gain" in summary and summary["small_gain"]["test"]["passes"] is False
    for ext in ("png", "svg", "json"):
        assert (tmp_path / "summary" / f"campaign_summary.{ext}").stat().st_size > 1000
    # Another spec on the same file is refused.
    with pytest.raises(ValueError, match="another campaign"):
        run_campaign(_small_spec(seed=12), path, InlineExecutor())


def test_process_pool_gives_the_inline_results(tmp_path):
    spec = _small_spec(ranges=ParameterRanges())  # with load-cell noise, seeded per sample
    run_campaign(spec, tmp_path / "inline.jsonl", InlineExecutor())
    run_campaign(spec, tmp_path / "pool.jsonl", max_workers=2)  # the default executor
    assert _comparable(tmp_path / "pool.jsonl") == _comparable(tmp_path / "inline.jsonl")


def test_dask_local_cluster_executor(tmp_path):
    distributed = pytest.importorskip("distributed")
    # The compiled loop with load-cell noise (per-sample seeds): the same bits on any executor.
    spec = _small_spec(n_samples=3, chunk_size=1, duration_s=1.2, ranges=ParameterRanges())
    run_campaign(spec, tmp_path / "inline.jsonl", InlineExecutor())
    with (
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        info = run_campaign(spec, tmp_path / "dask.jsonl", client.get_executor())
    assert info["n_run"] == 3
    dask = _comparable(tmp_path / "dask.jsonl")
    assert all(
        r["path"] == "kernel" and r["factors"]["force_noise_std_N"] > 0 for r in dask.values()
    )
    assert dask == _comparable(tmp_path / "inline.jsonl")


_CHILD = """
import json, sys
from biped_zmp.experiments.campaign import CampaignSpec, run_campaign
run_campaign(CampaignSpec.from_dict(json.loads(sys.argv[1])), sys.argv[2], max_workers=2)
"""


def test_killed_campaign_resumes_without_losing_or_repeating_runs(tmp_path):
    spec = _small_spec(n_samples=8, chunk_size=2, duration_s=1.5)
    path = tmp_path / "results.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-c", _CHILD, json.dumps(spec.to_dict()), str(path)],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.monotonic() + 300
        while len(_run_lines(path)) < 2:
            assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
            assert time.monotonic() < deadline, "no run was written in 300 s"
            time.sleep(0.01)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the campaign and its pool workers
        proc.wait()
    written = len(_run_lines(path))
    assert 2 <= written < 8, written  # really interrupted, with some runs on file
    assert proc.returncode == -signal.SIGKILL
    # A kill in the middle of a write leaves half a line: the resume drops and repairs it.
    with open(path, "ab") as fh:
        fh.write(b'{"type": "run", "scenario": "E1", "sample_id": 7, "fact')
    info = run_campaign(spec, path, max_workers=2)
    assert info["n_before"] == written and info["n_run"] == 8 - written
    lines = _run_lines(path)
    keys = [(json.loads(x)["scenario"], json.loads(x)["sample_id"]) for x in lines]
    assert len(keys) == len(set(keys)) == 8  # no duplicates, no losses
    assert sorted(k[1] for k in keys) == list(range(8))
    # Same samples, same parameters, same results as an uninterrupted run.
    run_campaign(spec, tmp_path / "uninterrupted.jsonl", InlineExecutor())
    assert _comparable(path) == _comparable(tmp_path / "uninterrupted.jsonl")


# ------------------------------------------------------------------ paths and falls
_TIP_SCENARIO = """
name: tip_step
description: 0.2 rad platform step in 0.2 s at 0.5 s; the acceleration tips the robot.
duration_s: 1.5
disturbances:
  platform_steps:
    - {amplitude_rad: 0.2, start_time_s: 0.5, rise_time_s: 0.2}
"""


#: The inner loop's sample [s]: the kernel sees a tip at the first sample at or after it.
SAMPLE_S = 0.9e-3
#: How far the crossing itself may move between the two integrators and CPUs [s]: the relay
#: loop amplifies roundoff (about 12-fold per unsaturated sample, docs/kernel.md), so the
#: kernel's crossing is measured 0.1 ms after the Drake witness's on one x86-64 CPU and at it
#: on another; a third of a sample holds both with room.
TIP_ROUNDOFF_MARGIN_S = 0.3e-3


def test_batched_path_counts_falls_at_the_drake_witness_time(tmp_path):
    scen = tmp_path / "tip_step.yaml"
    scen.write_text(_TIP_SCENARIO)
    spec = CampaignSpec(
        scenarios=(str(scen),), n_samples=2, seed=1, chunk_size=2, ranges=NO_NOISE, path="batch"
    )
    recs = run_chunk(spec, str(scen), [0, 1])
    # Which edge the platform's acceleration tips the robot over depends on its inertia about
    # its centre of mass against m h (h + pivot depth); the Drake witness below decides it.
    drake = run_chunk(CampaignSpec(**{**spec.__dict__, "path": "drake"}), str(scen), [0, 1])
    edge = drake[0]["outcome"]["cause"]
    assert edge in ("toe_edge", "heel_edge")
    for r in recs:
        assert r["outcome"]["status"] == "tipped" and r["outcome"]["cause"] == edge
        assert r["metrics"]["fell"] and not r["metrics"]["stable"]
        assert 0.5 < r["outcome"]["time_s"] < 0.7  # while the platform moves
    path = tmp_path / "results.jsonl"
    run_campaign(spec, path, InlineExecutor())
    s = summarize(path, small_gain=False)["scenarios"][str(scen)]
    assert s["falls"] == 2 and s["fall_causes"][edge] == 2 and s["fraction_stable"] == 0
    # The Drake path's witness, same samples; the kernel's monitor stops at the first sample
    # at or after the crossing the Drake witness isolates inside its step.
    kern = run_chunk(CampaignSpec(**{**spec.__dict__, "path": "kernel"}), str(scen), [0, 1])
    for b, d, k in zip(recs, drake, kern):
        assert d["outcome"]["status"] == "tipped" and d["outcome"]["system"] == "tipping_monitor"
        assert b["outcome"]["time_s"] == pytest.approx(d["outcome"]["time_s"], abs=1.5e-3)
        assert k["path"] == "kernel" and k["outcome"]["status"] == "tipped"
        assert k["outcome"]["cause"] == d["outcome"]["cause"]
        assert k["outcome"]["system"] == "tipping_monitor" and k["metrics"]["fell"]
        lag = k["outcome"]["time_s"] - d["outcome"]["time_s"]
        assert -TIP_ROUNDOFF_MARGIN_S <= lag <= SAMPLE_S + TIP_ROUNDOFF_MARGIN_S


def test_noisy_samples_run_on_the_kernel_and_one_per_task_on_drake(tmp_path):
    spec = CampaignSpec(
        scenarios=("E1",),
        n_samples=2,
        seed=2,
        chunk_size=2,
        duration_s=1.6,
        ranges=ParameterRanges(force_noise_max_N=0.5),
    )
    seen = []
    run_campaign(
        spec,
        tmp_path / "r.jsonl",
        InlineExecutor(),
        progress=lambda done, total, recs: seen.append((done, len(recs))),
    )
    assert seen == [(2, 2)]  # one chunk on the compiled loop
    _, runs = read_results(tmp_path / "r.jsonl")
    for r in runs.values():
        assert r["path"] == "kernel" and r["factors"]["force_noise_std_N"] > 0
        assert r["outcome"]["status"] == "completed"
        assert r["metrics"]["margin"] is not None and math.isfinite(r["metrics"]["margin"])
    seen.clear()
    drake = CampaignSpec(**{**spec.__dict__, "path": "drake", "duration_s": 1.2})
    run_campaign(
        drake,
        tmp_path / "d.jsonl",
        InlineExecutor(),
        progress=lambda done, total, recs: seen.append((done, len(recs))),
    )
    assert seen == [(1, 1), (2, 1)]  # each Drake run appended as soon as it finished
    _, runs = read_results(tmp_path / "d.jsonl")
    assert all(r["path"] == "drake" for r in runs.values())


# ------------------------------------------------------------------ the must-show campaign
@pytest.mark.slow
def test_campaign_of_200_samples_on_e1_and_e3(tmp_path):
    """200 sampled prototypes on E1 (1 kg at the front) and E3 (0.114 rad, 0.5 Hz platform
    sinusoid), full scenario durations (9 s), batched path.  Sensor noise is left out: the
    batched path has none yet, and 400 Drake runs would take about 15 min on two cores."""
    spec = CampaignSpec(
        scenarios=("E1", "E3"), n_samples=200, seed=2024, chunk_size=50, ranges=NO_NOISE
    )
    path = tmp_path / "results.jsonl"
    t0 = time.perf_counter()
    info = run_campaign(spec, path)
    wall = time.perf_counter() - t0
    summary = summarize(path, tmp_path)
    print(json.dumps({"wall_s": wall, **summary}, indent=1))
    assert info["n_done"] == 400
    for name in ("E1", "E3"):
        s = summary["scenarios"][name]
        assert s["n_runs"] == 200 and s["numerical_failures"] == 0
        assert s["falls"] == 0
        assert s["fraction_stable"] >= 0.95
    e1 = summary["scenarios"]["E1"]
    assert e1["fraction_settled"] >= 0.95 and e1["settling_time_s"]["p95"] < 3.0  # "about 2 s"
