"""Run the paper's experiments E1-E6 (Caballero et al. 2004, secs. 8-10, Figs. 21-27): every
case of a scenario file, closed loop and (where the file asks for it) the open-loop
counterpart, with a cache of finished runs; then the metrics
(:mod:`biped_zmp.experiments.metrics`) and, for the shipped experiments, the claims
(:mod:`biped_zmp.experiments.claims`).

:func:`run_experiment` runs one scenario file; :func:`run_all` runs all six and returns the
dictionary written to ``metrics.json``.  With ``out_dir`` every finished run is saved as
``out_dir/runs/<key>.npz``, keyed by the simulation-relevant fields and
:func:`model_fingerprint`, so a rerun reuses what is computed and a model change recomputes
(cache layout: ``docs/experiments.md``).  This module computes; it does not plot.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import platform
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from functools import lru_cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import control as ct
import numpy as np

from biped_zmp.experiments import results as R
from biped_zmp.experiments.authority import TrunkAuthority, trunk_authority
from biped_zmp.experiments.calibration_regulators import regulators_for_calibration
from biped_zmp.experiments.catalog import BACKENDS, NO_SWITCHING_LOOP
from biped_zmp.experiments.claims import CLAIMS
from biped_zmp.experiments.run_metrics import SETTLING_AVERAGE_S, case_metrics, run_metrics
from biped_zmp.experiments.scenarios import (
    Scenario,
    ScenarioSet,
    is_schedule_file,
    load_scenario,
    scale_amplitudes,
    scenario_to_config,
)
from biped_zmp.model.calibrations import CALIBRATIONS, DEFAULT_CALIBRATION, calibrated_prototype
from biped_zmp.model.statics import static_tilt_shift
from biped_zmp.simulation.cascade import CascadeLog, build_cascade_diagram, outer_loop_controller
from biped_zmp.simulation.kernel import simulate_cascade_kernel
from biped_zmp.util.fingerprint import source_fingerprint
from biped_zmp.util.jsonio import dumps, write_json
from biped_zmp.util.validation import check_choice, fail, require

__all__ = [
    "EXPERIMENTS",
    "BACKENDS",
    "RunRecord",
    "ExperimentResult",
    "model_fingerprint",
    "run_key",
    "simulate_run",
    "run_cases",
    "case_metrics",
    "ClaimContext",
    "resolve_amplitude_rules",
    "run_experiment",
    "experiment_title",
    "SETTLING_AVERAGE_S",
    "run_all",
    "write_metrics_json",
]

#: The shipped experiments in order.
EXPERIMENTS = (
    "e1_load_steps",
    "e2_platform_step",
    "e3_platform_sinusoid",
    "e4_combined",
    "e5_ankle_sinusoid",
    "e6_switching",
)

#: The modules a simulation is built from; the cache fingerprint covers everything they import.
SIMULATION_ROOTS = (
    "biped_zmp.experiments.scenarios",
    "biped_zmp.simulation.cascade",
    "biped_zmp.simulation.batch",
    "biped_zmp.simulation.kernel",
)

# BACKENDS (biped_zmp.experiments.catalog): where a run is simulated, the Drake diagram (the
# reference) or the compiled kernel (the same float core in numba, docs/kernel.md), which
# gives the same metrics within the relay loop's roundoff, far faster.

_FORMAT_VERSION = 1


# ------------------------------------------------------------------------------------------
# Runs, cache.
# ------------------------------------------------------------------------------------------


@dataclass
class RunRecord:
    """One simulated run: ``log`` (a CascadeLog-like object: ``.t``, ``[name]``), metadata."""

    case: str
    loop: str  # "closed" or "open"
    log: object
    metadata: dict
    wall_s: float
    cached: bool = False


#: A log read back from the cache: a CascadeLog (``t``, ``signals``, ``[]``, ``signal()``).
_Log = CascadeLog


@dataclass
class ExperimentResult:
    """What :func:`run_experiment` returns."""

    scenario_set: ScenarioSet
    runs: dict  # (case, loop) -> RunRecord
    metrics: dict  # case -> CaseMetrics
    claims: list
    wall_s: float

    @property
    def name(self) -> str:
        return self.scenario_set.name

    def log(self, case: str, loop: str = "closed"):
        return self.runs[(case, loop)].log

    def summary(self, backend: str = "", figures=()) -> R.ExperimentSummary:
        """The typed entry of this experiment in ``metrics.json``."""
        s = self.scenario_set
        return R.ExperimentSummary(
            name=s.name,
            experiment=s.experiment,
            paper_figure=s.paper_figure,
            title=experiment_title(s),
            description=s.description,
            claims=tuple(self.claims),
            cases=dict(self.metrics),
            runs={
                f"{c}/{l}": R.RunInfo(r.wall_s, r.cached, r.metadata.get("key"))
                for (c, l), r in self.runs.items()
            },
            wall_s=self.wall_s,
            backend=backend,
            figures=tuple(str(p) for p in figures),
        )


def experiment_title(sset: ScenarioSet) -> str:
    """An experiment's title from its own configuration: its short name, what disturbs it
    (the tilt, masses and frequencies that were applied) and the paper's figure."""
    words = []
    for case in sset.cases[:1]:
        d = case.disturbances
        if d.foot_loads:
            masses = sorted({ld.mass_kg for ld in d.foot_loads})
            words.append("masses of " + ", ".join(f"{m:g}" for m in masses) + " kg")
        for st in d.platform_steps:
            words.append(f"a {st.amplitude_rad:.4f} rad platform tilt step")
        for sn in d.platform_sinusoids:
            words.append(f"a {sn.amplitude_rad:.4f} rad, {sn.frequency_hz:g} Hz platform sinusoid")
        if d.ankle_sinusoid is not None:
            a = d.ankle_sinusoid
            words.append(
                f"an ankle sinusoid of {a.amplitude_motor_rad:.0f} motor rad at {a.frequency_hz:g} Hz"
            )
    head = sset.experiment or sset.name
    title = f"{head}: " + (" and ".join(words) if words else sset.name)
    if sset.paper_figure not in (None, ""):
        title += f" (Caballero et al. 2004, Fig. {sset.paper_figure})"
    return title


