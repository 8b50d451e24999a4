"""What a campaign compiles before its workers start (biped_zmp.experiments.campaign_compile):
the metrics by their Python reference give the compiled records, numba's cache is read
without compiling, and the compile is done only where it pays; the workers' encoded lines
are the results file's."""

import json
import math
import multiprocessing
import os
import subprocess
import sys

import numpy as np

from biped_zmp.experiments import campaign, campaign_compile
from biped_zmp.experiments.campaign import (
    CampaignSpec,
    InlineExecutor,
    ParameterRanges,
    run_campaign,
    run_chunk,
)
from biped_zmp.experiments.campaign_metrics import compile_metrics
from biped_zmp.experiments.campaign_results import jsonable_line, record_line
from biped_zmp.util.jsonio import dumps, to_jsonable


def _without_wall(records):
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in records]


def test_the_python_metrics_give_the_compiled_records():
    # With load-cell noise (seeded per sample), 2 s of E1.
    spec = CampaignSpec(
        scenarios=("E1",), n_samples=6, seed=4, duration_s=2.0, ranges=ParameterRanges()
    )
    compiled = run_chunk(spec, "E1", range(6), compiled_metrics=True)
    python = run_chunk(spec, "E1", range(6), compiled_metrics=False)
    assert _without_wall(compiled) == _without_wall(python)
    assert all(r["metrics"]["margin"] is not None for r in compiled)


def test_an_empty_cache_is_read_without_compiling(tmp_path):
    script = (
        "from biped_zmp.experiments import campaign_compile as c, campaign_metrics as m;"
        "print(c.load_cached_metrics(), len(m.compiled_run_metrics.overloads))"
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run(
        [sys.executable, "-c", script], env=env, check=True, capture_output=True, text=True
    )
    assert out.stdout.split() == ["False", "0"]
    compile_metrics()  # this process's (from its cache or compiled): found as it is
    assert campaign_compile.load_cached_metrics()


def test_the_metrics_are_compiled_only_where_the_compile_pays(monkeypatch):
    compiles = []
    monkeypatch.setattr(campaign_compile, "compile_kernel", lambda: None)
    monkeypatch.setattr(campaign_compile, "compile_metrics", lambda: compiles.append(1))
    monkeypatch.setattr(campaign_compile, "load_cached_metrics", lambda: False)
    pays = math.ceil(
        campaign_compile.METRICS_COMPILE_CPU_S / campaign_compile.PYTHON_METRICS_EXTRA_CPU_S
    )
    route = campaign_compile.metrics_route
    assert route(pays - 1, in_process=False, beside=True) == campaign_compile.PYTHON
    assert route(pays, in_process=False, beside=True) == campaign_compile.TO_COMPILE
    assert compiles == []  # left to the thread beside the workers
    assert route(pays, in_process=False, beside=False) == campaign_compile.CACHED
    assert compiles == [1]  # workers that cannot watch it: compiled before they start
    monkeypatch.setattr(campaign_compile, "load_cached_metrics", lambda: True)
    assert route(1, in_process=True, beside=True) == campaign_compile.CACHED
    assert compiles == [1]


def test_a_worker_takes_the_compiled_metrics_once_the_compile_is_done():
    compile_metrics()  # in numba's cache from here on
    done = multiprocessing.Event()
    campaign_compile.watch_compiled_metrics(done)
    try:
        assert not campaign_compile.compiled_metrics_loaded()
        done.set()
        assert campaign_compile.compiled_metrics_loaded()
    finally:
        campaign_compile.watch_compiled_metrics(None)


def test_a_pool_campaign_compiling_beside_its_workers_gives_the_inline_records(
    tmp_path, monkeypatch
):
    spec = CampaignSpec(
        scenarios=("E1",), n_samples=6, seed=8, chunk_size=1, duration_s=1.0, path="kernel"
    )
    run_campaign(spec, tmp_path / "inline.jsonl", InlineExecutor())
    started = []
    real = campaign.compile_beside
    monkeypatch.setattr(campaign, "metrics_route", lambda n, **kw: campaign_compile.TO_COMPILE)
    monkeypatch.setattr(campaign, "compile_beside", lambda e: started.append(1) or real(e))
    info = run_campaign(spec, tmp_path / "pool.jsonl", max_workers=2)
    assert info["n_run"] == 6 and started == [1]
    inline, pool = (
        sorted(
            _without_wall(json.loads(x) for x in (tmp_path / f).read_text().splitlines()[1:]),
            key=lambda r: r["sample_id"],
        )
        for f in ("inline.jsonl", "pool.jsonl")
    )
    assert pool == inline


def test_the_workers_lines_are_the_files_canonical_lines(tmp_path):
    spec = CampaignSpec(
        scenarios=("E1",), n_samples=3, seed=2, chunk_size=2, duration_s=1.0, path="kernel"
    )
    path = tmp_path / "results.jsonl"
    run_campaign(spec, path, InlineExecutor())
    lines = path.read_text().splitlines()
    runs = [json.loads(line) for line in lines[1:]]
    assert sorted(r["sample_id"] for r in runs) == [0, 1, 2]
    # Each line is the package's encoding of its record: sorted keys, no NaN literal.
    assert lines[1:] == [dumps(r, sort_keys=True) for r in runs]


def test_a_jsonable_records_line_is_its_records_line():
    # What the workers encode (after to_jsonable) is what the writer encoded before.
    rec = {
        "type": "run",
        "metrics": {"margin": np.float64(0.25), "settling_time_s": float("nan")},
        "factors": {"smart_resamples": np.array([0, 2]), "gain": float("inf")},
        "sample_id": np.int64(7),
        "fell": np.bool_(True),
    }
    line = jsonable_line(to_jsonable(rec))
    assert line == record_line(rec)
    assert json.loads(line)["metrics"] == {"margin": 0.25, "settling_time_s": None}
