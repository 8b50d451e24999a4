"""``biped-zmp robustness`` and reproduce's robustness step: certify the regulators, check the
switching certificates by forced-switching simulation, write ``robustness.json`` and the
figures (Caballero et al. 2004, secs. 7.2 and 10)."""

from __future__ import annotations

import dataclasses
import json
import os
import pickle
from pathlib import Path

import control as ct
import numpy as np

from biped_zmp.controllers.discrete_regulator import discretize_regulator
from biped_zmp.design import certificates as ce
from biped_zmp.design import chain
from biped_zmp.design.certificates_switching import TRANSFERS
from biped_zmp.design.certificates_synthesis import interpolation_bound, largest_passing_scaling
from biped_zmp.experiments.switching_check import n_region_switch_times, switching_checks
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.experiments import read_controller
from biped_zmp.report.robustness_figures import robustness_figures
from biped_zmp.report.robustness_report import robustness_table
from biped_zmp.util.fingerprint import source_fingerprint
from biped_zmp.util.jsonio import to_jsonable, write_json
from biped_zmp.util.validation import fail

__all__ = [
    "ROBUSTNESS_FILE",
    "CERTIFICATES_FILE",
    "schedules_for",
    "cover_from",
    "shortest_switch_interval_s",
    "robustness_run",
    "format_table",
    "e6_switch_times",
    "robustness_certificates",
    "robustness_step",
]

ROBUSTNESS_FILE = "robustness.json"
#: The certificates that need nothing else of the run (:func:`robustness_certificates`).
CERTIFICATES_FILE = "certificates.pkl"


def schedules_for(controller: str) -> list:
    """``all``, ``eq15``, ``eq16``, ``ours``, a ``schedule.yaml`` or a controller file
    (``biped-zmp synthesize``'s JSON, or YAML with num/den or A/B/C/D: certified at the
    centre with its SMART-scaled end regulator)."""
    if controller in ("all", "eq15", "eq16", "ours"):
        return ce.default_schedules(controller)
    path = Path(controller)
    if not path.is_file():
        fail(
            "--controller",
            "eq15, eq16, ours, all, a schedule.yaml or a controller file",
            controller,
        )
    if path.suffix in (".yaml", ".yml") and "regions" in path.read_text():
        return [ce.schedule_from_file(path)]
    c = read_controller(path)
    ratio = chain.smart_gain_ratio(pm.MOTOR_CENTRE_RAD[1] + ce.END_OFFSET_MOTOR_RAD)
    return [ce._two_region(f"{path.stem}+end", path.stem, c, f"{path.stem}_end", c * (1 / ratio))]


def cover_from(place):
    """The package's cover W_G (relative to eq. 9) from an ``identify`` output directory or its
    ``metrics.json``; None if ``place`` is None."""
    if place is None:
        return None
    p = Path(place)
    p = p / "metrics.json" if p.is_dir() else p
    if not p.is_file():
        fail("--cover", "an identify output directory or its metrics.json", str(place))
    try:
        entry = json.loads(p.read_text())["cover_relative_to_eq9"]
        return ct.tf(entry["num"], entry["den"])
    except (KeyError, TypeError, ValueError):
        fail(f"--cover {p}", "a metrics.json with cover_relative_to_eq9 {num, den}", "missing")


def shortest_switch_interval_s(switching_events) -> float | None:
    """Shortest time between consecutive switches [s] of a run's switching events
    (:class:`~biped_zmp.experiments.results.SwitchEvent` or their dicts)."""
    times = sorted(
        float(e["time_s"] if isinstance(e, dict) else e.time_s) for e in (switching_events or [])
    )
    if len(times) < 2:
        return None
    return min(b - a for a, b in zip(times[:-1], times[1:]))


def _checks(res) -> dict:
    s = res.schedule
    regs = [
        discretize_regulator(c, s.sample_period_s, s.discretization, "position")
        for c in s.controllers
    ]
    gains = [
        chain.smart_gain_ratio(pm.MOTOR_CENTRE_RAD[1] + d) for d in s.design_distances_motor_rad
    ]
    if len(regs) < 2:
        return {}
    if s.transfer not in TRANSFERS:
        return {}
    return switching_checks(regs, gains, res.switching.dwell_time_samples, transfer=s.transfer)


def _synthesis() -> dict:
    return {
        "w_g": largest_passing_scaling("w_g", lo=0.05, steps=0).to_dict(),
        "w_p": largest_passing_scaling("w_p", lo=0.02, steps=5).to_dict(),
    }


def _write_section(out: Path, results, checks, syn, switch_times) -> dict:
    """The section from the certificates, the forced-switching checks and the synthesis;
    its figures drawn and ``robustness.json`` written."""
    section = ce.metrics_section(
        results, synthesis=syn, interpolation=interpolation_bound(), switch_times=switch_times
    )
    for name, c in checks.items():
        section["schedules"][name]["forced_switching"] = c
    section["figures"] = [
        str(p) for p in robustness_figures(results, out / "figures", switch_times)
    ]
    section = to_jsonable(section)
    write_json(out / ROBUSTNESS_FILE, section)
    return section