def model_fingerprint() -> str:
    """SHA-256 (16 hex digits) over the source of every module a simulation imports."""
    return source_fingerprint(SIMULATION_ROOTS)


def _physics_dict(case: Scenario, loop: str) -> dict:
    d = case.to_dict()
    for k in (
        "name",
        "description",
        "metrics",
        "closed_loop",
        "open_loop_counterpart",
        "sliding_counterpart",
    ):
        d.pop(k)
    if loop == "open":  # the controller does nothing in the open loop
        for k in ("controller", "end_region_offset_motor_rad", "k_ff", "k_ff_rule"):
            d.pop(k)
    if loop == "closed" and is_schedule_file(case.controller):
        # The schedule's content, not its path, is the controller.
        d["controller"] = hashlib.sha256(Path(case.controller).read_bytes()).hexdigest()
    d["loop"] = loop
    return d


def run_key(
    case: Scenario,
    loop: str,
    fingerprint: str | None = None,
    calibration: str = DEFAULT_CALIBRATION,
    backend: str = "drake",
    regulator=None,
) -> str:
    """Cache key of one run: hash of the simulation-relevant fields, the calibration, the
    backend and the model; with ``regulator`` (a closed loop run with a regulator of the
    caller's, e.g. a controller file) its state-space matrices too."""
    payload = {
        "physics": _physics_dict(case, loop),
        "calibration": calibration,
        "model": fingerprint or model_fingerprint(),
        "format": _FORMAT_VERSION,
    }
    if backend != "drake":  # the Drake runs keep their keys
        payload["backend"] = backend
    if regulator is not None and loop != "open":
        ss = ct.ss(regulator)
        payload["regulator"] = [np.asarray(m).tolist() for m in (ss.A, ss.B, ss.C, ss.D)]
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _versions() -> dict:
    """The interpreter, the platform and the library versions (a copy: callers keep it)."""
    return dict(_library_versions())


