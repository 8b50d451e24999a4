"""Monte Carlo campaigns over the true prototype (issue 7, item 5).

A campaign samples ``n_samples`` *true* prototypes around the nominal one over documented
ranges (:class:`ParameterRanges`), runs each on the chosen scenarios with the paper's
controller (which never sees the sample: it keeps the printed estimate and the nominal
prototype's travel limits), and collects per-run metrics.  It runs on any
``concurrent.futures.Executor``:

* a local ``ProcessPoolExecutor`` (the default);
* a Dask cluster: ``dask.distributed.Client(...).get_executor()`` (tested with a
  ``LocalCluster``);
* :class:`InlineExecutor` (this process, in order; for debugging).

Results file
------------
JSON lines.  The first line is the campaign header (``{"type": "campaign", "spec": ...}``);
every finished run is one ``{"type": "run", ...}`` line, appended by the submitting process as
soon as its task returns (``flush`` + ``os.fsync``).  Restarting :func:`run_campaign` on the same
file with the same spec resumes: runs already present (key ``(scenario, sample_id)``) are
neither repeated nor lost; a line cut short by a kill is dropped and the file truncated to the
last complete line.  A different spec on an existing file is refused (``ValueError``).

Reproducibility: sample ``i`` is drawn from ``numpy.random.default_rng(SeedSequence(seed,
spawn_key=(i,)))`` whatever ``n_samples`` and the order of execution.  Batched tasks are fixed
chunks of sample ids (``chunk_size``; the copies of a batch finish together and are appended
together), so a resumed campaign runs every chunk with the same copies as an uninterrupted
one and gets the same numbers bit for bit; Drake-path runs are independent and are one task
each.  Measured: 400 batched runs (E1 and E3, 9 s each, 200 samples) in 78 s wall on two
worker processes; a Drake-path run (with sensor noise) takes about 4 s CPU per 9 s run.

Simulation path (``CampaignSpec.path``)
---------------------------------------
* ``"batch"``: :class:`biped_zmp.simulation.batch.BatchCascade`, one numpy batch per chunk (about 40
  times cheaper per run than the Drake diagram here).  It cannot stop one copy, so falls are
  found on its logged true ZMP (:data:`BATCH_LOG_PERIOD_S` = one sample, 0.9 ms): the first
  sample with ``|true zmp| >= zmp_limit`` is the tipping instant, the first non-finite value a
  numerical failure, and metrics use the samples before it.  Sensor noise is not supported on
  this path.
* ``"drake"``: one :func:`biped_zmp.simulation.cascade.build_cascade_diagram` run per sample (sensor noise
  through the estimator's seeded ``RandomSource``; with the issue-7 cascade integration the
  run stops at tipping through the witness function and reports its
  :class:`~biped_zmp.simulation.monitors.RunOutcome`).
* ``"auto"`` (default): ``"batch"`` for chunks whose samples have no sensor noise, else
  ``"drake"``.

Metrics of a run (:func:`run_metrics`)
--------------------------------------
``fell``
    the run tipped (toe or heel edge, or lift-off).
``stable``
    completed, finite, and over the last ``stability_window_s`` (1 s) the measured ZMP error
    stays below ``stability_bound`` (0.3), is not growing (peak at most 1.5 x the previous
    window's + 0.01) and the trunk set point is not pinned at a travel limit for more than half
    the window.
``settling_time_s``
    :func:`biped_zmp.experiments.metrics.settling_time` of the measured ZMP into ``settling_band`` (0.02)
    around the reference after the scenario's first disturbance event, up to the next event
    (``None``: not settled).  For a sinusoidal disturbance (E3, E5) the signal is the running
    mean over one disturbance period (the paper's claim is about the mean), from one period
    after the event on.
``margin``
    :func:`biped_zmp.experiments.metrics.stability_margin` (the paper's "ZMP stability margin", the largest
    deviation of the measured ZMP from its reference) over the scenario's analysis window
    (``MetricSpec.analysis_*``; default: first event to the end); ``true_margin`` the same on
    the true ZMP.

Summary (:func:`summarize`): per scenario the fraction stable, falls, numerical failures,
and the distributions (quantiles, histogram figure) of settling time and margin, beside the
small-gain prediction of :mod:`biped_zmp.design.robustness`: the eq. 10 test ``||W_G T||_inf < 1`` for
eq. 16 on eq. 9, and a per-sample index ``max_w |(G_i/G_P - 1) T|`` with ``G_i`` the sample's
trunk-to-ZMP model (:func:`trunk_zmp_model`).
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses
import hashlib
import json
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = [
    "SCENARIO_ALIASES",
    "BATCH_LOG_PERIOD_S",
    "ParameterRanges",
    "CampaignSpec",
    "Sample",
    "InlineExecutor",
    "sample_prototypes",
    "resolve_scenario",
    "expand_scenarios",
    "main",
    "campaign_config",
    "run_metrics",
    "run_chunk",
    "read_results",
    "run_campaign",
    "summarize",
    "trunk_zmp_model",
    "small_gain_prediction",
]

#: Short names of the paper's experiments -> ``"<scenario file>:<case>"``.
SCENARIO_ALIASES = {
    "E1": "e1_load_steps:m1_front",
    "E2": "e2_platform_step:tilt_step",
    "E3": "e3_platform_sinusoid:level_mean",
    "E4": "e4_combined:rotation_and_masses",
    "E5": "e5_ankle_sinusoid:ff",
    "E6": "e6_switching:scheduled",
}

#: Log period of the batched path [s]: one inner-loop sample, so that the post-hoc tipping
#: instant has the Drake witness' resolution on the default fixed-step path.
BATCH_LOG_PERIOD_S = 0.9e-3

_PATHS = ("auto", "batch", "drake")
_FORMAT_VERSION = 1


def _fail(name: str, allowed: str, value) -> None:
    raise ValueError(f"{name} = {value!r} is outside the allowed range: {allowed}")


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


def _number(name, value, lo, hi, *, lo_open=False, hi_open=False, unit=""):
    ok = _is_number(value) and math.isfinite(value)
    if ok:
        ok = (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        _fail(name, f"a finite number in {'(' if lo_open else '['}{lo}, {hi}"
              f"{')' if hi_open else ']'}{(' ' + unit) if unit else ''}", value)


# ------------------------------------------------------------------------------------------
# What is sampled.
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class ParameterRanges:
    """Sampling ranges of the true prototype (all uniform, independent per quantity).

    Relative ranges multiply the nominal value by ``U(1 - r, 1 + r)``.

    ==========================  ========  ======================================================
    field                       default   what
    ==========================  ========  ======================================================
    ``mass_rel``                0.10      leg, trunk and foot masses [fraction]
    ``inertia_rel``             0.20      leg, trunk, foot inertias about their centres of
                                          mass and both motors' rotor inertia [fraction]
    ``friction_rel``            0.30      both motors' viscous friction [fraction]
    ``mode_frequency_rel``      0.15      trunk (4.2 Hz) and ankle (12 Hz) structural mode
                                          frequencies [fraction]; the compliance stiffness is
                                          set so that the sampled links have that frequency
    ``mode_damping_rel``        0.50      their damping ratios (trunk 0.08) [fraction]
    ``backlash_max_rad``        2e-3      total free play of each joint compliance, U(0, max)
                                          [rad] (nominal 0)
    ``force_noise_max_N``       0.5       white noise std on each load cell, U(0, max) [N]
                                          (nominal 0; > 0 needs the Drake path)
    ``smart_length_tol_m``      2e-4      each of the 4 lengths of both SMART linkages +-
                                          U(-tol, tol) [m] (0.2 mm: 1.7 % of the ankle crank);
                                          resampled until the linkage passes the SMART
                                          validation (crank-rocker, Grashof), at most 20 times
    ==========================  ========  ======================================================
    """

    mass_rel: float = 0.10
    inertia_rel: float = 0.20
    friction_rel: float = 0.30
    mode_frequency_rel: float = 0.15
    mode_damping_rel: float = 0.50
    backlash_max_rad: float = 2e-3
    force_noise_max_N: float = 0.5
    smart_length_tol_m: float = 2e-4

    def __post_init__(self):
        n = "ParameterRanges."
        for name in ("mass_rel", "inertia_rel", "friction_rel", "mode_frequency_rel",
                     "mode_damping_rel"):
            _number(n + name, getattr(self, name), 0.0, 1.0, hi_open=True, unit="(fraction)")
        _number(n + "backlash_max_rad", self.backlash_max_rad, 0.0, 0.05, unit="rad")
        _number(n + "force_noise_max_N", self.force_noise_max_N, 0.0, 50.0, unit="N")
        _number(n + "smart_length_tol_m", self.smart_length_tol_m, 0.0, 5e-3, unit="m")

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class CampaignSpec:
    """A Monte Carlo campaign.

    Parameters
    ----------
    scenarios : tuple of str
        Scenario names: an alias of :data:`SCENARIO_ALIASES` (``"E1"``...), ``"<file>:<case>"``
        of a shipped scenario file (:func:`biped_zmp.experiments.scenarios.list_scenarios`) or a file of
        one case.  Non-empty, unique.
    n_samples : int
        Number of sampled prototypes, in [1, 100000].  Sample ids are ``0 .. n_samples-1``.
    seed : int
        Campaign seed, in [0, 2^63).
    ranges : ParameterRanges
    chunk_size : int
        Samples per task (one batch on the batched path), in [1, 1000].  Default 25.
    path : str
        ``"auto"`` (default), ``"batch"`` or ``"drake"`` (module docstring).
    duration_s : float or None
        Simulated time [s] (None: the scenario's), in (0, 600].
    settling_band : float
        Settling band on the ZMP error [normalised], in (0, 1).  Default 0.02.
    stability_window_s : float
        Window at the end of the run for the stability check [s], > 0.  Default 1.0.
    stability_bound : float
        Largest ZMP error in that window for a stable run [normalised], in (0, 1].  Default 0.3.
    zmp_limit : float
        |true ZMP| at which the foot tips [normalised], in (0, 1].  Default 1.0 (the edges).
    """

    scenarios: tuple = ("E1", "E3")
    n_samples: int = 200
    seed: int = 0
    ranges: ParameterRanges = field(default_factory=ParameterRanges)
    chunk_size: int = 25
    path: str = "auto"
    duration_s: float | None = None
    settling_band: float = 0.02
    stability_window_s: float = 1.0
    stability_bound: float = 0.3
    zmp_limit: float = 1.0

    def __post_init__(self):
        n = "CampaignSpec."
        scen = self.scenarios
        if isinstance(scen, str) or not isinstance(scen, (tuple, list)) or not scen:
            _fail(n + "scenarios", "a non-empty tuple of scenario names", scen)
        if not all(isinstance(s, str) and s for s in scen):
            _fail(n + "scenarios", "non-empty strings", scen)
        if len(set(scen)) != len(scen):
            _fail(n + "scenarios", "unique names", scen)
        object.__setattr__(self, "scenarios", tuple(scen))
        if not (_is_int(self.n_samples) and 1 <= self.n_samples <= 100000):
            _fail(n + "n_samples", "an integer in [1, 100000]", self.n_samples)
        if not (_is_int(self.seed) and 0 <= self.seed < 2 ** 63):
            _fail(n + "seed", "an integer in [0, 2^63)", self.seed)
        if not isinstance(self.ranges, ParameterRanges):
            _fail(n + "ranges", "a ParameterRanges", type(self.ranges).__name__)
        if not (_is_int(self.chunk_size) and 1 <= self.chunk_size <= 1000):
            _fail(n + "chunk_size", "an integer in [1, 1000]", self.chunk_size)
        if self.path not in _PATHS:
            _fail(n + "path", f"one of {_PATHS}", self.path)
        if self.duration_s is not None:
            _number(n + "duration_s", self.duration_s, 0.0, 600.0, lo_open=True, unit="s")
        _number(n + "settling_band", self.settling_band, 0.0, 1.0, lo_open=True, hi_open=True)
        _number(n + "stability_window_s", self.stability_window_s, 0.0, 600.0, lo_open=True,
                unit="s")
        _number(n + "stability_bound", self.stability_bound, 0.0, 1.0, lo_open=True)
        _number(n + "zmp_limit", self.zmp_limit, 0.0, 1.0, lo_open=True)
        if self.path == "batch" and self.ranges.force_noise_max_N > 0:
            from biped_zmp.simulation.batch import BatchCascade

            if not getattr(BatchCascade, "supports_force_noise", False):
                _fail(n + "path", "'drake' or 'auto' when ranges.force_noise_max_N > 0 (the "
                      "batched path has no sensor noise)", self.path)

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["scenarios"] = list(self.scenarios)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> "CampaignSpec":
        d = dict(d)
        d["scenarios"] = tuple(d["scenarios"])
        d["ranges"] = ParameterRanges(**d["ranges"])
        return cls(**d)

    @property
    def fingerprint(self) -> str:
        """Hash of the spec (what a results file belongs to)."""
        text = json.dumps(self.to_dict(), sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass
class Sample:
    """One sampled true prototype."""

    sample_id: int
    prototype: object  # PrototypeParams
    force_noise_std_N: float
    noise_seed: int
    factors: dict  # the sampled numbers (JSON-able), recorded with every run


def _sample_rng(seed: int, sample_id: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=(sample_id,)))


def _mode(k, c, J, G):
    """(frequency [rad/s], damping ratio) of a link of inertia J [kg m^2] on a compliance
    (k [N m/rad], c [N m s/rad]) with gravity stiffness G = m g l_c [N m/rad]."""
    keff = k - G
    return math.sqrt(keff / J), c / (2.0 * math.sqrt(keff * J))


def _compliance_for(w, zeta, J, G):
    keff = w * w * J
    return keff + G, 2.0 * zeta * math.sqrt(keff * J)


def _draw_one(spec: CampaignSpec, sample_id: int) -> Sample:
    from biped_zmp.model.params import PrototypeParams
    from biped_zmp.model.smart import SmartLinkage, SmartLinkageParams

    r = spec.ranges
    rng = _sample_rng(spec.seed, sample_id)
    nom = PrototypeParams()
    g = nom.gravity_m_per_s2

    def rel(width):
        return float(rng.uniform(1.0 - width, 1.0 + width))

    # Fixed draw order (the file format depends on it).
    f_mass = {k: rel(r.mass_rel) for k in ("leg", "trunk", "foot")}
    f_inertia = {k: rel(r.inertia_rel) for k in ("leg", "trunk", "foot", "ankle_rotor",
                                                  "trunk_rotor")}
    f_friction = {k: rel(r.friction_rel) for k in ("ankle", "trunk")}
    f_freq = {k: rel(r.mode_frequency_rel) for k in ("ankle", "trunk")}
    f_damp = {k: rel(r.mode_damping_rel) for k in ("ankle", "trunk")}
    backlash = {k: float(rng.uniform(0.0, r.backlash_max_rad)) for k in ("ankle", "trunk")}
    noise = float(rng.uniform(0.0, r.force_noise_max_N))
    noise_seed = int(rng.integers(0, 2 ** 31))

    leg = dataclasses.replace(nom.leg, mass_kg=nom.leg.mass_kg * f_mass["leg"],
                              inertia_about_com_kg_m2=nom.leg.inertia_about_com_kg_m2
                              * f_inertia["leg"])
    trunk = dataclasses.replace(nom.trunk, mass_kg=nom.trunk.mass_kg * f_mass["trunk"],
                                inertia_about_com_kg_m2=nom.trunk.inertia_about_com_kg_m2
                                * f_inertia["trunk"])
    foot = dataclasses.replace(nom.foot, mass_kg=nom.foot.mass_kg * f_mass["foot"],
                               inertia_about_com_kg_m2=nom.foot.inertia_about_com_kg_m2
                               * f_inertia["foot"])
    motors = {}
    for k in ("ankle", "trunk"):
        m = getattr(nom, f"{k}_motor")
        motors[k] = dataclasses.replace(
            m, rotor_inertia_kg_m2=m.rotor_inertia_kg_m2 * f_inertia[f"{k}_rotor"],
            viscous_friction_N_m_s_per_rad=m.viscous_friction_N_m_s_per_rad * f_friction[k])

    # Structural modes: nominal (w, zeta) of each link on its compliance, scaled, then the
    # compliance that gives them to the *sampled* link.
    def inertias(lg, tr):
        J1 = lg.inertia_about_com_kg_m2 + lg.mass_kg * lg.com_distance_m ** 2 \
            + tr.mass_kg * lg.length_m ** 2
        G1 = (lg.mass_kg * lg.com_distance_m + tr.mass_kg * lg.length_m) * g
        J2 = tr.inertia_about_com_kg_m2 + tr.mass_kg * tr.com_distance_m ** 2
        G2 = tr.mass_kg * tr.com_distance_m * g
        return (J1, G1), (J2, G2)

    nom_JG = inertias(nom.leg, nom.trunk)
    new_JG = inertias(leg, trunk)
    comps, modes = {}, {}
    for i, k in enumerate(("ankle", "trunk")):
        c0 = getattr(nom, f"{k}_compliance")
        w0, z0 = _mode(c0.stiffness_N_m_per_rad, c0.damping_N_m_s_per_rad, *nom_JG[i])
        w, z = w0 * f_freq[k], z0 * f_damp[k]
        kk, cc = _compliance_for(w, z, *new_JG[i])
        comps[k] = dataclasses.replace(c0, stiffness_N_m_per_rad=kk, damping_N_m_s_per_rad=cc,
                                       backlash_rad=backlash[k])
        modes[k] = (w / (2 * math.pi), z)

    # SMART geometry tolerances.
    smarts, deltas, resamples = {}, {}, {}
    for k in ("ankle", "trunk"):
        base = getattr(nom, f"{k}_smart")
        lengths = base.lengths
        for attempt in range(21):
            d = rng.uniform(-r.smart_length_tol_m, r.smart_length_tol_m, 4) \
                if r.smart_length_tol_m > 0 else np.zeros(4)
            try:
                params = SmartLinkageParams(*(float(a + b) for a, b in zip(lengths, d)),
                                            gear_ratio=base.gear_ratio,
                                            motor_angle_centre_rad=base.motor_angle_centre_rad,
                                            assembly_branch=base.assembly_branch,
                                            crank_half=base.crank_half)
                SmartLinkage(params)
                break
            except ValueError:
                continue
        else:  # pragma: no cover - 21 failures in a row: keep the nominal geometry
            params, d, attempt = base, np.zeros(4), -1
        smarts[k], deltas[k], resamples[k] = params, d, attempt

    proto = nom.replace(leg=leg, trunk=trunk, foot=foot, ankle_motor=motors["ankle"],
                        trunk_motor=motors["trunk"], ankle_compliance=comps["ankle"],
                        trunk_compliance=comps["trunk"], ankle_smart=smarts["ankle"],
                        trunk_smart=smarts["trunk"])
    factors = {
        "leg_mass_kg": leg.mass_kg, "trunk_mass_kg": trunk.mass_kg, "foot_mass_kg": foot.mass_kg,
        "leg_inertia_kg_m2": leg.inertia_about_com_kg_m2,
        "trunk_inertia_kg_m2": trunk.inertia_about_com_kg_m2,
        "foot_inertia_kg_m2": foot.inertia_about_com_kg_m2,
        "ankle_rotor_inertia_kg_m2": motors["ankle"].rotor_inertia_kg_m2,
        "trunk_rotor_inertia_kg_m2": motors["trunk"].rotor_inertia_kg_m2,
        "ankle_friction_N_m_s_per_rad": motors["ankle"].viscous_friction_N_m_s_per_rad,
        "trunk_friction_N_m_s_per_rad": motors["trunk"].viscous_friction_N_m_s_per_rad,
        "ankle_mode_hz": modes["ankle"][0], "ankle_mode_damping": modes["ankle"][1],
        "trunk_mode_hz": modes["trunk"][0], "trunk_mode_damping": modes["trunk"][1],
        "ankle_backlash_rad": backlash["ankle"], "trunk_backlash_rad": backlash["trunk"],
        "force_noise_std_N": noise,
        "ankle_smart_dlengths_m": [float(v) for v in deltas["ankle"]],
        "trunk_smart_dlengths_m": [float(v) for v in deltas["trunk"]],
        "smart_resamples": [resamples["ankle"], resamples["trunk"]],
    }
    return Sample(sample_id, proto, noise, noise_seed, factors)


def sample_prototypes(spec: CampaignSpec, sample_ids=None) -> list:
    """The campaign's samples (all, or the given ids): a list of :class:`Sample`.

    Each sample's draws come from its own generator (``SeedSequence(seed, spawn_key=(id,))``),
    so sample ``i`` is the same whatever ``n_samples`` and whichever other ids are drawn.
    """
    if not isinstance(spec, CampaignSpec):
        _fail("spec", "a CampaignSpec", type(spec).__name__)
    ids = range(spec.n_samples) if sample_ids is None else list(sample_ids)
    for i in ids:
        if not (_is_int(i) and 0 <= i < spec.n_samples):
            _fail("sample_ids", f"integers in [0, n_samples = {spec.n_samples})", i)
    return [_draw_one(spec, int(i)) for i in ids]


# ------------------------------------------------------------------------------------------
# Scenarios, configurations and metrics.
# ------------------------------------------------------------------------------------------
def resolve_scenario(name: str):
    """``(label, Scenario)`` for a campaign scenario name (see :class:`CampaignSpec`)."""
    from biped_zmp.experiments.scenarios import load_scenario

    if not isinstance(name, str) or not name:
        _fail("scenario", "a non-empty name", name)
    target = SCENARIO_ALIASES.get(name, name)
    file_part, case = target.rsplit(":", 1) if ":" in target else (target, "")
    scen_set = load_scenario(file_part)
    if case:
        return name, scen_set.case(case)
    if len(scen_set.cases) != 1:
        _fail("scenario", f"'{file_part}:<case>' with a case of {[c.name for c in scen_set.cases]}",
              name)
    return name, scen_set.cases[0]


def expand_scenarios(names) -> tuple:
    """Campaign scenario names with every scenario *file* given without a case expanded to
    ``"<file>:<case>"`` for each of its cases (aliases and ``file:case`` stay as they are)."""
    from biped_zmp.experiments.scenarios import load_scenario

    if isinstance(names, str):
        names = [names]
    out = []
    for name in names:
        if not isinstance(name, str) or not name:
            _fail("scenario", "a non-empty name", name)
        if name in SCENARIO_ALIASES or ":" in name:
            out.append(name)
            continue
        cases = load_scenario(name).cases
        out.extend([name] if len(cases) == 1 else [f"{name}:{c.name}" for c in cases])
    return tuple(dict.fromkeys(out))


def _nominal_outer_loop(scenario):
    from biped_zmp.model.params import PrototypeParams
    from biped_zmp.experiments.scenarios import outer_loop_params

    # The controller's travel limits come from the nominal prototype (it never reads the
    # sample), the same for every copy of a batch.
    return outer_loop_params(PrototypeParams(), scenario.k_ff)


def campaign_config(spec: CampaignSpec, scenario, sample: Sample, *, batch: bool,
                    noise: bool = False):
    """The closed-loop :class:`~biped_zmp.simulation.cascade.CascadeConfig` of one run (``noise``: keep
    the sample's sensor noise on the batched path, for a batch that supports it)."""
    from biped_zmp.experiments.scenarios import scenario_to_config

    cfg = scenario_to_config(scenario, closed_loop=True, params=sample.prototype)
    changes = {"outer_loop": _nominal_outer_loop(scenario),
               "force_noise_std_N": float(sample.force_noise_std_N),
               "noise_seed": int(sample.noise_seed)}
    if batch:
        changes["log_period_s"] = BATCH_LOG_PERIOD_S
        if not noise:
            changes["force_noise_std_N"] = 0.0
    names = {f.name for f in dataclasses.fields(cfg)}
    if "tipping" in names and not batch:
        from biped_zmp.simulation.monitors import TippingParams

        changes["tipping"] = TippingParams(zmp_limit=spec.zmp_limit)
    return dataclasses.replace(cfg, **changes)


def _scenario_info(scenario, duration_s: float) -> dict:
    from biped_zmp.experiments.scenarios import scenario_events

    events = [e["time_s"] for e in scenario_events(scenario)]
    d = scenario.disturbances
    freq = None
    if d.platform_sinusoids:
        freq = d.platform_sinusoids[0].frequency_hz
    elif d.ankle_sinusoid is not None:
        freq = d.ankle_sinusoid.frequency_hz
    t_event = events[0] if events else 0.0
    later = [e for e in events if e > t_event + 1e-9]
    m = scenario.metrics
    return {"t_event": t_event, "t_next": later[0] if later else None,
            "period_s": None if freq is None else 1.0 / freq,
            "analysis_start": m.analysis_start_s if m.analysis_start_s is not None else t_event,
            "analysis_end": m.analysis_end_s, "duration_s": duration_s}


def _running_mean(t, y, period):
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    n = max(1, int(round(period / dt)))
    c = np.cumsum(np.concatenate([[0.0], y]))
    out = np.full(y.shape, np.nan)
    out[n - 1:] = (c[n:] - c[:-n]) / n
    return out


def run_metrics(spec: CampaignSpec, info: dict, t, zmp, true_zmp, trunk_pos, ref: float,
                trunk_limits, outcome) -> dict:
    """Metrics of one run (module docstring) on samples before ``outcome.time_s``."""
    from biped_zmp.experiments import metrics as M

    t = np.asarray(t, float)
    keep = t <= outcome.time_s + 1e-12 if not outcome.completed else np.ones(t.size, bool)
    t, zmp, true_zmp, trunk_pos = t[keep], zmp[keep], true_zmp[keep], trunk_pos[keep]
    out = {"fell": outcome.tipped, "numerical_failure": outcome.status == "numerical_failure",
           "stable": False, "settling_time_s": None, "margin": None, "true_margin": None,
           "final_abs_error": None, "trunk_at_limit_s": None}
    if t.size < 2:
        return out
    finite = bool(np.all(np.isfinite(zmp)) and np.all(np.isfinite(true_zmp))
                  and np.all(np.isfinite(trunk_pos)))
    if not finite:
        out["numerical_failure"] = True
        return out
    a0 = info["analysis_start"]
    a1 = info["analysis_end"]
    if (a1 is not None and a1 <= t[0]) or a0 > t[-1]:
        a0, a1 = None, None
    out["margin"] = M.stability_margin(t, zmp, ref, a0, a1)
    out["true_margin"] = M.stability_margin(t, true_zmp, ref, a0, a1)
    out["final_abs_error"] = float(abs(zmp[-1] - ref))
    t_ev, t_next = info["t_event"], info["t_next"]
    if info["period_s"] is not None:
        y = _running_mean(t, zmp, info["period_s"])
        start = t_ev + info["period_s"]
        m = np.isfinite(y)
        if np.any(m & (t >= start)):
            out["settling_time_s"] = _shift(M.settling_time(t[m], y[m], ref, spec.settling_band,
                                                            start, t_next), start - t_ev)
    elif t[-1] > t_ev:
        out["settling_time_s"] = M.settling_time(t, zmp, ref, spec.settling_band, t_ev, t_next)
    w = spec.stability_window_s
    lo, hi = trunk_limits
    last = t >= t[-1] - w
    prev = (t >= t[-1] - 2 * w) & ~last
    peak_last = float(np.max(np.abs(zmp[last] - ref)))
    peak_prev = float(np.max(np.abs(zmp[prev] - ref))) if prev.any() else peak_last
    pinned = M.time_at_limits(t[last], trunk_pos[last], lo, hi, tol=1.0)
    out["trunk_at_limit_s"] = pinned
    out["stable"] = bool(outcome.completed and peak_last < spec.stability_bound
                         and peak_last <= 1.5 * peak_prev + 0.01 and pinned <= 0.5 * w)
    return out


def _shift(value, offset):
    return None if value is None else float(value + offset)


# ------------------------------------------------------------------------------------------
# Running one task.
# ------------------------------------------------------------------------------------------
def _post_hoc_outcome(t, true_zmp, signals, zmp_limit: float):
    """Outcome of a batched copy from its logs (first |true zmp| >= limit, first non-finite)."""
    from biped_zmp.simulation.monitors import RunOutcome

    bad = np.zeros(t.size, bool)
    for s in signals:
        bad |= ~np.all(np.isfinite(s.reshape(-1, t.size)), axis=0)
    tip = np.abs(np.where(np.isfinite(true_zmp), true_zmp, 0.0)) >= zmp_limit
    i_bad = int(np.argmax(bad)) if bad.any() else None
    i_tip = int(np.argmax(tip)) if tip.any() else None
    if i_bad is not None and (i_tip is None or i_bad <= i_tip):
        return RunOutcome("numerical_failure", float(t[i_bad]),
                          f"numerical failure: non-finite value in the batched copy's logs at "
                          f"t = {t[i_bad]:.6f} s", "non_finite", "batch")
    if i_tip is not None:
        z = float(true_zmp[i_tip])
        cause = "toe_edge" if z > 0 else "heel_edge"
        return RunOutcome("tipped", float(t[i_tip]),
                          f"tipped: {cause}: the true ZMP reached the "
                          f"{'toe' if z > 0 else 'heel'} edge (zmp = {z:.4f}) at "
                          f"t = {t[i_tip]:.6f} s (batched path, logged samples)", cause, "batch")
    return RunOutcome("completed", float(t[-1]))


def _record(scenario_name, sample, path, outcome, metrics, wall_s, error=None):
    return {"type": "run", "scenario": scenario_name, "sample_id": int(sample.sample_id),
            "path": path, "factors": sample.factors, "outcome": outcome.to_dict(),
            "metrics": metrics, "error": error, "wall_s": round(float(wall_s), 3)}


def _jsonable(x):
    if isinstance(x, dict):
        return {k: _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, (np.floating, float)):
        v = float(x)
        return v if math.isfinite(v) else None
    if isinstance(x, (np.integer,)):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def _error_outcome(message):
    from biped_zmp.simulation.monitors import RunOutcome

    return RunOutcome("numerical_failure", 0.0, message, "error", "")


def run_chunk(spec: CampaignSpec, scenario_name: str, sample_ids) -> list:
    """Run one task: the given samples on one scenario.  Returns JSON-able run records.

    Picklable (a module-level function of picklable arguments): what the executors run.
    """
    import warnings

    _, scenario = resolve_scenario(scenario_name)
    duration = spec.duration_s if spec.duration_s is not None else scenario.duration_s
    info = _scenario_info(scenario, duration)
    samples = sample_prototypes(spec, sample_ids)
    # A BatchCascade that declares ``supports_force_noise`` (see the report of issue 7) runs
    # noisy samples too; the current one rejects them.
    noise_ok = _batch_supports_noise()
    use_batch = spec.path == "batch" or (spec.path == "auto" and (
        noise_ok or all(s.force_noise_std_N == 0 for s in samples)))
    records = []
    outer = _nominal_outer_loop(scenario)
    limits = (outer.trunk_min_motor_rad, outer.trunk_max_motor_rad)
    if use_batch:
        from biped_zmp.simulation.batch import BatchCascade

        t0 = time.perf_counter()
        configs, ok = [], []
        for s in samples:
            try:
                configs.append(campaign_config(spec, scenario, s, batch=True,
                                               noise=noise_ok))
                ok.append(s)
            except (ValueError, RuntimeError) as error:
                records.append(_record(scenario_name, s, "batch",
                                       _error_outcome(f"invalid sample: {error}"), {},
                                       0.0, str(error)))
        if configs:
            with np.errstate(all="ignore"), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                log = BatchCascade(configs).simulate(duration)
            wall = (time.perf_counter() - t0) / len(configs)
            native = getattr(log, "outcomes", None)  # per-copy outcomes, if the batch has them
            for i, (s, cfg) in enumerate(zip(ok, configs)):
                zmp = log["zmp"][i, 0]
                true = log["true_zmp"][i, 0]
                trunk = log["trunk_motor_reference"][i, 0]
                if native is not None:
                    from biped_zmp.simulation.monitors import RunOutcome

                    outcome = native[i] if isinstance(native[i], RunOutcome) else \
                        RunOutcome.from_dict(dict(native[i]))
                else:
                    outcome = _post_hoc_outcome(log.t, true, [log["state"][i], zmp, trunk,
                                                              log["motor_voltage_V"][i]],
                                                spec.zmp_limit)
                m = run_metrics(spec, info, log.t, zmp, true, trunk, cfg.zmp_reference, limits,
                                outcome)
                records.append(_record(scenario_name, s, "batch", outcome, m, wall))
    else:
        from biped_zmp.simulation.cascade import build_cascade_diagram

        for s in samples:
            t0 = time.perf_counter()
            try:
                cfg = campaign_config(spec, scenario, s, batch=False)
                log = build_cascade_diagram(cfg).simulate(duration)
            except (ValueError, RuntimeError) as error:
                records.append(_record(scenario_name, s, "drake",
                                       _error_outcome(f"run failed: {error}"), {},
                                       time.perf_counter() - t0, str(error)))
                continue
            zmp, true, trunk = log["zmp"][0], log["true_zmp"][0], log["trunk_motor_reference"][0]
            outcome = getattr(log, "outcome", None)
            if outcome is None:  # a cascade without the issue-7 monitors
                outcome = _post_hoc_outcome(log.t, true, [log["state"], zmp, trunk],
                                            spec.zmp_limit)
            m = run_metrics(spec, info, log.t, zmp, true, trunk, cfg.zmp_reference, limits,
                            outcome)
            records.append(_record(scenario_name, s, "drake", outcome, m,
                                   time.perf_counter() - t0))
    records.sort(key=lambda r: r["sample_id"])
    return [_jsonable(r) for r in records]


# ------------------------------------------------------------------------------------------
# Results file.
# ------------------------------------------------------------------------------------------
def read_results(results_path, *, repair: bool = False):
    """``(header, runs)`` of a results file; ``runs`` maps ``(scenario, sample_id)`` to the
    record (the first one if a key appears twice).  A last line without its newline (a run
    cut short) is ignored; with ``repair=True`` the file is truncated to its last complete
    line.  A missing file gives ``(None, {})``."""
    path = Path(results_path)
    if not path.exists():
        return None, {}
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data) and repair:
        with open(path, "r+b") as fh:
            fh.truncate(end)
            fh.flush()
            os.fsync(fh.fileno())
    header, runs = None, {}
    for n, line in enumerate(data[:end].splitlines()):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            raise ValueError(f"results file {str(path)!r}, line {n + 1}: not valid JSON "
                             "(allowed range: one JSON object per line)") from None
        if rec.get("type") == "campaign":
            if header is None:
                header = rec
        elif rec.get("type") == "run":
            runs.setdefault((rec["scenario"], int(rec["sample_id"])), rec)
    return header, runs


def _append(fh, records) -> None:
    for rec in records:
        fh.write(json.dumps(rec, sort_keys=True) + "\n")
    fh.flush()
    os.fsync(fh.fileno())


class InlineExecutor(cf.Executor):
    """Runs each task at ``submit`` in this process (an Executor for debugging, tests and
    ``--workers 1``)."""

    def submit(self, fn, /, *args, **kwargs):
        future = cf.Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except BaseException as error:  # noqa: BLE001 - delivered through the future
            future.set_exception(error)
        return future


def _batch_supports_noise() -> bool:
    from biped_zmp.simulation.batch import BatchCascade

    return bool(getattr(BatchCascade, "supports_force_noise", False))


def _tasks(spec: CampaignSpec, done: set) -> list:
    """``(scenario, sample ids)`` still to run.  Batched chunks are fixed id ranges (a resumed
    chunk reruns with the same copies); Drake-path runs are independent, one task each, so
    each is appended as soon as it finishes."""
    drake_ids = set()
    if spec.path == "drake":
        drake_ids = set(range(spec.n_samples))
    elif spec.path == "auto" and spec.ranges.force_noise_max_N > 0 \
            and not _batch_supports_noise():
        noisy = {s.sample_id for s in sample_prototypes(spec) if s.force_noise_std_N > 0}
        for lo in range(0, spec.n_samples, spec.chunk_size):
            ids = range(lo, min(lo + spec.chunk_size, spec.n_samples))
            if any(i in noisy for i in ids):  # run_chunk would take the Drake path
                drake_ids.update(ids)
    tasks = []
    for scen in spec.scenarios:
        for lo in range(0, spec.n_samples, spec.chunk_size):
            ids = list(range(lo, min(lo + spec.chunk_size, spec.n_samples)))
            if all(i in drake_ids for i in ids):
                tasks.extend((scen, [i]) for i in ids if (scen, i) not in done)
            elif any((scen, i) not in done for i in ids):
                tasks.append((scen, ids))
    return tasks


def run_campaign(spec: CampaignSpec, results_path, executor=None, *,
                 max_workers: int | None = None, progress=None) -> dict:
    """Run (or resume) a campaign, appending each finished run to ``results_path``.

    Parameters
    ----------
    spec : CampaignSpec
    results_path : path-like
        JSON-lines results file (created with its header; resumed if it exists).
    executor : concurrent.futures.Executor, optional
        Where tasks run.  None: a ``ProcessPoolExecutor(max_workers)`` made and shut down
        here.  A Dask cluster: ``distributed.Client(...).get_executor()``.
    max_workers : int, optional
        For the default pool (default: the machine's cores).
    progress : callable, optional
        Called as ``progress(n_done, n_total, records)`` after each task.

    Returns
    -------
    dict
        ``{"results_path", "n_total", "n_before", "n_run", "n_done"}``.
    """
    if not isinstance(spec, CampaignSpec):
        _fail("spec", "a CampaignSpec", type(spec).__name__)
    if max_workers is not None and not (_is_int(max_workers) and max_workers >= 1):
        _fail("max_workers", "an integer >= 1 or None", max_workers)
    if executor is not None and not isinstance(executor, cf.Executor) \
            and not hasattr(executor, "submit"):
        _fail("executor", "a concurrent.futures.Executor or None", executor)
    for name in spec.scenarios:  # fail early (here, not in a worker) on a bad name
        resolve_scenario(name)
    path = Path(results_path)
    path.parent.mkdir(parents=True, exist_ok=True)
    header, runs = read_results(path, repair=True)
    if header is not None and header.get("fingerprint") != spec.fingerprint:
        raise ValueError(f"results file {str(path)!r} belongs to another campaign (spec "
                         f"fingerprint {header.get('fingerprint')} != {spec.fingerprint}); "
                         "allowed range: the same spec, or a new file")
    if header is None and runs:
        raise ValueError(f"results file {str(path)!r} has runs but no campaign header; "
                         "allowed range: a file written by run_campaign")
    n_total = spec.n_samples * len(spec.scenarios)
    wanted = {(s, i) for s in spec.scenarios for i in range(spec.n_samples)}
    done = {k for k in runs if k in wanted}
    n_before = len(done)
    tasks = _tasks(spec, done)
    own = executor is None and tasks
    if own:
        executor = cf.ProcessPoolExecutor(max_workers=max_workers)
    n_run = 0
    try:
        with open(path, "a", encoding="utf-8") as fh:
            if header is None:
                _append(fh, [{"type": "campaign", "version": _FORMAT_VERSION,
                              "fingerprint": spec.fingerprint, "spec": spec.to_dict(),
                              "created_unix_s": round(time.time(), 3)}])
            futures = [executor.submit(run_chunk, spec, scen, ids) for scen, ids in tasks]
            for future in cf.as_completed(futures):
                records = [r for r in future.result()
                           if (r["scenario"], r["sample_id"]) not in done]
                _append(fh, records)
                done.update((r["scenario"], r["sample_id"]) for r in records)
                n_run += len(records)
                if progress is not None:
                    progress(len(done), n_total, records)
    finally:
        if own:
            executor.shutdown(wait=True, cancel_futures=True)
    return {"results_path": str(path), "n_total": n_total, "n_before": n_before,
            "n_run": n_run, "n_done": len(done)}


# ------------------------------------------------------------------------------------------
# The small-gain prediction and the summary.
# ------------------------------------------------------------------------------------------
def trunk_zmp_model(params=None):
    """Trunk motor angle [motor rad] -> measured ZMP of a prototype, about the centre.

    The calibration of :mod:`biped_zmp.model.params` with the trunk structural mode and the sensor
    filter (eq. 9's denominator)::

        G(s) = -(dq2/dgamma2) (m2 lc2 / m_total) / (L/2)
               * (c s + k) / (J2 s^2 + c s + k - m2 g lc2)      trunk on its compliance
               * (1 - s^2 h / g)                                cart-table, h = h_a + l1 + lc2
                                                                + I2c / (m2 lc2)
               * H_filter(s)

    At DC this is eq. 9's -1.216e-4 for the nominal prototype; its zeros are eq. 9's
    +-4.505 rad/s.  Backlash, friction and the SMART's curvature are left out.
    """
    import control as ct
    from biped_zmp.model.params import PrototypeParams
    from biped_zmp.model.sensors import EQ9_DENOMINATOR
    from biped_zmp.model.smart import SmartLinkage

    p = PrototypeParams() if params is None else params
    g = p.gravity_m_per_s2
    m2, lc2, I2 = p.trunk.mass_kg, p.trunk.com_distance_m, p.trunk.inertia_about_com_kg_m2
    k, c = p.trunk_compliance.stiffness_N_m_per_rad, p.trunk_compliance.damping_N_m_s_per_rad
    J2 = I2 + m2 * lc2 ** 2
    lk = SmartLinkage(p.trunk_smart)
    dq = lk.velocity_ratio(p.trunk_smart.motor_angle_centre_rad)
    h = p.foot.ankle_height_m + p.leg.length_m + lc2 + I2 / (m2 * lc2)
    gain = -dq * m2 * lc2 / p.total_mass_kg / (0.5 * p.foot.length_m)
    den = np.asarray(EQ9_DENOMINATOR, float)
    mode = ct.tf([c, k], [J2, c, k - m2 * g * lc2])
    cart = ct.tf([-h / g, 0.0, 1.0], [1.0])
    filt = ct.tf([den[-1]], den)
    return gain * mode * cart * filt


def small_gain_prediction(prototypes=(), omega=None) -> dict:
    """The frequency-domain prediction beside the campaign.

    * ``test``: :func:`biped_zmp.design.robustness.small_gain_test` of eq. 16 on eq. 9 against
      eq. 10's W_G (``||W_G T||_inf < 1`` guarantees robust stability for the whole set).
    * ``index``: per prototype, ``max_w |(G_i/G_P - 1) T(jw)|`` with ``G_i`` its
      :func:`trunk_zmp_model` (< 1: the loop on G_i is stable by the small-gain theorem; a
      sufficient condition).  ``nominal_index`` is the nominal prototype's (its structural
      mode is not in eq. 9).
    """
    import control as ct
    from biped_zmp.paper import equations as pm
    from biped_zmp.design.robustness import paper_controllers, small_gain_test

    omega = np.logspace(-2, 3, 600) if omega is None else np.asarray(omega, float)
    gp = pm.plant_gp()
    c16 = paper_controllers()["eq16"]
    test = small_gain_test(gp, c16, pm.uncertainty_weight_wg(), names=("eq16", "eq9", "eq10"))
    Gp = np.asarray(ct.frequency_response(gp, omega).complex).reshape(-1)
    C = np.asarray(ct.frequency_response(c16, omega).complex).reshape(-1)
    L = -Gp * C
    T = L / (1 + L)

    def index(params):
        Gi = np.asarray(ct.frequency_response(trunk_zmp_model(params), omega).complex).reshape(-1)
        return float(np.max(np.abs((Gi / Gp - 1.0) * T)))

    return {"test": test.to_dict(), "nominal_index": index(None),
            "index": [index(p) for p in prototypes]}


def _quantiles(values) -> dict:
    v = np.asarray([x for x in values if x is not None], float)
    if v.size == 0:
        return {"n": 0}
    q = np.quantile(v, [0.05, 0.25, 0.5, 0.75, 0.95])
    return {"n": int(v.size), "min": float(v.min()), "p05": float(q[0]), "p25": float(q[1]),
            "median": float(q[2]), "p75": float(q[3]), "p95": float(q[4]),
            "max": float(v.max()), "mean": float(v.mean())}


def summarize(results_path, out_dir=None, *, figure: bool = True,
              small_gain: bool = True) -> dict:
    """Summary of a results file: per scenario the fraction stable, falls, numerical
    failures and the distributions of settling time and margin, beside the small-gain
    prediction.  With ``out_dir``: writes ``campaign_summary.json`` and (``figure``) the
    histograms ``campaign_summary.png`` / ``.svg`` there.
    """
    header, runs = read_results(results_path)
    if header is None:
        raise ValueError(f"results file {str(results_path)!r} has no campaign header; allowed "
                         "range: a file written by run_campaign")
    spec = CampaignSpec.from_dict(header["spec"])
    summary = {"results_path": str(results_path), "fingerprint": header.get("fingerprint"),
               "spec": spec.to_dict(), "scenarios": {}}
    for scen in spec.scenarios:
        recs = [runs[(scen, i)] for i in range(spec.n_samples) if (scen, i) in runs]
        m = [r["metrics"] for r in recs]
        n = len(recs)
        settled = [x.get("settling_time_s") for x in m]
        falls = [r for r in recs if r["outcome"]["status"] == "tipped"]
        s = {
            "label": SCENARIO_ALIASES.get(scen, scen),
            "n_runs": n, "n_expected": spec.n_samples,
            "n_stable": int(sum(bool(x.get("stable")) for x in m)),
            "fraction_stable": (sum(bool(x.get("stable")) for x in m) / n) if n else None,
            "falls": len(falls),
            "fall_causes": {c: sum(r["outcome"]["cause"] == c for r in falls)
                            for c in ("toe_edge", "heel_edge", "lift_off")},
            "fall_times_s": _quantiles([r["outcome"]["time_s"] for r in falls]),
            "numerical_failures": int(sum(r["outcome"]["status"] == "numerical_failure"
                                          for r in recs)),
            "fraction_settled": (sum(v is not None for v in settled) / n) if n else None,
            "settling_time_s": _quantiles(settled),
            "margin": _quantiles([x.get("margin") for x in m]),
            "true_margin": _quantiles([x.get("true_margin") for x in m]),
            "paths": sorted({r["path"] for r in recs}),
            "wall_s_per_run": _quantiles([r.get("wall_s") for r in recs]),
        }
        summary["scenarios"][scen] = s
    if small_gain:
        ids = sorted({i for (_, i) in runs})
        samples = sample_prototypes(spec, ids)
        sg = small_gain_prediction([smp.prototype for smp in samples])
        idx = dict(zip(ids, sg["index"]))
        summary["small_gain"] = {
            "test": sg["test"], "nominal_index": sg["nominal_index"],
            "index": _quantiles(sg["index"]),
            "fraction_index_below_1": float(np.mean(np.asarray(sg["index"]) < 1.0))
            if sg["index"] else None,
        }
        for scen in spec.scenarios:
            pred = [i for i in ids if (scen, i) in runs and idx[i] < 1.0]
            summary["scenarios"][scen]["stable_among_predicted"] = (
                sum(bool(runs[(scen, i)]["metrics"].get("stable")) for i in pred) / len(pred)
                if pred else None)
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        (out / "campaign_summary.json").write_text(json.dumps(_jsonable(summary), indent=2))
        if figure:
            summary["figures"] = [str(p) for p in _figure(summary, runs, spec, out)]
    return _jsonable(summary)


def _figure(summary, runs, spec, out: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scen = list(spec.scenarios)
    fig, axes = plt.subplots(len(scen), 2, figsize=(10, 3.2 * len(scen)), squeeze=False)
    for row, name in enumerate(scen):
        s = summary["scenarios"][name]
        recs = [runs[(name, i)] for i in range(spec.n_samples) if (name, i) in runs]
        st = [r["metrics"].get("settling_time_s") for r in recs]
        st = [v for v in st if v is not None]
        mg = [r["metrics"].get("margin") for r in recs]
        mg = [v for v in mg if v is not None]
        ax = axes[row][0]
        if st:
            ax.hist(st, bins=30, color="tab:blue", alpha=0.8)
        ax.set_xlabel(f"settling time into +-{spec.settling_band:g} [s]")
        ax.set_ylabel("runs")
        frac = s["fraction_stable"]
        ax.set_title(f"{name} ({s['label']}): {s['n_runs']} runs, "
                     f"stable {0 if frac is None else 100 * frac:.1f} %, falls {s['falls']}, "
                     f"settled {0 if s['fraction_settled'] is None else 100 * s['fraction_settled']:.0f} %",
                     fontsize=9)
        ax = axes[row][1]
        if mg:
            ax.hist(mg, bins=30, color="tab:orange", alpha=0.8)
        ax.set_xlabel("ZMP stability margin max|zmp - ref| [normalised]")
        ax.set_ylabel("runs")
        sg = summary.get("small_gain")
        if sg:
            ax.set_title(f"small gain: ||W_G T|| = {sg['test']['peak']:.2f} "
                         f"({'passes' if sg['test']['passes'] else 'fails'}); sample index < 1: "
                         f"{100 * (sg['fraction_index_below_1'] or 0):.0f} %", fontsize=9)
        for a in axes[row]:
            a.grid(True, alpha=0.3)
    fig.suptitle(f"Monte Carlo campaign: {spec.n_samples} sampled prototypes, seed {spec.seed}")
    fig.tight_layout()
    paths = []
    for ext in ("png", "svg"):
        p = out / f"campaign_summary.{ext}"
        fig.savefig(p, dpi=110)
        paths.append(p)
    plt.close(fig)
    return paths


def main(args) -> int:
    """``biped-zmp campaign`` for a parser that has only some of the subcommand's options
    (``--scenario``, ``--samples``, ``--seed``, ``--jobs``, ``--out``, ``--quiet``): fills the
    rest with :func:`biped_zmp.cli.arguments.add_campaign_parser`'s defaults and runs
    :func:`biped_zmp.cli.arguments.cmd_campaign`."""
    import argparse

    from biped_zmp.cli.arguments import campaign_defaults, cmd_campaign

    values = campaign_defaults()
    given = vars(args)
    for key, value in given.items():
        values[key] = value
    if "scenarios" not in given and "scenario" in given:
        values["scenarios"] = [given["scenario"]] if isinstance(given["scenario"], str) \
            else list(given["scenario"])
    if "workers" not in given and "jobs" in given:
        values["workers"] = given["jobs"]
    return cmd_campaign(argparse.Namespace(**values))
