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
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np

from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.experiments import metrics as M
from biped_zmp.experiments.authority import TrunkAuthority, trunk_authority
from biped_zmp.experiments.calibration_regulators import regulators_for_calibration
from biped_zmp.experiments.catalog import BACKENDS
from biped_zmp.experiments.claims import CLAIMS
from biped_zmp.experiments.scenarios import (
    Scenario,
    ScenarioSet,
    is_schedule_file,
    load_scenario,
    scale_amplitudes,
    scenario_events,
    scenario_to_config,
)
from biped_zmp.model.calibrations import CALIBRATIONS, DEFAULT_CALIBRATION, calibrated_prototype
from biped_zmp.model.statics import static_tilt_shift
from biped_zmp.simulation.cascade import CascadeLog, build_cascade_diagram, outer_loop_controller
from biped_zmp.simulation.kernel import simulate_cascade_kernel
from biped_zmp.util.fingerprint import source_fingerprint
from biped_zmp.util.jsonio import dumps, to_jsonable, write_json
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
    metrics: dict  # case -> case_metrics(...)
    claims: list
    wall_s: float

    @property
    def name(self) -> str:
        return self.scenario_set.name

    def log(self, case: str, loop: str = "closed"):
        return self.runs[(case, loop)].log

    def summary(self) -> dict:
        """The JSON-able entry of this experiment in ``metrics.json``."""
        s = self.scenario_set
        return {
            "name": s.name,
            "experiment": s.experiment,
            "paper_figure": s.paper_figure,
            "description": s.description,
            "claims": self.claims,
            "cases": self.metrics,
            "runs": {
                f"{c}/{l}": {"wall_s": r.wall_s, "cached": r.cached, "key": r.metadata.get("key")}
                for (c, l), r in self.runs.items()
            },
            "wall_s": self.wall_s,
        }


def model_fingerprint() -> str:
    """SHA-256 (16 hex digits) over the source of every module a simulation imports."""
    return source_fingerprint(SIMULATION_ROOTS)


def _physics_dict(case: Scenario, loop: str) -> dict:
    d = case.to_dict()
    for k in ("name", "description", "metrics", "closed_loop", "open_loop_counterpart"):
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
) -> str:
    """Cache key of one run: hash of the simulation-relevant fields, the calibration, the
    backend and the model."""
    payload = {
        "physics": _physics_dict(case, loop),
        "calibration": calibration,
        "model": fingerprint or model_fingerprint(),
        "format": _FORMAT_VERSION,
    }
    if backend != "drake":  # the Drake runs keep their keys
        payload["backend"] = backend
    text = json.dumps(payload, sort_keys=True, default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def _versions() -> dict:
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
):
    """Build and simulate one run of the prototype of ``calibration`` on ``backend``
    (:data:`BACKENDS`); return ``(log, metadata)``."""
    check_choice("backend", backend, BACKENDS)
    fp = model_fingerprint()
    config = scenario_to_config(
        case, closed_loop=(loop == "closed"), params=calibrated_prototype(calibration)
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
        "key": run_key(case, loop, fp, calibration, backend),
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
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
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


def _job(args):
    """Process-pool worker: simulate, save (if asked), return arrays + metadata.

    The file is named by the key computed with the fingerprint of the code that ran (in
    ``simulate_run``), so a model edited while a job runs never files a result under the
    old model's key."""
    case, loop, set_name, runs_dir, calibration, backend = args
    log, meta = simulate_run(case, loop, set_name, calibration, backend)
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
) -> dict:
    """Run (or read from the cache) every run of every case on the prototype of
    ``calibration``, on ``backend``; ``{(case, loop): RunRecord}``."""
    check_choice("backend", backend, BACKENDS)
    say = progress or (lambda msg: None)
    runs_dir = None if out_dir is None else Path(out_dir) / "runs"
    fp = model_fingerprint()
    todo, records = [], {}
    for case in scenario_set.cases:
        for loop in case.loops:
            key = run_key(case, loop, fp, calibration, backend)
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
        unique.setdefault(run_key(case, loop, fp, calibration, backend), (case, loop, path))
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
                )
            )
            results[key] = (_Log(t, signals), meta)
            say(f"{scenario_set.name}/{c.name}/{l}: {meta['wall_s']:.1f} s wall")
    for case, loop, _ in todo:
        log, meta = results[run_key(case, loop, fp, calibration, backend)]
        if meta["model_fingerprint"] != fp:
            say(
                f"{scenario_set.name}/{case.name}/{loop}: the model's source changed while "
                "running; the result is filed under the new model's key"
            )
        records[(case.name, loop)] = RunRecord(case.name, loop, log, meta, float(meta["wall_s"]))
    return records