@lru_cache(maxsize=1)
def _library_versions() -> dict:
    # Read once per process (the package metadata lookup is a scan of the path, 1.5 ms per
    # run): the libraries a process imported do not change under it.
    out = {"python": platform.python_version(), "platform": platform.platform()}
    for mod in ("pydrake", "numpy", "scipy", "control", "slycot", "matplotlib"):
        try:
            m = __import__(mod)
            out[mod] = getattr(m, "__version__", None)
        except Exception:  # noqa: BLE001 -- a missing optional package is just reported
            out[mod] = None
    if out.get("pydrake") is None:
        try:
            out["pydrake"] = version("drake")
        except PackageNotFoundError:
            pass
    try:
        out["biped_zmp"] = version("biped_zmp")
    except PackageNotFoundError:
        out["biped_zmp"] = None
    return out


def simulate_run(
    case: Scenario,
    loop: str,
    set_name: str = "",
    calibration: str = DEFAULT_CALIBRATION,
    backend: str = "drake",
    regulator=None,
    fingerprint: str | None = None,
):
    """Build and simulate one run of the prototype of ``calibration`` on ``backend``
    (:data:`BACKENDS`); return ``(log, metadata)``.  ``regulator``: the closed loop runs it
    (alone, in place of the case's controller) instead.  ``fingerprint``: the
    :func:`model_fingerprint` of the code this process runs, when the caller has it (None:
    computed here, from the sources as they are now)."""
    check_choice("backend", backend, BACKENDS)
    fp = model_fingerprint() if fingerprint is None else fingerprint
    config = scenario_to_config(
        case,
        closed_loop=(loop != "open"),
        params=calibrated_prototype(calibration),
        switching=(loop != NO_SWITCHING_LOOP),
    )
    if regulator is not None and loop != "open":
        config = dataclasses.replace(
            config, regulator_centre=regulator, regulator_end=None, regulators=None
        )
    config = regulators_for_calibration(config, calibration)
    t0 = time.perf_counter()
    if backend == "kernel":
        log = simulate_cascade_kernel(config, case.duration_s)
        start = config.initial_trunk_motor_rad
        if start is None:
            start = config.prototype.trunk_smart.motor_angle_centre_rad
        outer = outer_loop_controller(config, start).params
    else:
        cascade = build_cascade_diagram(config)
        log = cascade.simulate(case.duration_s)
        outer = getattr(cascade.outer_loop, "params", None)
    wall = time.perf_counter() - t0
    meta = {
        "format": _FORMAT_VERSION,
        "scenario_set": set_name,
        "case": case.name,
        "loop": loop,
        "calibration": calibration,
        "backend": backend,
        "scenario": case.to_dict(),
        "zmp_reference": config.zmp_reference,
        "config_repr": repr(config),
        "outer_loop_params": dataclasses.asdict(outer) if outer is not None else None,
        "versions": _versions(),
        "noise_seed": config.noise_seed,
        "force_noise_std_N": config.force_noise_std_N,
        "model_fingerprint": fp,
        "key": run_key(case, loop, fp, calibration, backend, regulator),
        "wall_s": wall,
        "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    return log, meta


def _save_run(path: Path, log, meta: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"t": np.asarray(log.t)}
    for name, value in log.signals.items():
        arrays[f"sig__{name}"] = np.asarray(value)
    arrays["metadata"] = np.array(dumps(meta, default=repr))
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    os.close(fd)
    try:
        # Uncompressed: a run's float logs deflate only to 0.46 of their size, and zlib cost
        # 0.08 s per run (about 12 CPU-s of a reproduction) against 0.005 s for a plain write.
        with open(tmp, "wb") as fh:
            np.savez(fh, **arrays)
        os.replace(tmp, path)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(path, 0o666 & ~umask)  # mkstemp creates 0600
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _load_run(path: Path):
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["metadata"]))
        signals = {k[5:]: data[k].copy() for k in data.files if k.startswith("sig__")}
        t = data["t"].copy()
    return _Log(t, signals), meta


def _job(args, fingerprint: str | None = None):
    """Process-pool worker: simulate, save (if asked), return arrays + metadata.

    The file is named by the key computed with the fingerprint of the code that ran: a
    worker's (computed in ``simulate_run`` from the sources it imported), so a model edited
    while a job runs never files a result under the old model's key; or, for a run in the
    calling process, ``fingerprint``, that of the code the caller imported and runs."""
    case, loop, set_name, runs_dir, calibration, backend, regulator = args
    log, meta = simulate_run(case, loop, set_name, calibration, backend, regulator, fingerprint)
    if runs_dir is not None:
        _save_run(Path(runs_dir) / f"{meta['key']}.npz", log, meta)
    return np.asarray(log.t), {k: np.asarray(v) for k, v in log.signals.items()}, meta