def robustness_run(
    out_dir,
    controller: str = "all",
    *,
    cover=None,
    synthesis: bool = False,
    switch_times: dict | None = None,
    say=print,
) -> dict:
    """Certify, simulate the switching checks, write ``robustness.json`` and the figures.

    Returns the ``robustness`` section (as in ``metrics.json``) with ``"table"`` (the
    printed table's rows) and ``"figures"``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    schedules = schedules_for(controller)
    results = ce.certify_schedules(schedules, cover=cover, progress=say)
    checks = {res.schedule.name: _checks(res) for res in results}
    say("forced-switching simulations against the dwell-time bounds")
    syn = None
    if synthesis:
        syn = _synthesis()
        say("design-chain bisection for a controller that passes robust stability")
    return _write_section(out, results, checks, syn, switch_times)


def format_table(section: dict) -> str:
    """The certificate table as fixed-width text."""
    t = robustness_table({"robustness": section})
    if t is None:
        return ""
    rows = [t.columns] + t.rows
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(t.columns))]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(r, widths)) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join([t.title, *lines, "", t.note])


def e6_switch_times(results) -> dict:
    """Shortest time between switches in each closed-loop E6 case that switched more than
    once, ``{"E6 <case>": seconds}``, from the experiments' typed results."""
    out = {}
    for r in results or []:
        if r.name != "E6":
            continue
        for case, m in r.metrics.items():
            closed = m.loops.get("closed") if hasattr(m, "loops") else None
            t = shortest_switch_interval_s(closed.switching if closed is not None else ())
            if t is not None:
                out[f"E6 {case}"] = t
    return out


def _read_pickle(path: Path, key):
    """The payload pickled at ``path`` by :func:`_write_pickle` under ``key``, or None."""
    try:
        with open(path, "rb") as f:
            stored = pickle.load(f)
    except (OSError, EOFError, pickle.UnpicklingError, AttributeError, ImportError):
        return None
    if not isinstance(stored, dict) or stored.get("key") != key:
        return None
    return stored.get("payload")


def _write_pickle(path: Path, key, payload) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".tmp{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            pickle.dump({"key": key, "payload": payload}, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)  # whole or absent: an interrupted write leaves no half file
    finally:
        tmp.unlink(missing_ok=True)


def _portable(results) -> list:
    """The certificates with each schedule's regulators as their (A, B, C, D): python-control's
    StateSpace does not pickle (it holds a local lambda), and these cross a process boundary."""
    out = []
    for r in results:
        mats = tuple(tuple(np.asarray(m) for m in _abcd(c)) for c in r.schedule.controllers)
        out.append(
            dataclasses.replace(r, schedule=dataclasses.replace(r.schedule, controllers=mats))
        )
    return out


def _abcd(c):
    s = ct.ss(c)
    return s.A, s.B, s.C, s.D


def _restored(results) -> list:
    """:func:`_portable`'s inverse: the regulators as StateSpace again (the same matrices)."""
    return [
        dataclasses.replace(
            r,
            schedule=dataclasses.replace(
                r.schedule, controllers=tuple(ct.ss(*m) for m in r.schedule.controllers)
            ),
        )
        for r in results
    ]


def robustness_certificates(out_dir, *, say=None) -> dict:
    """What reproduce's robustness step computes from the design inputs alone: every
    built-in schedule certified against eq. 10 (no cover), the forced-switching checks, the
    design-chain bisection and the N-region run's switch times.  Needs nothing else of the
    run, so it can start at once beside the rest; written to ``out_dir/certificates.pkl``
    (keyed by the source fingerprint of the modules this step imports) when done, and
    reused from there by a rerun."""
    say = say or (lambda message: None)
    key = source_fingerprint([__name__])
    path = Path(out_dir) / CERTIFICATES_FILE
    cached = _read_pickle(path, key)
    if cached is not None:
        say(f"robustness: reusing the certificates in {path}")
        return cached
    results = ce.certify_schedules(schedules_for("all"), cover=None, progress=say)
    payload = {
        "results": _portable(results),
        "checks": {res.schedule.name: _checks(res) for res in results},
        "synthesis": _synthesis(),
        "n_region_switch_times": n_region_switch_times(),
    }
    _write_pickle(path, key, payload)
    return payload


def robustness_step(out_dir, cover_entry, e6_times: dict, *, say=print, certificates=None) -> dict:
    """reproduce's robustness step: every built-in schedule, the package's cover from the
    identification (``cover_entry``: its ``{"num", "den"}``, or None), E6's switch times
    (:func:`e6_switch_times`), the N-region run's, and the synthesis.

    ``certificates``: :func:`robustness_certificates` if already computed (else computed
    here, or read from ``out_dir``).  The cover's tests are run here, on those certificates:
    the numbers are those of certifying with the cover from the start.  Cached: a
    ``robustness.json`` in ``out_dir`` written for the same cover, E6 switch times and
    source (the fingerprint of the modules this step imports) is reused, so an interrupted
    reproduce does not redo it.
    """
    entry = cover_entry
    cover = ct.tf(entry["num"], entry["den"]) if entry else None
    times = dict(e6_times)
    key = to_jsonable(
        {
            "source": source_fingerprint([__name__]),
            "cover": None if entry is None else [list(entry["num"]), list(entry["den"])],
            "e6": times,
        }
    )
    out = Path(out_dir)
    path = out / ROBUSTNESS_FILE
    if path.is_file():
        try:
            cached = json.loads(path.read_text())
        except ValueError:
            cached = {}
        if cached.get("cache_key") == key:
            say(f"robustness: reusing {path}")
            return cached
    out.mkdir(parents=True, exist_ok=True)
    payload = certificates or robustness_certificates(out, say=say)
    results = _restored(payload["results"])
    if cover is not None:
        results = ce.with_cover(results, cover)
        say("robustness: the certificates against the package's cover")
    times.update(payload["n_region_switch_times"])
    section = _write_section(out, results, payload["checks"], payload["synthesis"], times)
    section["cache_key"] = key
    write_json(path, section)
    return section