# ------------------------------------------------------------------------------------------
# Metrics of one case.
# ------------------------------------------------------------------------------------------


def _zmp(log):
    return np.asarray(log["zmp"])[0]


def _event_windows(case: Scenario):
    events = scenario_events(case)
    out = []
    for i, ev in enumerate(events):
        end = events[i + 1]["time_s"] - 1e-6 if i + 1 < len(events) else case.duration_s
        out.append((ev, ev["time_s"], end))
    return out


def _run_metrics(case: Scenario, log, zref: float, meta: dict, open_log=None) -> dict:
    ms = case.metrics
    t = np.asarray(log.t)
    z = _zmp(log)
    windows = _event_windows(case)
    t_first = windows[0][1] if windows else 0.0
    a0 = ms.analysis_start_s if ms.analysis_start_s is not None else t_first
    a1 = ms.analysis_end_s if ms.analysis_end_s is not None else case.duration_s
    mean, amp = M.mean_and_amplitude(t, z, a0, a1)
    out = {
        "zmp_reference": zref,
        "analysis_window_s": [a0, a1],
        "margin": M.stability_margin(t, z, zref, a0, a1),
        "rms": M.rms(t, z, zref, a0, a1),
        "mean_deviation": mean - zref,
        "amplitude": amp,
        "margin_true_zmp": M.stability_margin(t, np.asarray(log["true_zmp"])[0], zref, a0, a1),
        "time_outside_support_s": M.time_outside_support(t, z, 1.0),
        "time_contact_lost_s": float(
            np.sum(np.diff(t, append=t[-1])[np.asarray(log["contact_valid"])[0] < 0.5])
        ),
    }
    events = []
    for ev, te, tend in windows:
        pre = M.pre_event_level(t, z, te, ms.pre_event_s)
        open_step = None
        if open_log is not None:
            to, zo = np.asarray(open_log.t), _zmp(open_log)
            pre_o = M.pre_event_level(to, zo, te, ms.pre_event_s)
            end_o = float(np.mean(zo[M.window_mask(to, tend - ms.pre_event_s, tend)]))
            open_step = end_o - pre_o
        band = ms.settling_band_min
        if open_step is not None:
            band = max(band, ms.settling_band_fraction * abs(open_step))
        m = M.window_mask(t, te, tend)
        k_peak = int(np.argmax(np.abs(z[m] - pre)))
        events.append(
            {
                "time_s": te,
                "kind": ev["kind"],
                "label": ev["label"],
                "window_s": [te, tend],
                "band": band,
                "open_loop_step": open_step,
                "pre_event_level": pre,
                "settling_time_s": M.settling_time(t, z, zref, band, te, tend),
                "peak_excursion": M.peak_excursion(t, z, te, tend, ms.pre_event_s),
                "peak_time_s": float(t[m][k_peak]),
                "final_deviation": float(z[m][-1] - zref),
            }
        )
    out["events"] = events
    sliding_start = ms.sliding_start_for(case.duration_s)
    te = M.tracking_error_stats(log, sliding_start)
    out["tracking"] = te
    s_a = SlidingModeGains().s_a
    sl = M.sliding_band_exits(t, np.asarray(log["sliding_variables"]), s_a, sliding_start)
    out["sliding"] = {"s_a": list(s_a), "ankle": sl[0], "trunk": sl[1]}
    tr = np.asarray(log["trunk_motor_reference"])
    op = meta.get("outer_loop_params") or {}
    lo = op.get("trunk_min_motor_rad", -math.inf)
    hi = op.get("trunk_max_motor_rad", math.inf)
    out["trunk_set_point"] = {
        "min_motor_rad": float(tr[0].min()),
        "max_motor_rad": float(tr[0].max()),
        "limits_motor_rad": [lo, hi],
        "time_at_limit_s": M.time_at_limits(t, tr[0], lo, hi, 1.0),
        "max_abs_speed_motor_rad_per_s": float(np.max(np.abs(tr[1]))),
    }
    sw = M.switching_events(t, np.asarray(log["active_regulator"])[0])
    out["switching"] = sw
    idx = [e["index"] for e in sw]
    speed_jumps = M.set_point_jumps(t, tr[1], idx, ms.jump_window_s)
    vlim = op.get("speed_limit_motor_rad_per_s")
    for k, jump in zip(idx, speed_jumps):
        # A switch whose speed set point rides the limit: the limit shapes the increments.
        near = np.abs(tr[1][max(k - 1, 0) : k + 2])
        jump["at_speed_limit"] = bool(vlim is not None and np.any(near >= 0.99 * vlim))
    out["set_point_jumps"] = {
        "position": M.set_point_jumps(t, tr[0], idx, ms.jump_window_s),
        "speed": speed_jumps,
    }
    return out