def run_cases(
    scenario_set: ScenarioSet,
    out_dir=None,
    progress=None,
    jobs: int = 1,
    calibration: str = DEFAULT_CALIBRATION,
    backend: str = "drake",
    regulator=None,
) -> dict:
    """Run (or read from the cache) every run of every case on the prototype of
    ``calibration``, on ``backend``; ``{(case, loop): RunRecord}``.  ``regulator``: every
    closed loop runs it instead of its case's controller (cached under its matrices)."""
    check_choice("backend", backend, BACKENDS)
    say = progress or (lambda msg: None)
    runs_dir = None if out_dir is None else Path(out_dir) / "runs"
    fp = model_fingerprint()
    todo, records = [], {}
    for case in scenario_set.cases:
        for loop in case.loops:
            key = run_key(case, loop, fp, calibration, backend, regulator)
            path = None if runs_dir is None else runs_dir / f"{key}.npz"
            if path is not None and path.is_file():
                try:
                    log, meta = _load_run(path)
                    records[(case.name, loop)] = RunRecord(
                        case.name, loop, log, meta, float(meta.get("wall_s", 0.0)), cached=True
                    )
                    say(f"{scenario_set.name}/{case.name}/{loop}: cached ({path.name})")
                    continue
                except (OSError, ValueError, KeyError) as error:
                    say(
                        f"{scenario_set.name}/{case.name}/{loop}: unreadable cache "
                        f"{path.name} ({error}), recomputing"
                    )
            todo.append((case, loop, path))
    # Runs that share a key (e.g. one open loop for several controllers) are computed once.
    unique = {}
    for case, loop, path in todo:
        unique.setdefault(
            run_key(case, loop, fp, calibration, backend, regulator), (case, loop, path)
        )
    results = {}
    # A kernel run takes about 0.1 s, less than a spawned worker takes to import the package:
    # the kernel's runs stay in this process.
    if jobs > 1 and len(unique) > 1 and backend != "kernel":
        import multiprocessing  # lazy: only a parallel run needs the spawn context

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {
                key: pool.submit(
                    _job,
                    (
                        c,
                        l,
                        scenario_set.name,
                        None if runs_dir is None else str(runs_dir),
                        calibration,
                        backend,
                        regulator,
                    ),
                )
                for key, (c, l, p) in unique.items()
            }
            for key, fut in futures.items():
                t, signals, meta = fut.result()
                results[key] = (_Log(t, signals), meta)
                c, l, _ = unique[key]
                say(
                    f"{scenario_set.name}/{c.name}/{l}: simulated {c.duration_s:g} s in "
                    f"{meta['wall_s']:.1f} s wall"
                )
    else:
        for key, (c, l, _) in unique.items():
            say(f"{scenario_set.name}/{c.name}/{l}: simulating {c.duration_s:g} s ...")
            t, signals, meta = _job(
                (
                    c,
                    l,
                    scenario_set.name,
                    None if runs_dir is None else str(runs_dir),
                    calibration,
                    backend,
                    regulator,
                ),
                # Each run's fingerprint is a walk of the imports over some 50 sources
                # (26 ms); in this process the code that runs is what it imported.
                fp,
            )
            results[key] = (_Log(t, signals), meta)
            say(f"{scenario_set.name}/{c.name}/{l}: {meta['wall_s']:.1f} s wall")
    for case, loop, _ in todo:
        log, meta = results[run_key(case, loop, fp, calibration, backend, regulator)]
        if meta["model_fingerprint"] != fp:
            say(
                f"{scenario_set.name}/{case.name}/{loop}: the model's source changed while "
                "running; the result is filed under the new model's key"
            )
        records[(case.name, loop)] = RunRecord(case.name, loop, log, meta, float(meta["wall_s"]))
    return records


# ------------------------------------------------------------------------------------------
# Entry points.
# ------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ClaimContext:
    """What the claims of one experiment read besides the runs: the calibration it ran on,
    the trunk's authority there, and how each rule-scaled case got its amplitudes."""

    calibration: str
    authority: TrunkAuthority
    amplitude_rules: dict  # case -> resolve_amplitude_rules() entry


