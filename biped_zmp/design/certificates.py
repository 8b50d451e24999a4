"""Robustness certificates of the outer-loop regulators (Caballero et al. 2004, secs. 7.2 and 10):
per regulator, mu for robust stability and robust performance against eq. 10 (and a cover if
given), nominal performance, disk margins, and the switching certificate of the schedule it
belongs to.

:func:`default_schedules` lists what is certified by default: eqs. 15 and 16 and ours (full
and reduced) at the centre, each with its end regulator (sec. 10, ``chain.end_regulator``'s
``scaled_centre`` reading), and a three-region eq. 16 schedule. :func:`certify_schedules`
does the work; the small modules beside it hold each certificate. Readings:
``docs/robustness.md``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

import control as ct
import numpy as np

from biped_zmp.controllers.discrete_regulator import discretize_regulator
from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.controllers.zmp_controller import ZmpControllerParams
from biped_zmp.design import chain
from biped_zmp.design.certificates_margins import disk_margin_analysis
from biped_zmp.design.certificates_mu import (
    MU_GRID_RAD_S,
    MuResult,
    frequency_samples,
    mu_analysis,
)
from biped_zmp.design.certificates_structure import (
    Block,
    UncertaintyStructure,
    delay_weight,
    loop_delay_s,
    loop_interconnection,
    region_distances_motor_rad,
    smart_gain_range,
)
from biped_zmp.design.certificates_switching import (
    TRANSFERS,
    SwitchingCertificate,
    switched_loop,
    switching_certificate,
)
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import fail

__all__ = [
    "END_OFFSET_MOTOR_RAD",
    "THREE_REGION_POINTS_MOTOR_RAD",
    "Schedule",
    "RegulatorCertificate",
    "ScheduleCertificate",
    "default_schedules",
    "schedule_from_file",
    "certify_regulator",
    "certify_schedule",
    "certify_schedules",
    "cover_certificate",
    "with_cover",
    "metrics_section",
]

#: The end regulator's operating point [motor rad from the SMART centre], as E6.
END_OFFSET_MOTOR_RAD = 250.0
#: Operating points of the three-region schedule [motor rad from the centre].
THREE_REGION_POINTS_MOTOR_RAD = (0.0, 125.0, 250.0)
#: Its hysteresis band at each boundary [motor rad] (the two-region default's).
THREE_REGION_HYSTERESIS_MOTOR_RAD = 20.0


@dataclass(frozen=True, eq=False)
class Schedule:
    """Regulators switched by region: unscaled position controllers, innermost first."""

    name: str
    regulator_names: tuple
    controllers: tuple  # continuous C(s): zmp_error -> trunk_motor_angle [motor rad]
    design_distances_motor_rad: tuple  # where each was designed
    thresholds_motor_rad: tuple
    hysteresis_motor_rad: tuple
    travel_motor_rad: float  # the set point's travel from the centre
    sample_period_s: float = pm.SAMPLE_PERIOD_S
    discretization: str = "tustin"
    source: str = "built in"
    transfer: str = ZmpControllerParams().bumpless_transfer  # the outer loop's default
    window_s: float = ZmpControllerParams().bumpless_window_s


def _two_region(name, centre_name, centre, end_name, end) -> Schedule:
    p = ZmpControllerParams()
    return Schedule(
        name,
        (centre_name, end_name),
        (centre, end),
        (0.0, END_OFFSET_MOTOR_RAD),
        (p.switch_threshold_motor_rad,),
        (p.switch_hysteresis_motor_rad,),
        p.trunk_max_motor_rad - p.trunk_centre_motor_rad,
    )


def default_schedules(which: str = "all") -> list[Schedule]:
    """The schedules certified by default, or those of ``which`` (eq15, eq16, ours).

    eq16: eq. 16 with C_red_E = eq. 16 / k(250) (E6's pair); eq15: eq. 15 with eq. 16's end
    regulator (the package has no eq. 15 end design); ours: the reduced design with its own
    end regulator, and the full design with its scaled end; plus eq. 16 at 0, 125 and 250
    motor rad (boundaries midway) for ``all``.
    """
    choices = ("all", "eq15", "eq16", "ours")
    if which not in choices:
        fail("--controller", f"one of {', '.join(choices)} or a schedule.yaml path", which)
    eq16_end = chain.end_regulator("eq16", END_OFFSET_MOTOR_RAD).regulator
    out = []
    if which in ("all", "eq16"):
        out.append(
            _two_region("eq16+end", "eq16", chain.paper_regulator("eq16"), "eq16_end", eq16_end)
        )
    if which in ("all", "eq15"):
        out.append(
            _two_region("eq15+end", "eq15", chain.paper_regulator("eq15"), "eq16_end", eq16_end)
        )
    if which in ("all", "ours"):
        design = chain.design_reduced_regulator()
        ratio = chain.smart_gain_ratio(pm.MOTOR_CENTRE_RAD[1] + END_OFFSET_MOTOR_RAD)
        out.append(
            _two_region(
                "ours_full+end",
                "ours_full",
                design.full_unscaled,
                "ours_full_end",
                design.full_unscaled * (1.0 / ratio),
            )
        )
        out.append(
            _two_region(
                "ours+end",
                "ours_reduced",
                design.reduced_unscaled,
                "ours_end",
                chain.end_regulator("ours", END_OFFSET_MOTOR_RAD).regulator,
            )
        )
    if which == "all":
        pts = THREE_REGION_POINTS_MOTOR_RAD
        regs = tuple(
            chain.end_regulator("eq16", d).regulator if d else chain.paper_regulator("eq16")
            for d in pts
        )
        p = ZmpControllerParams()
        out.append(
            Schedule(
                "eq16x3",
                tuple(f"eq16x3_{int(d)}" for d in pts),
                regs,
                pts,
                tuple(0.5 * (a + b) for a, b in zip(pts[:-1], pts[1:])),
                (THREE_REGION_HYSTERESIS_MOTOR_RAD,) * (len(pts) - 1),
                p.trunk_max_motor_rad - p.trunk_centre_motor_rad,
            )
        )
    return out


def schedule_from_file(path) -> Schedule:
    """A ``schedule.yaml`` (``biped-zmp design``) as a :class:`Schedule`."""
    s = load_regulator_schedule(path)
    p = s.params
    if len(s.regulators) > 1:
        thresholds, widths = p.region_thresholds_motor_rad, p.region_hysteresis_motor_rad
    else:
        thresholds, widths = (), ()
    return Schedule(
        name=str(path),
        regulator_names=tuple(s.names),
        controllers=tuple(s.continuous_controllers),
        design_distances_motor_rad=tuple(s.distances_motor_rad),
        thresholds_motor_rad=tuple(thresholds),
        hysteresis_motor_rad=tuple(widths),
        travel_motor_rad=p.trunk_max_motor_rad - p.trunk_centre_motor_rad,
        sample_period_s=s.regulators[0].sample_period_s,
        discretization=s.regulators[0].method,
        source=str(path),
        transfer=p.bumpless_transfer,
        window_s=p.bumpless_window_s,
    )


@dataclass(frozen=True, eq=False)
class RegulatorCertificate:
    """Every certificate of one regulator."""

    name: str
    schedule: str
    structure: UncertaintyStructure
    robust_stability: MuResult  # against eq. 10, SMART gain range, delay
    robust_performance: MuResult  # the same plus eq. 13/12's performance block
    nominal_performance: float  # sup_w ||[W_P S; W_u C S](jw)|| at the nominal plant
    nominal_performance_rad_s: float
    small_gain_eq10: float  # ||W_G T|| at the design point alone (one complex block)
    disk: dict  # disk_margin_analysis
    switching: SwitchingCertificate
    cover: dict = field(default_factory=dict)  # the same tests against a cover, if given

    def metrics(self) -> dict:
        """The ``robustness`` entry of ``metrics.json`` for this regulator."""
        d_in = self.disk["input"]
        return {
            "schedule": self.schedule,
            "mu_rs_peak": self.robust_stability.peak,
            "mu_rs_peak_rad_s": self.robust_stability.peak_rad_s,
            "mu_rs_lower_peak": self.robust_stability.lower_peak,
            "mu_rs_margin": self.robust_stability.margin,
            "mu_rs_worst_perturbation": self.robust_stability.summary()["worst_perturbation"],
            "mu_rp_peak": self.robust_performance.peak,
            "mu_rp_peak_rad_s": self.robust_performance.peak_rad_s,
            "mu_rp_lower_peak": self.robust_performance.lower_peak,
            "nominal_performance_peak": self.nominal_performance,
            "small_gain_eq10": self.small_gain_eq10,
            "disk_gain_margin": d_in.disk_gain_margin,
            "disk_phase_margin_deg": d_in.disk_phase_margin_deg,
            "disk_margins": {k: self.disk[k].to_dict() for k in ("input", "output")},
            "structure": self.structure.to_dict(),
            "switching": self.switching.to_dict(),
            "cover": self.cover,
        }


@dataclass(frozen=True, eq=False)
class ScheduleCertificate:
    """A schedule's regulators and its switching certificate."""

    schedule: Schedule
    regulators: tuple  # RegulatorCertificate per region
    switching: SwitchingCertificate


def _nominal_performance(n_sys, n_blocks: int, omega) -> tuple[float, float]:
    m = frequency_samples(n_sys[n_blocks:, n_blocks:], omega)
    sv = np.array([np.linalg.norm(m[:, :, k], 2) for k in range(m.shape[2])])
    k = int(np.argmax(sv))
    return float(sv[k]), float(omega[k])


def _structure(w_g, gain, delay, name) -> UncertaintyStructure:
    return UncertaintyStructure(w_g=w_g, gain=gain, delay=delay, w_g_name=name)


def _tests(
    controller, structure, lower_points, *, lower_bound: str = "curve", nominal: bool = True
) -> tuple[MuResult, MuResult, float, float]:
    """RS and RP (``lower_bound`` as :func:`mu_analysis`'s), and nominal performance unless
    ``nominal`` is False (nan then: it does not depend on the structure's W_G)."""
    n_sys = loop_interconnection(controller, structure)
    nb = len(structure.blocks)
    rs = mu_analysis(
        n_sys[:nb, :nb], structure.blocks, lower_points=lower_points, lower_bound=lower_bound
    )
    blocks = structure.blocks + [Block("performance", "full", 1, 2)]
    rp = mu_analysis(
        n_sys,
        blocks,
        test="robust_performance",
        lower_points=lower_points,
        lower_bound=lower_bound,
    )
    if not nominal:
        npk, npw = math.nan, math.nan
    elif rs.nominal_stable:
        # On the whole grid (the mu results keep only the points their upper bound used).
        npk, npw = _nominal_performance(n_sys, nb, MU_GRID_RAD_S)
    else:
        npk, npw = math.inf, math.nan
    return rs, rp, npk, npw


def certify_regulator(
    name: str,
    controller,
    region: tuple,
    design_distance_motor_rad: float,
    switching: SwitchingCertificate,
    *,
    schedule: str = "",
    cover=None,
    lower_points: int = 10,
) -> RegulatorCertificate:
    """mu (RS, RP), nominal performance, small gain and disk margins of one regulator.

    ``region``: (lo, hi) distances from the trunk centre [motor rad] the regulator can be
    active over; ``cover``: a W_G to repeat RS and RP against (upper bound and the peak's
    lower bound only).
    """
    gain = smart_gain_range(region[0], region[1], design_distance_motor_rad)
    delay = delay_weight(loop_delay_s())
    structure = _structure(pm.uncertainty_weight_wg(), gain, delay, "eq10")
    rs, rp, npk, npw = _tests(controller, structure, lower_points)
    one = UncertaintyStructure(pm.uncertainty_weight_wg())
    plant_at_design = chain.smart_gain_ratio(pm.MOTOR_CENTRE_RAD[1] + design_distance_motor_rad)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sg = mu_analysis(
            loop_interconnection(controller * plant_at_design, one, performance=False),
            one.blocks,
            lower_bound="none",  # its peak is all that is kept
        )
    disk = disk_margin_analysis(ct.ss(controller) * plant_at_design)
    cover_out = {}
    if cover is not None:
        cover_out = cover_certificate(controller, region, design_distance_motor_rad, cover)
    return RegulatorCertificate(
        name, schedule, structure, rs, rp, npk, npw, sg.peak, disk, switching, cover_out
    )


def cover_certificate(controller, region: tuple, design_distance_motor_rad: float, cover) -> dict:
    """RS and RP of one regulator with ``cover`` in eq. 10's place (upper bound and the
    peak's lower bound only): the ``cover`` entry of :class:`RegulatorCertificate`."""
    gain = smart_gain_range(region[0], region[1], design_distance_motor_rad)
    cs = _structure(cover, gain, delay_weight(loop_delay_s()), "cover")
    c_rs, c_rp, _, _ = _tests(controller, cs, 1, lower_bound="peak", nominal=False)
    return {
        "mu_rs_peak": c_rs.peak,
        "mu_rs_peak_rad_s": c_rs.peak_rad_s,
        "mu_rs_lower_peak": c_rs.lower_peak,
        "mu_rp_peak": c_rp.peak,
        "mu_rp_lower_peak": c_rp.lower_peak,
        "passes_rs": c_rs.passes,
        "passes_rp": c_rp.passes,
    }


def _regions(schedule: Schedule) -> list:
    return region_distances_motor_rad(
        schedule.thresholds_motor_rad, schedule.hysteresis_motor_rad, schedule.travel_motor_rad
    )


def with_cover(results, cover) -> list:
    """``results`` (:class:`ScheduleCertificate`, certified without a cover) with every
    regulator's :func:`cover_certificate` against ``cover`` filled in: the same numbers as
    :func:`certify_schedules` given the cover, computed apart so that the certificates against
    eq. 10 need not wait for the identification."""
    out, memo = [], {}  # a regulator in two schedules is tested once (deterministic tests)
    for res in results:
        s = res.schedule
        regs = []
        for r, c, region, d in zip(
            res.regulators, s.controllers, _regions(s), s.design_distances_motor_rad
        ):
            key = _regulator_key(c, region, d, cover, 1)
            if key not in memo:
                memo[key] = cover_certificate(c, region, d, cover)
            regs.append(dataclasses.replace(r, cover=dict(memo[key])))
        out.append(dataclasses.replace(res, regulators=tuple(regs)))
    return out


def _regulator_key(controller, region, design_distance_motor_rad, cover, lower_points):
    """What a regulator's certificate depends on (its name and schedule aside): the
    regulator's state-space matrices, its region, its design point, the cover, the points of
    the lower bound."""
    mats = tuple(np.asarray(m, float).tobytes() for m in _abcd(controller))
    cover_key = None if cover is None else id(cover)
    return (
        mats,
        tuple(map(float, region)),
        float(design_distance_motor_rad),
        cover_key,
        int(lower_points),
    )


def _abcd(controller):
    s = ct.ss(controller)
    return s.A, s.B, s.C, s.D


def certify_schedule(schedule: Schedule, *, cover=None, lower_points: int = 10, memo=None):
    """Every regulator of ``schedule`` and its switching certificate.  ``memo`` (a dict,
    shared between calls): a regulator certified before with the same matrices, region,
    design point and cover is not certified again (the same numbers: the tests are
    deterministic), only renamed."""
    regions = _regions(schedule)
    discrete = [
        discretize_regulator(c, schedule.sample_period_s, schedule.discretization, "position", n)
        for c, n in zip(schedule.controllers, schedule.regulator_names)
    ]
    gains = [
        chain.smart_gain_ratio(pm.MOTOR_CENTRE_RAD[1] + d)
        for d in schedule.design_distances_motor_rad
    ]
    if schedule.transfer in TRANSFERS:
        loop = switched_loop(
            discrete,
            gains,
            names=schedule.regulator_names,
            sample_period_s=schedule.sample_period_s,
            transfer=schedule.transfer,
            window_s=schedule.window_s,
        )
        sw = switching_certificate(loop)
    else:  # "none": the incoming regulator resumes a stale state; not analysed
        sw = SwitchingCertificate(
            "none",
            None,
            None,
            None,
            False,
            (),
            None,
            None,
            f"bumpless_transfer {schedule.transfer!r} is not analysed (only {TRANSFERS})",
            None,
            schedule.transfer,
        )
    memo = {} if memo is None else memo
    regs = []
    for n, c, r, d in zip(
        schedule.regulator_names,
        schedule.controllers,
        regions,
        schedule.design_distances_motor_rad,
    ):
        key = _regulator_key(c, r, d, cover, lower_points)
        if key not in memo:
            memo[key] = certify_regulator(
                n, c, r, d, sw, schedule=schedule.name, cover=cover, lower_points=lower_points
            )
        regs.append(dataclasses.replace(memo[key], name=n, schedule=schedule.name, switching=sw))
    return ScheduleCertificate(schedule, tuple(regs), sw)


def certify_schedules(schedules, *, cover=None, lower_points: int = 10, progress=None):
    """:func:`certify_schedule` for each; ``progress(message)`` after each."""
    out, memo = [], {}
    for s in schedules:
        out.append(certify_schedule(s, cover=cover, lower_points=lower_points, memo=memo))
        if progress is not None:
            progress(f"certified {s.name}")
    return out


def metrics_section(results, *, synthesis=None, interpolation=None, switch_times=None) -> dict:
    """The ``robustness`` section of ``metrics.json``: per regulator (first schedule that has
    it), per schedule the switching certificate, and the synthesis findings."""
    regs = {}
    schedules = {}
    for res in results:
        for r in res.regulators:
            # A regulator in two schedules (eq. 16's end in eq15+end) is listed under each.
            key = r.name if r.name not in regs else f"{r.name} ({res.schedule.name})"
            regs[key] = r.metrics()
        schedules[res.schedule.name] = {
            "regulators": list(res.schedule.regulator_names),
            "source": res.schedule.source,
            "switching": res.switching.to_dict(),
        }
    return {
        "regulators": regs,
        "schedules": schedules,
        "delay_s": loop_delay_s(),
        "interpolation_bound": interpolation,
        "synthesis": synthesis,
        "switch_times": switch_times,
    }
