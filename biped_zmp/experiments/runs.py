"""The paper's experiments E1-E6 (PAPER.md section 7): run the scenarios, compute the metrics
and judge each claim against what the model produces.

:func:`run_experiment` runs every case of a scenario file (closed loop and, where the file asks
for it, the open-loop counterpart), computes the metrics (:mod:`biped_zmp.experiments.metrics`) and, for
the shipped experiments, the claims.  :func:`run_all` does all six and returns the dictionary
written to ``metrics.json``.

Each claim is ``{"id", "claim", "paper", "model", "verdict", "note"}``: the paper's value, the
model's value (numbers), ``"pass"`` or ``"fail"`` as it comes out, and a note with the physical
reason where the model does not reproduce the claim.  All claim logic is in this module
(:data:`CLAIMS`); the scenario files hold only the situations and the documented metric bands.

Caching
-------
With ``out_dir``, every finished run is saved as ``out_dir/runs/<key>.npz`` (all logged signals
plus JSON metadata: scenario, parameters repr, outer-loop parameters, package versions, seed,
model fingerprint, wall time).  ``<key>`` hashes the fields that change the simulation (not
names, descriptions or metric settings; for the open loop not the controller either) together
with a fingerprint of the model's source files, so a rerun reuses every run already computed
and a change to the model recomputes.  Files are written atomically: an interrupted job loses
only the run in progress.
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
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped_zmp.util.fingerprint import source_fingerprint
from biped_zmp.experiments import metrics as M
from biped_zmp.experiments.scenarios import (Scenario, ScenarioSet, load_scenario, scenario_events,
                                 scenario_to_config, static_zmp)

__all__ = [
    "EXPERIMENTS",
    "RunRecord",
    "ExperimentResult",
    "model_fingerprint",
    "run_key",
    "simulate_run",
    "run_cases",
    "case_metrics",
    "CLAIMS",
    "run_experiment",
    "run_all",
    "run_and_report",
    "write_metrics_json",
    "static_zmp_sensitivities",
]

#: The shipped experiments in order.
EXPERIMENTS = ("e1_load_steps", "e2_platform_step", "e3_platform_sinusoid", "e4_combined",
               "e5_ankle_sinusoid", "e6_switching")

#: The modules a simulation is built from; the cache fingerprint covers everything they import.
SIMULATION_ROOTS = ("biped_zmp.experiments.scenarios", "biped_zmp.simulation.cascade",
                    "biped_zmp.simulation.batch")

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


class _Log:
    """A CascadeLog read back from the cache (same interface: ``t``, ``signals``, ``[]``)."""

    def __init__(self, t, signals):
        self.t = t
        self.signals = signals

    def __getitem__(self, name):
        return self.signals[name]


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
            "name": s.name, "experiment": s.experiment, "paper_figure": s.paper_figure,
            "description": s.description, "claims": self.claims, "cases": self.metrics,
            "runs": {f"{c}/{l}": {"wall_s": r.wall_s, "cached": r.cached,
                                  "key": r.metadata.get("key")}
                     for (c, l), r in self.runs.items()},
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
        for k in ("controller", "end_region_offset_motor_rad", "k_ff"):
            d.pop(k)
    d["loop"] = loop
    return d


def run_key(case: Scenario, loop: str, fingerprint: str | None = None) -> str:
    """Cache key of one run: hash of the simulation-relevant fields and the model."""
    payload = {"physics": _physics_dict(case, loop),
               "model": fingerprint or model_fingerprint(), "format": _FORMAT_VERSION}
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
            from importlib.metadata import version

            out["pydrake"] = version("drake")
        except Exception:  # noqa: BLE001
            pass
    try:
        from importlib.metadata import version

        out["biped_zmp"] = version("biped_zmp")
    except Exception:  # noqa: BLE001
        out["biped_zmp"] = None
    return out


def simulate_run(case: Scenario, loop: str, set_name: str = ""):
    """Build and simulate one run; return ``(log, metadata)``."""
    fp = model_fingerprint()
    config = scenario_to_config(case, closed_loop=(loop == "closed"))
    from biped_zmp.simulation.cascade import build_cascade_diagram

    t0 = time.perf_counter()
    cascade = build_cascade_diagram(config)
    log = cascade.simulate(case.duration_s)
    wall = time.perf_counter() - t0
    outer = getattr(cascade.outer_loop, "params", None)
    meta = {
        "format": _FORMAT_VERSION, "scenario_set": set_name, "case": case.name, "loop": loop,
        "scenario": case.to_dict(), "zmp_reference": config.zmp_reference,
        "config_repr": repr(config),
        "outer_loop_params": dataclasses.asdict(outer) if outer is not None else None,
        "versions": _versions(), "noise_seed": config.noise_seed,
        "force_noise_std_N": config.force_noise_std_N,
        "model_fingerprint": fp, "key": run_key(case, loop, fp),
        "wall_s": wall, "created": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    return log, meta


def _save_run(path: Path, log, meta: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {"t": np.asarray(log.t)}
    for name, value in log.signals.items():
        arrays[f"sig__{name}"] = np.asarray(value)
    arrays["metadata"] = np.array(json.dumps(meta, default=repr))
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
    case, loop, set_name, runs_dir = args
    log, meta = simulate_run(case, loop, set_name)
    if runs_dir is not None:
        _save_run(Path(runs_dir) / f"{meta['key']}.npz", log, meta)
    return np.asarray(log.t), {k: np.asarray(v) for k, v in log.signals.items()}, meta


def run_cases(scenario_set: ScenarioSet, out_dir=None, progress=None, jobs: int = 1) -> dict:
    """Run (or read from the cache) every run of every case; ``{(case, loop): RunRecord}``."""
    say = progress or (lambda msg: None)
    runs_dir = None if out_dir is None else Path(out_dir) / "runs"
    fp = model_fingerprint()
    todo, records = [], {}
    for case in scenario_set.cases:
        for loop in case.loops:
            key = run_key(case, loop, fp)
            path = None if runs_dir is None else runs_dir / f"{key}.npz"
            if path is not None and path.is_file():
                try:
                    log, meta = _load_run(path)
                    records[(case.name, loop)] = RunRecord(case.name, loop, log, meta,
                                                           float(meta.get("wall_s", 0.0)),
                                                           cached=True)
                    say(f"{scenario_set.name}/{case.name}/{loop}: cached ({path.name})")
                    continue
                except (OSError, ValueError, KeyError) as error:
                    say(f"{scenario_set.name}/{case.name}/{loop}: unreadable cache "
                        f"{path.name} ({error}), recomputing")
            todo.append((case, loop, path))
    # Runs that share a key (e.g. one open loop for several controllers) are computed once.
    unique = {}
    for case, loop, path in todo:
        unique.setdefault(run_key(case, loop, fp), (case, loop, path))
    results = {}
    if jobs > 1 and len(unique) > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=jobs, mp_context=ctx) as pool:
            futures = {key: pool.submit(_job, (c, l, scenario_set.name,
                                               None if runs_dir is None else str(runs_dir)))
                       for key, (c, l, p) in unique.items()}
            for key, fut in futures.items():
                t, signals, meta = fut.result()
                results[key] = (_Log(t, signals), meta)
                c, l, _ = unique[key]
                say(f"{scenario_set.name}/{c.name}/{l}: simulated {c.duration_s:g} s in "
                    f"{meta['wall_s']:.1f} s wall")
    else:
        for key, (c, l, p) in unique.items():
            say(f"{scenario_set.name}/{c.name}/{l}: simulating {c.duration_s:g} s ...")
            t, signals, meta = _job((c, l, scenario_set.name,
                                     None if runs_dir is None else str(runs_dir)))
            results[key] = (_Log(t, signals), meta)
            say(f"{scenario_set.name}/{c.name}/{l}: {meta['wall_s']:.1f} s wall")
    for case, loop, _ in todo:
        log, meta = results[run_key(case, loop, fp)]
        if meta["model_fingerprint"] != fp:
            say(f"{scenario_set.name}/{case.name}/{loop}: the model's source changed while "
                "running; the result is filed under the new model's key")
        records[(case.name, loop)] = RunRecord(case.name, loop, log, meta,
                                               float(meta["wall_s"]))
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
        "time_contact_lost_s": float(np.sum(np.diff(t, append=t[-1])[
            np.asarray(log["contact_valid"])[0] < 0.5])),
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
        events.append({
            "time_s": te, "kind": ev["kind"], "label": ev["label"], "window_s": [te, tend],
            "band": band, "open_loop_step": open_step, "pre_event_level": pre,
            "settling_time_s": M.settling_time(t, z, zref, band, te, tend),
            "peak_excursion": M.peak_excursion(t, z, te, tend, ms.pre_event_s),
            "peak_time_s": float(t[m][k_peak]),
            "final_deviation": float(z[m][-1] - zref),
        })
    out["events"] = events
    te = M.tracking_error_stats(log, ms.sliding_start_s)
    out["tracking"] = te
    from biped_zmp.control.inner_loop import SlidingModeGains

    s_a = SlidingModeGains().s_a
    sl = M.sliding_band_exits(t, np.asarray(log["sliding_variables"]), s_a, ms.sliding_start_s)
    out["sliding"] = {"s_a": list(s_a), "ankle": sl[0], "trunk": sl[1]}
    tr = np.asarray(log["trunk_motor_reference"])
    op = meta.get("outer_loop_params") or {}
    lo = op.get("trunk_min_motor_rad", -math.inf)
    hi = op.get("trunk_max_motor_rad", math.inf)
    out["trunk_set_point"] = {
        "min_motor_rad": float(tr[0].min()), "max_motor_rad": float(tr[0].max()),
        "limits_motor_rad": [lo, hi],
        "time_at_limit_s": M.time_at_limits(t, tr[0], lo, hi, 1.0),
        "max_abs_speed_motor_rad_per_s": float(np.max(np.abs(tr[1]))),
    }
    sw = M.switching_events(t, np.asarray(log["active_regulator"])[0])
    out["switching"] = sw
    idx = [e["index"] for e in sw]
    out["set_point_jumps"] = {
        "position": M.set_point_jumps(t, tr[0], idx, ms.jump_window_s),
        "speed": M.set_point_jumps(t, tr[1], idx, ms.jump_window_s),
    }
    return out


def case_metrics(case: Scenario, runs: dict) -> dict:
    """Metrics of each run of one case (``runs``: loop -> RunRecord)."""
    out = {"description": case.description, "loops": {}}
    open_rec = runs.get("open")
    for loop, rec in runs.items():
        zref = rec.metadata.get("zmp_reference", case.zmp_reference)
        out["loops"][loop] = _run_metrics(case, rec.log, float(zref), rec.metadata,
                                          None if open_rec is None else open_rec.log)
        out["loops"][loop]["wall_s"] = rec.wall_s
        out["loops"][loop]["cached"] = rec.cached
    return out


# ------------------------------------------------------------------------------------------
# Claims (all claim logic lives here).
# ------------------------------------------------------------------------------------------

def _claim(cid, claim, paper, model, ok, note=""):
    return {"id": cid, "claim": claim, "paper": paper, "model": model,
            "verdict": "pass" if ok else "fail", "note": note}


def _secs(x):
    """A settling time for the claim text: '1.41 s' or 'never'."""
    return "never" if x is None else f"{x:.3g} s"


def _ev_name(ev):
    return {"load_placed": "placed", "load_removed": "removed"}.get(ev["kind"], ev["kind"])


def _claims_e1(sset, metrics, runs):
    claims = []
    settle_parts, settle_ok, settle_notes = [], True, []
    peak_parts, peak_ok, peak_notes = [], True, []
    sl_parts, sl_ok = [], True
    for case in sset.cases:
        cm = metrics[case.name]["loops"]
        closed, opened = cm["closed"], cm.get("open")
        log = runs[(case.name, "closed")].log
        t = np.asarray(log.t)
        tr = np.asarray(log["trunk_motor_reference"])[0]
        lo, hi = closed["trunk_set_point"]["limits_motor_rad"]
        for k, ev in enumerate(closed["events"]):
            name = f"{case.name} {_ev_name(ev)}"
            ts = ev["settling_time_s"]
            ok = ts is not None and 1.0 <= ts <= 3.0
            settle_ok &= ok
            settle_parts.append(f"{name}: {_secs(ts)} (band {ev['band']:.4f})")
            if not ok:
                at_lim = M.time_at_limits(t, tr, lo, hi, 1.0, ev["window_s"][0],
                                          ev["window_s"][1])
                if ts is None and at_lim > 0:
                    settle_notes.append(
                        f"{name}: the trunk set point sits at its travel limit for {at_lim:.2f} s "
                        f"(anti-windup) and the ZMP stays {ev['final_deviation']:+.4f} from the "
                        f"reference: the open-loop step {ev['open_loop_step']:+.4f} exceeds "
                        "what the trunk can correct (eq. 9's DC gain: the trunk's whole travel "
                        "moves the ZMP by about +-0.04, less far from the SMART centre)")
                elif ts is None:
                    settle_notes.append(f"{name}: still {ev['final_deviation']:+.4f} from the "
                                        "reference at the end of the window")
                elif ts < 1.0:
                    settle_notes.append(f"{name}: faster than the claim's 1-3 s range")
                else:
                    settle_notes.append(f"{name}: slower than 3 s")
            if opened is not None:
                po = opened["events"][k]["peak_excursion"]
                pc = ev["peak_excursion"]
                ok = pc < po
                peak_ok &= ok
                peak_parts.append(f"{name}: closed {pc:.4f} / open {po:.4f}")
                if not ok:
                    i = int(np.searchsorted(t, ev["peak_time_s"]))
                    moved = float(tr[min(i, tr.size - 1)] - M.pre_event_level(
                        t, tr, ev["time_s"], case.metrics.pre_event_s))
                    if ev["kind"] == "load_removed" and abs(ev["pre_event_level"]) > ev["band"]:
                        why = (f"the closed loop had not removed the placed load's shift "
                               f"(pre-event level {ev['pre_event_level']:+.4f}), so the removal "
                               "step starts from further away")
                    else:
                        why = ("the trunk's first motion pushes the ZMP the wrong way (the "
                               "right-half-plane zero of eq. 9 at +4.5 rad/s)")
                    peak_notes.append(f"{name}: closed-loop peak {100 * (pc / po - 1):.1f} % "
                                      f"above the open loop at t = {ev['peak_time_s']:.3f} s, "
                                      f"trunk set point moved {moved:+.1f} motor rad by then: "
                                      f"{why}")
        sl = closed["sliding"]
        ms = case.metrics
        for joint in ("ankle", "trunk"):
            s = sl[joint]
            ok = (1.0 - s["fraction_outside"] >= ms.sliding_inside_fraction_min
                  and s["longest_exit_s"] <= ms.sliding_exit_max_s)
            sl_ok &= ok
            sl_parts.append(f"{case.name} {joint}: {100 * (1 - s['fraction_outside']):.1f} % "
                            f"inside, {s['exits']} exits, longest {1e3 * s['longest_exit_s']:.1f}"
                            f" ms, max |phi| {s['max_abs_phi']:.1f}")
    claims.append(_claim(
        "E1.settling", "closed loop restores the reference ZMP after each mass is placed or "
        "removed, settling time within 1-3 s", "about 2 s", "; ".join(settle_parts), settle_ok,
        "; ".join(settle_notes)))
    claims.append(_claim(
        "E1.peak", "closed-loop peak ZMP excursion below the open-loop one for every mass and "
        "side", "always below", "; ".join(peak_parts), peak_ok, "; ".join(peak_notes)))
    ms = sset.cases[0].metrics
    claims.append(_claim(
        "E1.sliding", f"the sliding surfaces phi_i = 0 attract the joint errors: |phi_i| <= s_a "
        f"on >= {100 * ms.sliding_inside_fraction_min:.0f} % of the samples after "
        f"{ms.sliding_start_s} s, and excursions outside the band return within "
        f"{1e3 * ms.sliding_exit_max_s:.0f} ms (Fig. 22)",
        "errors attracted to phi = 0; under a large disturbance one state leaves the "
        "quasi-sliding band and returns quickly", "; ".join(sl_parts), sl_ok,
        "" if sl_ok else "the 12 V amplifier limit makes the loop chatter in a band whose edge "
        "is near s_a = 20 (README, 'the 0.9 ms sampling'); excursions above are the chatter "
        "peaks, not disturbance-driven exits"))
    return claims


def _claims_e2(sset, metrics, runs):
    case = sset.cases[0]
    closed = metrics[case.name]["loops"]["closed"]
    opened = metrics[case.name]["loops"].get("open")
    ev = closed["events"][0]
    ts = ev["settling_time_s"]
    ok = ts is not None and 2.0 <= ts <= 6.0
    model = (f"closed-loop settling {_secs(ts)} into +-{ev['band']:.4f} (10 % of the open-loop "
             f"step {ev['open_loop_step']:+.4f}); closed-loop peak {ev['peak_excursion']:.3f}")
    if opened is not None:
        model += f", open-loop peak {opened['events'][0]['peak_excursion']:.3f}"
    note = ""
    if not ok:
        lim = closed["trunk_set_point"]["time_at_limit_s"]
        note = ("trunk set point at its travel limit for %.2f s" % lim if lim > 0 else
                ("faster than the claim's range" if ts is not None and ts < 2 else
                 "does not settle within the 2-6 s range"))
    return [_claim("E2.settling", "closed loop stabilises the ZMP after a platform step within "
                   "2-6 s", "about 4 s", model, ok, note)]


def _sensitivity_at(freq_hz: float) -> float:
    """|S(j w)| of eq. 9 with the printed eq. 16 (unscaled reading): the linear loop's
    disturbance attenuation at the platform frequency."""
    from biped_zmp.design import hinf
    from biped_zmp.paper import equations as paper_models
    from biped_zmp.design.chain import paper_regulator

    S, _, _ = hinf.closed_loop_maps(paper_models.plant_gp(), paper_regulator("eq16"))
    return float(abs(S(2j * math.pi * freq_hz)))


def _claims_e3(sset, metrics, runs):
    claims = []
    case = sset.case("level_mean")
    cm = metrics[case.name]["loops"]
    mc, mo = cm["closed"]["margin"], cm["open"]["margin"]
    ratio = mc / mo
    f = case.disturbances.platform_sinusoids[0].frequency_hz
    s_mag = _sensitivity_at(f)
    ok = 0.35 <= ratio <= 0.65
    note = ""
    if not ok:
        note = (f"the open-loop ZMP oscillates about its reference (mean "
                f"{cm['open']['mean_deviation']:+.4f}), so there is no mean to reject; at "
                f"{f:g} Hz ({2 * math.pi * f:.2f} rad/s) the loop's sensitivity |S| = "
                f"{s_mag:.2f} (eq. 9 with eq. 16: bandwidth about 1 rad/s, limited by the "
                f"right-half-plane zero at 4.5 rad/s) amplifies instead of attenuating, and the "
                "trunk's whole travel moves the ZMP by only about +-0.04, far below the 0.2 "
                "amplitude")
    claims.append(_claim(
        "E3.margin", "closed/open ZMP stability margin ratio in 0.35-0.65 under a platform "
        "sinusoid whose open-loop margin is about 0.2", "0.2 -> 0.1 (ratio 0.5)",
        f"open {mo:.3f}, closed {mc:.3f}, ratio {ratio:.2f} (closed amplitude "
        f"{cm['closed']['amplitude']:.3f}, open {cm['open']['amplitude']:.3f})", ok, note))
    if any(c.name == "tilted_mean" for c in sset.cases):
        cm = metrics["tilted_mean"]["loops"]
        c, o = cm["closed"], cm["open"]
        rej = abs(c["mean_deviation"]) <= 0.1 * abs(o["mean_deviation"])
        only = c["amplitude"] >= 0.9 * o["amplitude"]
        note = ""
        if not rej:
            lim = c["trunk_set_point"]["time_at_limit_s"]
            note = (f"the open-loop mean {o['mean_deviation']:+.3f} exceeds the trunk's "
                    f"authority (about +-0.04): the set point sits at its travel limit for "
                    f"{lim:.2f} s of the run")
        claims.append(_claim(
            "E3.mean_only", "closed loop rejects the mean only (reading: platform oscillating "
            "about a tilted mean, case tilted_mean): |closed mean| <= 10 % of the open-loop "
            "mean, closed amplitude >= 90 % of the open-loop amplitude",
            "mean rejected, oscillation kept; margin 0.2 -> 0.1",
            f"mean open {o['mean_deviation']:+.4f} -> closed {c['mean_deviation']:+.4f}; "
            f"amplitude open {o['amplitude']:.4f} -> closed {c['amplitude']:.4f}; margin "
            f"open {o['margin']:.3f} -> closed {c['margin']:.3f} (ratio "
            f"{c['margin'] / o['margin']:.2f})", rej and only, note))
    return claims


def _claims_e4(sset, metrics, runs):
    case = sset.cases[0]
    cm = metrics[case.name]["loops"]
    mc = cm["closed"]["margin"]
    model = f"closed-loop margin {mc:.4f}"
    note = ""
    if "open" in cm:
        mo = cm["open"]["margin"]
        model += f" (open loop {mo:.4f})"
        if mo <= 0.1:
            note = ("the open loop also stays within 0.1 with these disturbances, so the "
                    "bound alone does not show the closed loop's effect")
    return [_claim("E4.margin", "ZMP stability margin at most 0.1 under platform rotation plus "
                   "1 kg masses", "below 0.1", model, mc <= 0.1, note)]


def static_zmp_sensitivities(step_motor_rad: float = 5.0) -> dict:
    """Static d(ZMP)/d(gamma) of the ankle and trunk motors at the SMART centres [ZMP units
    per motor rad] (central differences of :func:`biped_zmp.experiments.scenarios.static_zmp`) and the
    feedforward gain that would cancel an ankle motion statically, ``-dz/dg1 / dz/dg2``."""
    from biped_zmp.model.params import PrototypeParams

    p = PrototypeParams()
    g1, g2 = p.ankle_smart.motor_angle_centre_rad, p.trunk_smart.motor_angle_centre_rad
    h = step_motor_rad
    d1 = (static_zmp(p, g1 + h, g2) - static_zmp(p, g1 - h, g2)) / (2 * h)
    d2 = (static_zmp(p, g1, g2 + h) - static_zmp(p, g1, g2 - h)) / (2 * h)
    return {"ankle_per_motor_rad": d1, "trunk_per_motor_rad": d2,
            "compensating_k_ff": -d1 / d2}


def _claims_e5(sset, metrics, runs):
    m0 = metrics["no_ff"]["loops"]["closed"]["margin"]
    mf = metrics["ff"]["loops"]["closed"]["margin"]
    factor = m0 / mf
    ok = factor >= 2.0
    kff = sset.case("ff").k_ff
    model = f"margin without FF {m0:.4f}, with K_FF = {kff:g} {mf:.4f}: factor {factor:.2f}"
    if "open" in metrics["no_ff"]["loops"]:
        model += f" (open loop {metrics['no_ff']['loops']['open']['margin']:.4f})"
    note = ""
    if any(c.name == "ff_opposite_sign" for c in sset.cases):
        mm = metrics["ff_opposite_sign"]["loops"]["closed"]["margin"]
        model += (f"; sign check K_FF = {sset.case('ff_opposite_sign').k_ff:g}: "
                  f"{mm:.4f} (factor {m0 / mm:.2f})")
    if not ok:
        s = static_zmp_sensitivities()
        f = sset.case("no_ff").disturbances.ankle_sinusoid.frequency_hz
        open_m = metrics["no_ff"]["loops"].get("open", {}).get("margin")
        if open_m is not None and open_m < m0:
            note = (f"without feedforward the closed loop is worse than the open loop "
                    f"({m0:.4f} against {open_m:.4f}): at {f:g} Hz "
                    f"({2 * math.pi * f:.2f} rad/s) |S| = {_sensitivity_at(f):.2f} (eq. 9 with "
                    "eq. 16).  ")
        note += (f"Static ZMP sensitivities at the SMART centres: ankle "
                f"{s['ankle_per_motor_rad']:+.3e}, trunk {s['trunk_per_motor_rad']:+.3e} per "
                f"motor rad: both motors move the ZMP the same way, so in this model's sign "
                f"conventions a compensating feedforward needs K_FF < 0 (static cancellation at "
                f"K_FF = {s['compensating_k_ff']:+.2f}); the printed +1.25 adds to the "
                "disturbance, and even -1.25 cancels only a fraction of it.  The paper's "
                "ankle/trunk sign convention is not printed (the model's comes from eq. 9 and "
                "Delta_hat, README)")
    return [_claim("E5.feedforward", "feedforward K_FF = 1.25 improves the ZMP margin under an "
                   "ankle sinusoid by a factor of at least 2", "0.1 -> 0.04 (factor 2.5)",
                   model, ok, note)]


def _claims_e6(sset, metrics, runs):
    case = sset.case("scheduled")
    c = metrics[case.name]["loops"]["closed"]
    ms = case.metrics
    sw = c["switching"]
    to_c = sum(1 for e in sw if e["to"] == 0)
    to_e = sum(1 for e in sw if e["to"] == 1)
    jp = c["set_point_jumps"]
    worst_pos = max((j["ratio"] for j in jp["position"]), default=0.0)
    worst_speed = max((j["ratio"] for j in jp["speed"]), default=0.0)
    settle = [e["settling_time_s"] for e in c["events"]]
    stable = (all(s is not None for s in settle) and c["time_outside_support_s"] == 0.0
              and np.isfinite(c["margin"]))
    no_jump = worst_pos <= ms.jump_ratio_max and worst_speed <= ms.jump_ratio_max
    switched = to_c >= 1 and to_e >= 1
    ok = switched and no_jump and stable
    model = (f"{len(sw)} switches ({to_c} to C_red_C, {to_e} to C_red_E) at "
             f"{[round(e['time_s'], 3) for e in sw]} s; set-point increment at a switch / "
             f"largest nearby: position {worst_pos:.2f}, speed {worst_speed:.2f} (jump above "
             f"{ms.jump_ratio_max:g}); settling after each event "
             f"{', '.join(_secs(s) for s in settle)} "
             f"(bands {[round(e['band'], 4) for e in c['events']]}); margin {c['margin']:.4f}")
    notes = []
    if not switched:
        notes.append("the scenario did not make the loop switch both ways")
    if not no_jump:
        log = runs[(case.name, "closed")].log
        t = np.asarray(log.t)
        tr = np.asarray(log["trunk_motor_reference"])
        lim = (c.get("trunk_set_point") or {}).get("max_abs_speed_motor_rad_per_s")
        for e, jpos, jspd in zip(sw, jp["position"], jp["speed"]):
            if max(jpos["ratio"], jspd["ratio"]) <= ms.jump_ratio_max:
                continue
            k = e["index"]
            names = {0: "C_red_C", 1: "C_red_E"}
            notes.append(
                f"switch {names[e['from']]} -> {names[e['to']]} at {e['time_s']:.3f} s: speed "
                f"set point {tr[1][k - 1]:+.1f} -> {tr[1][k]:+.1f} -> "
                f"{tr[1][min(k + 1, t.size - 1)]:+.1f} motor rad/s over two "
                f"{1e3 * (t[1] - t[0]):.1f} ms log samples (increment {jspd['step']:.1f} "
                f"against {jspd['typical']:.1f} nearby), position continuous (ratio "
                f"{jpos['ratio']:.2f}).  The position set point integrates the speed, so it "
                "cannot jump; the speed (eq. 17's output) does: the incoming regulator is "
                "conditioned to the outgoing one's output at the switch sample only "
                "(zmp_controller, 'bumpless transfer'), after which its own, different "
                "dynamics take over")
        if lim is not None:
            notes.append(f"largest |speed set point| in the run {lim:.1f} motor rad/s "
                         "(limit 250)")
    if not stable:
        notes.append("an event did not settle within its window")
    if any(x.name == "centre_only" for x in sset.cases):
        cc = metrics["centre_only"]["loops"]["closed"]
        notes.append("comparison, eq. 16 everywhere: settling "
                     f"{', '.join(_secs(e['settling_time_s']) for e in cc['events'])}, margin "
                     f"{cc['margin']:.4f}")
    return [_claim("E6.switching", "switching between the centre and end regulators keeps the "
                   "loop stable (every event settles, ZMP inside the support) with no jump in "
                   "the trunk set point", "switching is reliable (Fig. 27)", model, ok,
                   "; ".join(notes))]


#: Claim functions by ScenarioSet.experiment.
CLAIMS = {"E1": _claims_e1, "E2": _claims_e2, "E3": _claims_e3, "E4": _claims_e4,
          "E5": _claims_e5, "E6": _claims_e6}


# ------------------------------------------------------------------------------------------
# Entry points.
# ------------------------------------------------------------------------------------------

def run_experiment(name, out_dir=None, progress=None, jobs: int = 1) -> ExperimentResult:
    """Run one experiment: a shipped name, a path to a YAML file, or a :class:`ScenarioSet`.

    Returns an :class:`ExperimentResult` (logs, metrics, claims).  With ``out_dir``, runs are
    cached there (module docstring).
    """
    t0 = time.perf_counter()
    sset = name if isinstance(name, ScenarioSet) else load_scenario(name)
    runs = run_cases(sset, out_dir, progress, jobs)
    metrics = {}
    for case in sset.cases:
        metrics[case.name] = case_metrics(
            case, {loop: runs[(case.name, loop)] for loop in case.loops})
    claims = []
    fn = CLAIMS.get(sset.experiment)
    if fn is not None:
        claims = fn(sset, metrics, runs)
    return ExperimentResult(scenario_set=sset, runs=runs, metrics=metrics, claims=claims,
                            wall_s=time.perf_counter() - t0)


def _json_safe(x):
    if isinstance(x, dict):
        return {str(k): _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else (None if math.isnan(x) else
                                           ("inf" if x > 0 else "-inf"))
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def run_all(out_dir=None, progress=None, jobs: int = 1, names=EXPERIMENTS,
            figures: bool = False) -> dict:
    """Run the experiments (default all six) and return the ``metrics.json`` dictionary:
    ``{"experiments": {name: summary}, "claims": [...], "versions", "model_fingerprint",
    "wall_s"}``.  With ``figures`` and ``out_dir``, also write the figures into ``out_dir``."""
    t0 = time.perf_counter()
    out = {"experiments": {}, "claims": []}
    for name in names:
        result = run_experiment(name, out_dir, progress, jobs)
        summary = result.summary()
        if figures and out_dir is not None:
            from biped_zmp.report.experiment_figures import plot_experiment

            summary["figures"] = [str(p) for p in plot_experiment(result, out_dir)]
        out["experiments"][result.name] = summary
        out["claims"].extend(dict(c, experiment=result.name) for c in result.claims)
    out["versions"] = _versions()
    out["model_fingerprint"] = model_fingerprint()
    out["wall_s"] = time.perf_counter() - t0
    return _json_safe(out)


def write_metrics_json(data: dict, path) -> Path:
    """Write ``data`` (from :func:`run_all`) as indented JSON; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(_json_safe(data), indent=2))
    return path


def run_and_report(name, out_dir, progress=print, jobs: int = 1) -> dict:
    """One experiment end to end (what ``diagrams/e*_*.py`` call): run (cached under
    ``out_dir``), write its figures and ``<name>_metrics.json`` into ``out_dir``, print the
    claims; return the summary."""
    out_dir = Path(out_dir)
    result = run_experiment(name, out_dir, progress, jobs)
    from biped_zmp.report.experiment_figures import plot_experiment

    summary = result.summary()
    summary["figures"] = [str(p) for p in plot_experiment(result, out_dir)]
    write_metrics_json(summary, out_dir / f"{result.name}_metrics.json")
    if progress is not None:
        for c in result.claims:
            progress(f"[{c['verdict'].upper()}] {c['id']}: {c['model']}")
            if c["note"]:
                progress(f"    note: {c['note']}")
        progress(f"wrote {len(summary['figures'])} figure files (PNG and SVG) and "
                 f"{out_dir / (result.name + '_metrics.json')}")
    return _json_safe(summary)