def _largest_tilt_rad(case: Scenario) -> float:
    d = case.disturbances
    tilts = [x.amplitude_rad for x in d.platform_steps + d.platform_sinusoids]
    tilts += [y for x in d.platform_profiles for y in x.tilts_rad]
    return max((abs(v) for v in tilts), default=0.0)


def _measured(loop_metrics: R.LoopMetrics, measure: str) -> float:
    if measure == "open_mean":
        return abs(loop_metrics.mean_deviation)
    return float(loop_metrics.margin)


def resolve_amplitude_rules(
    scenario_set: ScenarioSet,
    out_dir=None,
    progress=None,
    jobs: int = 1,
    calibration: str = DEFAULT_CALIBRATION,
    backend: str = "drake",
) -> tuple[ScenarioSet, dict]:
    """The set with every amplitude rule applied
    (:class:`biped_zmp.experiments.scenarios.AmplitudeRuleSpec`), and per rule-scaled case
    a :class:`biped_zmp.experiments.results.AmplitudeRule`.

    The probes are ordinary cached runs (set ``<name>_probe``), so a rerun reuses them."""
    rules = {c.name: c.amplitude_rule for c in scenario_set.cases if c.amplitude_rule is not None}
    if not rules:
        return scenario_set, {}
    names = [c.name for c in scenario_set.cases]
    for name, rule in rules.items():
        if rule.from_case is not None and (
            rule.from_case not in names or rules.get(rule.from_case) is None
        ):
            fail(
                f"{scenario_set.name}.{name}.amplitude_rule.from_case",
                f"a case of this file with its own amplitude rule ({sorted(rules)})",
                rule.from_case,
            )
    reach = trunk_authority(calibration).static_reach_zmp
    params = calibrated_prototype(calibration)
    probes = []
    for case in scenario_set.cases:
        rule = rules.get(case.name)
        if rule is None or rule.from_case is not None or rule.measure == "static_tilt_shift":
            continue
        closed = rule.measure == "closed_margin"
        probes.append(
            dataclasses.replace(
                case,
                name=f"{case.name}_probe",
                amplitude_rule=None,
                closed_loop=closed,
                open_loop_counterpart=False,
            )
        )
    probe_runs = {}
    if probes:
        probe_set = ScenarioSet(name=f"{scenario_set.name}_probe", cases=probes)
        probe_runs = run_cases(probe_set, out_dir, progress, jobs, calibration, backend)
    info, cases = {}, []
    for case in scenario_set.cases:
        rule = rules.get(case.name)
        if rule is None or rule.from_case is not None:
            continue
        if rule.measure == "static_tilt_shift":
            measured = abs(static_tilt_shift(params, _largest_tilt_rad(case)))
        else:
            loop = "closed" if rule.measure == "closed_margin" else "open"
            rec = probe_runs[(f"{case.name}_probe", loop)]
            zref = float(rec.metadata.get("zmp_reference", 0.0))
            measured = _measured(run_metrics(case, rec.log, zref, rec.metadata), rule.measure)
        target = rule.target * (reach if rule.relative_to == "static_reach" else 1.0)
        ankle = case.disturbances.ankle_sinusoid
        info[case.name] = R.AmplitudeRule(
            probe_amplitude=(
                ankle.amplitude_motor_rad if ankle is not None else _largest_tilt_rad(case)
            ),
            measure=rule.measure,
            target_setting=rule.target,
            relative_to=rule.relative_to,
            target=target,
            probe_value=measured,
            factor=target / measured if measured > 0 else math.nan,
            from_case=None,
        )
    for case in scenario_set.cases:
        rule = rules.get(case.name)
        if rule is None:
            cases.append(case)
            continue
        if rule.from_case is not None:
            info[case.name] = dataclasses.replace(info[rule.from_case], from_case=rule.from_case)
        factor = info[case.name].factor
        require(
            math.isfinite(factor),
            f"{scenario_set.name}.{case.name}.amplitude_rule",
            "a rule whose probe run moves the measured quantity (the probe measured 0)",
            factor,
        )
        scaled, clipped = scale_amplitudes(
            case,
            factor,
            calibrated_prototype(calibration),
            scale_foot_loads=rule.scale_foot_loads,
        )
        info[case.name].scaled_foot_loads = rule.scale_foot_loads
        info[case.name].clipped = clipped
        info[case.name].wanted_amplitude = factor * info[case.name].probe_amplitude
        cases.append(scaled)
    return dataclasses.replace(scenario_set, cases=cases), info


