"""What a Monte Carlo campaign samples and runs: the sampling ranges of the true prototype
(:class:`ParameterRanges`), the campaign (:class:`CampaignSpec`), the seeded draw of one
sampled prototype (:func:`sample_prototypes`) and the scenario names a campaign accepts
(:func:`resolve_scenario`, :func:`expand_scenarios`).

Sample ``i`` is drawn from ``numpy.random.default_rng(SeedSequence(seed, spawn_key=(i,)))``,
whatever ``n_samples`` and the order of execution (``docs/faults_and_campaigns.md``).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass, field

import numpy as np

from biped_zmp.experiments.campaign_ranges import DEFAULT_SETTLING_BAND, ParameterRanges
from biped_zmp.experiments.catalog import CAMPAIGN_PATHS, SCENARIO_ALIASES
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkageParams, smart_linkage
from biped_zmp.util.validation import check_choice, check_int, check_number, fail, is_int, require

__all__ = [
    "SCENARIO_ALIASES",
    "CAMPAIGN_PATHS",
    "ParameterRanges",
    "CampaignSpec",
    "Sample",
    "sample_prototypes",
    "resolve_scenario",
    "expand_scenarios",
]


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
        ``"auto"`` (default: the compiled loop), ``"kernel"``, ``"batch"`` or ``"drake"``
        (:mod:`biped_zmp.experiments.campaign`).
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
    settling_band: float = DEFAULT_SETTLING_BAND
    stability_window_s: float = 1.0
    stability_bound: float = 0.3
    zmp_limit: float = 1.0

    def __post_init__(self):
        n = "CampaignSpec."
        scen = self.scenarios
        if isinstance(scen, str) or not isinstance(scen, (tuple, list)) or not scen:
            fail(n + "scenarios", "a non-empty tuple of scenario names", scen)
        if not all(isinstance(s, str) and s for s in scen):
            fail(n + "scenarios", "non-empty strings", scen)
        if len(set(scen)) != len(scen):
            fail(n + "scenarios", "unique names", scen)
        object.__setattr__(self, "scenarios", tuple(scen))
        check_int(n + "n_samples", self.n_samples, 1, 100000)
        check_int(n + "seed", self.seed, 0, 2**63 - 1, allowed="an integer in [0, 2^63)")
        if not isinstance(self.ranges, ParameterRanges):
            fail(n + "ranges", "a ParameterRanges", type(self.ranges).__name__)
        check_int(n + "chunk_size", self.chunk_size, 1, 1000)
        check_choice(n + "path", self.path, CAMPAIGN_PATHS)
        if self.duration_s is not None:
            check_number(n + "duration_s", self.duration_s, 0.0, 600.0, lo_open=True, unit="s")
        check_number(n + "settling_band", self.settling_band, 0.0, 1.0, lo_open=True, hi_open=True)
        check_number(
            n + "stability_window_s", self.stability_window_s, 0.0, 600.0, lo_open=True, unit="s"
        )
        check_number(n + "stability_bound", self.stability_bound, 0.0, 1.0, lo_open=True)
        check_number(n + "zmp_limit", self.zmp_limit, 0.0, 1.0, lo_open=True)
        if self.path == "batch" and self.ranges.force_noise_max_N > 0:
            fail(
                n + "path",
                "'kernel', 'drake' or 'auto' when ranges.force_noise_max_N > 0 (the "
                "batched path has no sensor noise)",
                self.path,
            )

    def to_dict(self) -> dict:
        d = dataclasses.asdict(self)
        d["scenarios"] = list(self.scenarios)
        return d

    @classmethod
    def from_dict(cls, d: dict) -> CampaignSpec:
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


def _nominal() -> PrototypeParams:
    # Built once per process (frozen: shared by every sample): its construction checks
    # every field, which would otherwise be part of every draw.
    if not _NOMINAL:
        _NOMINAL.append(PrototypeParams())
    return _NOMINAL[0]


_NOMINAL: list = []


def _draw_one(spec: CampaignSpec, sample_id: int) -> Sample:
    r = spec.ranges
    rng = _sample_rng(spec.seed, sample_id)
    nom = _nominal()
    g = nom.gravity_m_per_s2

    def rel(width):
        return float(rng.uniform(1.0 - width, 1.0 + width))

    # Fixed draw order (the file format depends on it).
    f_mass = {k: rel(r.mass_rel) for k in ("leg", "trunk", "foot")}
    f_inertia = {
        k: rel(r.inertia_rel) for k in ("leg", "trunk", "foot", "ankle_rotor", "trunk_rotor")
    }
    f_friction = {k: rel(r.friction_rel) for k in ("ankle", "trunk")}
    f_freq = {k: rel(r.mode_frequency_rel) for k in ("ankle", "trunk")}
    f_damp = {k: rel(r.mode_damping_rel) for k in ("ankle", "trunk")}
    backlash = {k: float(rng.uniform(0.0, r.backlash_max_rad)) for k in ("ankle", "trunk")}
    noise = float(rng.uniform(0.0, r.force_noise_max_N))
    noise_seed = int(rng.integers(0, 2**31))

    leg = dataclasses.replace(
        nom.leg,
        mass_kg=nom.leg.mass_kg * f_mass["leg"],
        inertia_about_com_kg_m2=nom.leg.inertia_about_com_kg_m2 * f_inertia["leg"],
    )
    trunk = dataclasses.replace(
        nom.trunk,
        mass_kg=nom.trunk.mass_kg * f_mass["trunk"],
        inertia_about_com_kg_m2=nom.trunk.inertia_about_com_kg_m2 * f_inertia["trunk"],
    )
    foot = dataclasses.replace(
        nom.foot,
        mass_kg=nom.foot.mass_kg * f_mass["foot"],
        inertia_about_com_kg_m2=nom.foot.inertia_about_com_kg_m2 * f_inertia["foot"],
    )
    motors = {}
    for k in ("ankle", "trunk"):
        m = getattr(nom, f"{k}_motor")
        motors[k] = dataclasses.replace(
            m,
            rotor_inertia_kg_m2=m.rotor_inertia_kg_m2 * f_inertia[f"{k}_rotor"],
            viscous_friction_N_m_s_per_rad=m.viscous_friction_N_m_s_per_rad * f_friction[k],
        )

    # Structural modes: nominal (w, zeta) of each link on its compliance, scaled, then the
    # compliance that gives them to the *sampled* link.
    def inertias(lg, tr):
        J1 = (
            lg.inertia_about_com_kg_m2
            + lg.mass_kg * lg.com_distance_m**2
            + tr.mass_kg * lg.length_m**2
        )
        G1 = (lg.mass_kg * lg.com_distance_m + tr.mass_kg * lg.length_m) * g
        J2 = tr.inertia_about_com_kg_m2 + tr.mass_kg * tr.com_distance_m**2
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
        comps[k] = dataclasses.replace(
            c0, stiffness_N_m_per_rad=kk, damping_N_m_s_per_rad=cc, backlash_rad=backlash[k]
        )
        modes[k] = (w / (2 * math.pi), z)

    # SMART geometry tolerances.
    smarts, deltas, resamples = {}, {}, {}
    for k in ("ankle", "trunk"):
        base = getattr(nom, f"{k}_smart")
        lengths = base.lengths
        for attempt in range(21):  # noqa: B007 - the attempt count is recorded below
            d = (
                rng.uniform(-r.smart_length_tol_m, r.smart_length_tol_m, 4)
                if r.smart_length_tol_m > 0
                else np.zeros(4)
            )
            try:
                params = SmartLinkageParams(
                    *(float(a + b) for a, b in zip(lengths, d)),
                    gear_ratio=base.gear_ratio,
                    motor_angle_centre_rad=base.motor_angle_centre_rad,
                    assembly_branch=base.assembly_branch,
                    crank_half=base.crank_half,
                )
                smart_linkage(params)
                break
            except ValueError:
                continue
        else:  # pragma: no cover - 21 failures in a row: keep the nominal geometry
            params, d, attempt = base, np.zeros(4), -1
        smarts[k], deltas[k], resamples[k] = params, d, attempt

    proto = nom.replace(
        leg=leg,
        trunk=trunk,
        foot=foot,
        ankle_motor=motors["ankle"],
        trunk_motor=motors["trunk"],
        ankle_compliance=comps["ankle"],
        trunk_compliance=comps["trunk"],
        ankle_smart=smarts["ankle"],
        trunk_smart=smarts["trunk"],
    )
    factors = {
        "leg_mass_kg": leg.mass_kg,
        "trunk_mass_kg": trunk.mass_kg,
        "foot_mass_kg": foot.mass_kg,
        "leg_inertia_kg_m2": leg.inertia_about_com_kg_m2,
        "trunk_inertia_kg_m2": trunk.inertia_about_com_kg_m2,
        "foot_inertia_kg_m2": foot.inertia_about_com_kg_m2,
        "ankle_rotor_inertia_kg_m2": motors["ankle"].rotor_inertia_kg_m2,
        "trunk_rotor_inertia_kg_m2": motors["trunk"].rotor_inertia_kg_m2,
        "ankle_friction_N_m_s_per_rad": motors["ankle"].viscous_friction_N_m_s_per_rad,
        "trunk_friction_N_m_s_per_rad": motors["trunk"].viscous_friction_N_m_s_per_rad,
        "ankle_mode_hz": modes["ankle"][0],
        "ankle_mode_damping": modes["ankle"][1],
        "trunk_mode_hz": modes["trunk"][0],
        "trunk_mode_damping": modes["trunk"][1],
        "ankle_backlash_rad": backlash["ankle"],
        "trunk_backlash_rad": backlash["trunk"],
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
        fail("spec", "a CampaignSpec", type(spec).__name__)
    ids = range(spec.n_samples) if sample_ids is None else list(sample_ids)
    for i in ids:
        require(
            is_int(i) and 0 <= i < spec.n_samples,
            "sample_ids",
            f"integers in [0, n_samples = {spec.n_samples})",
            i,
        )
    return [_draw_one(spec, int(i)) for i in ids]


# ------------------------------------------------------------------------------------------
# Scenario names.
# ------------------------------------------------------------------------------------------
def resolve_scenario(name: str):
    """``(label, Scenario)`` for a campaign scenario name (see :class:`CampaignSpec`)."""
    if not isinstance(name, str) or not name:
        fail("scenario", "a non-empty name", name)
    target = SCENARIO_ALIASES.get(name, name)
    file_part, case = target.rsplit(":", 1) if ":" in target else (target, "")
    scen_set = load_scenario(file_part)
    if case:
        return name, scen_set.case(case)
    if len(scen_set.cases) != 1:
        fail(
            "scenario",
            f"'{file_part}:<case>' with a case of {[c.name for c in scen_set.cases]}",
            name,
        )
    return name, scen_set.cases[0]


def expand_scenarios(names) -> tuple:
    """Campaign scenario names with every scenario *file* given without a case expanded to
    ``"<file>:<case>"`` for each of its cases (aliases and ``file:case`` stay as they are)."""
    if isinstance(names, str):
        names = [names]
    out = []
    for name in names:
        if not isinstance(name, str) or not name:
            fail("scenario", "a non-empty name", name)
        if name in SCENARIO_ALIASES or ":" in name:
            out.append(name)
            continue
        cases = load_scenario(name).cases
        out.extend([name] if len(cases) == 1 else [f"{name}:{c.name}" for c in cases])
    return tuple(dict.fromkeys(out))