def case_metrics(case: Scenario, runs: dict) -> dict:
    """Metrics of each run of one case (``runs``: loop -> RunRecord)."""
    out = {"description": case.description, "loops": {}}
    open_rec = runs.get("open")
    for loop, rec in runs.items():
        zref = rec.metadata.get("zmp_reference", case.zmp_reference)
        out["loops"][loop] = _run_metrics(
            case, rec.log, float(zref), rec.metadata, None if open_rec is None else open_rec.log
        )
        out["loops"][loop]["wall_s"] = rec.wall_s
        out["loops"][loop]["cached"] = rec.cached
    return out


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


def _measured(loop_metrics: dict, measure: str) -> float:
    if measure == "open_mean":
        return abs(loop_metrics["mean_deviation"])
    return float(loop_metrics["margin"])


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
    ``{"measure", "target", "relative_to", "probe_value", "factor", "clipped", "from_case"}``.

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
            measured = _measured(_run_metrics(case, rec.log, zref, rec.metadata), rule.measure)
        target = rule.target * (reach if rule.relative_to == "static_reach" else 1.0)
        ankle = case.disturbances.ankle_sinusoid
        info[case.name] = {
            "probe_amplitude": (
                ankle.amplitude_motor_rad if ankle is not None else _largest_tilt_rad(case)
            ),
            "measure": rule.measure,
            "target_setting": rule.target,
            "relative_to": rule.relative_to,
            "target": target,
            "probe_value": measured,
            "factor": target / measured if measured > 0 else math.nan,
            "from_case": None,
        }
    for case in scenario_set.cases:
        rule = rules.get(case.name)
        if rule is None:
            cases.append(case)
            continue
        if rule.from_case is not None:
            info[case.name] = dict(info[rule.from_case], from_case=rule.from_case)
        factor = info[case.name]["factor"]
        require(
            math.isfinite(factor),
            f"{scenario_set.name}.{case.name}.amplitude_rule",
            "a rule whose probe run moves the measured quantity (the probe measured 0)",
            factor,
        )
        scaled, clipped = scale_amplitudes(case, factor, calibrated_prototype(calibration))
        info[case.name]["clipped"] = clipped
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
            metrics[case.name]["amplitude_rule"] = rules[case.name]
    claims = []
    fn = CLAIMS.get(sset.experiment)
    if fn is not None:
        ctx = ClaimContext(calibration, trunk_authority(calibration), rules)
        claims = fn(sset, metrics, runs, ctx)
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
    out = {"experiments": {}, "claims": [], "calibration": calibration, "backend": backend}
    for name in names:
        result = run_experiment(name, out_dir, progress, jobs, calibration, backend)
        out["experiments"][result.name] = result.summary()
        out["claims"].extend(dict(c, experiment=result.name) for c in result.claims)
    out["authority"] = trunk_authority(calibration).to_dict()
    out["versions"] = _versions()
    out["model_fingerprint"] = model_fingerprint()
    out["wall_s"] = time.perf_counter() - t0
    return to_jsonable(out)


def write_metrics_json(data: dict, path) -> Path:
    """Write ``data`` (from :func:`run_all`) as indented JSON; return the path."""
    return write_json(path, data)