def run_experiment(
    name,
    out_dir=None,
    progress=None,
    jobs: int = 1,
    calibration: str = DEFAULT_CALIBRATION,
    backend: str = "drake",
) -> ExperimentResult:
    """Run one experiment: a shipped name, a path to a YAML file, or a :class:`ScenarioSet`,
    on the prototype of ``calibration`` (:data:`biped_zmp.model.calibrations.CALIBRATIONS`).

    Returns an :class:`ExperimentResult` (logs, metrics, claims).  With ``out_dir``, runs are
    cached there (module docstring).  The set is validated first, with the case names its
    experiment's claims read (:data:`biped_zmp.experiments.scenarios.EXPERIMENT_CASES`), so
    a mistake stops before anything is simulated or written.  Amplitude rules are applied
    first (:func:`resolve_amplitude_rules`).  ``backend`` (:data:`BACKENDS`) says where the
    runs are simulated; every run's metadata records it.
    """
    t0 = time.perf_counter()
    check_choice("calibration", calibration, tuple(CALIBRATIONS))
    params = calibrated_prototype(calibration)
    if isinstance(name, ScenarioSet):
        sset = name
        # Before any run: a set built in Python gets the checks a loaded file gets.
        sset.validate(sset.name or "scenario", params)
    else:
        sset = load_scenario(name, params)
    sset, rules = resolve_amplitude_rules(sset, out_dir, progress, jobs, calibration, backend)
    runs = run_cases(sset, out_dir, progress, jobs, calibration, backend)
    metrics = {}
    for case in sset.cases:
        metrics[case.name] = case_metrics(
            case, {loop: runs[(case.name, loop)] for loop in case.loops}
        )
        if case.name in rules:
            rule = rules[case.name]
            loop = "closed" if rule.measure == "closed_margin" else "open"
            if rule.measure != "static_tilt_shift" and loop in metrics[case.name].loops:
                rule.achieved = _measured(metrics[case.name].loops[loop], rule.measure)
            metrics[case.name].amplitude_rule = rule
    claims = []
    fn = CLAIMS.get(sset.experiment)
    if fn is not None:
        ctx = ClaimContext(calibration, trunk_authority(calibration), rules)
        claims = [
            dataclasses.replace(c, experiment=sset.name) for c in fn(sset, metrics, runs, ctx)
        ]
    return ExperimentResult(
        scenario_set=sset,
        runs=runs,
        metrics=metrics,
        claims=claims,
        wall_s=time.perf_counter() - t0,
    )


def run_all(
    out_dir=None,
    progress=None,
    jobs: int = 1,
    names=EXPERIMENTS,
    calibration: str = DEFAULT_CALIBRATION,
    backend: str = "drake",
) -> dict:
    """Run the experiments (default all six) on ``calibration`` and return the
    ``metrics.json`` dictionary: ``{"experiments": {name: summary}, "claims": [...],
    "calibration", "authority", "versions", "model_fingerprint", "wall_s"}`` (plain JSON
    types, :func:`biped_zmp.util.jsonio.to_jsonable`)."""
    t0 = time.perf_counter()
    out = {
        "schema_version": R.SCHEMA_VERSION,
        "experiments": {},
        "claims": [],
        "calibration": calibration,
        "backend": backend,
    }
    for name in names:
        result = run_experiment(name, out_dir, progress, jobs, calibration, backend)
        out["experiments"][result.name] = result.summary(backend)
        out["claims"].extend(result.claims)
    out["authority"] = trunk_authority(calibration).to_dict()
    out["versions"] = _versions()
    out["model_fingerprint"] = model_fingerprint()
    out["wall_s"] = time.perf_counter() - t0
    return R.to_json(out)


def write_metrics_json(data: dict, path) -> Path:
    """Write ``data`` (from :func:`run_all`, typed results allowed) as indented JSON with the
    schema version; return the path."""
    return write_json(path, {"schema_version": R.SCHEMA_VERSION, **R.to_json(data)})
