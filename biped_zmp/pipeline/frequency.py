"""Frequency-domain commands: linearize/Bode, identify, Nyquist, synthesize.

Each function takes an output directory and options, writes PNG + SVG figures and a
``metrics.json`` there, and returns the metrics as a dict (the CLI and the ``analysis/``
scripts are thin wrappers).  Figures carry the figure numbers of Caballero et al. 2004
(sec. 7: Figs. 13, 14, 15, 18, 19).

Layout written
--------------
``linearize_command``    bode_linearized.{png,svg}, metrics.json
``identify_command``     fig13_family_magnitude, fig14_family_phase, fig15_uncertainty_cover,
                         identification_quality, identification_traces (png, svg),
                         identification.npz, points/ (one JSON per finished point), metrics.json;
                         with operating points also points_<offset>/ per trunk position, and
                         the families as CSV (``biped-zmp design`` reads it)
``nyquist_command``      fig19_nyquist_families, fig18_controller_bode, metrics.json
``synthesize_command``   fig18_controller_bode_ours, controller_ours_{full,reduced}.json
                         (files ``biped-zmp simulate --controller`` reads), metrics.json

Nyquist and synthesis reuse a finished identification (:func:`find_identification`).
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import control as ct
import numpy as np

from biped_zmp.design import chain
from biped_zmp.design.hinf import unscaled_controller
from biped_zmp.design.robustness import (
    member_loop_analysis,
    our_controllers,
    paper_controllers,
    small_gain_table,
)
from biped_zmp.design.uncertainty import uncertainty_cover
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.experiments import write_controller
from biped_zmp.report import frequency_figures as ff
from biped_zmp.sysid.frd_csv import identifications_to_csv
from biped_zmp.sysid.identification import (
    DEFAULT_AMPLITUDES_MOTOR_RAD,
    IdentificationResult,
    SineExperimentConfig,
    fit_nominal_model,
    identify_prototype,
)
from biped_zmp.sysid.linearize import OperatingPoint, linearize_prototype
from biped_zmp.sysid.loop_functions import discrete_outer_loop_controller, loop_transfer_functions
from biped_zmp.util.jsonio import write_json
from biped_zmp.util.progress import Progress
from biped_zmp.util.validation import fail, is_number

__all__ = [
    "linearize_command",
    "identify_command",
    "nyquist_command",
    "synthesize_command",
    "calibration_metrics",
    "analyse_identification",
    "find_identification",
    "trunk_offset_range",
    "check_operating_points",
    "IDENTIFICATION_FILE",
    "FAMILIES_CSV_FILE",
    "EQ9_DC_GAIN",
    "EQ9_RHP_ZERO_RAD_S",
]

#: The file :func:`identify_command` writes and the Nyquist and synthesis commands read.
IDENTIFICATION_FILE = "identification.npz"
#: Where :func:`identify_command` writes the families of several operating points as CSV
#: when no other file is named.
FAMILIES_CSV_FILE = "families.csv"


#: Eq. 9's static gain and right-half-plane zero: G_P(0) = c0 / d0, z = sqrt(-c0 / c2).
EQ9_DC_GAIN = pm.G_P_NUM[2] / pm.G_P_DEN[4]
EQ9_RHP_ZERO_RAD_S = math.sqrt(-pm.G_P_NUM[2] / pm.G_P_NUM[0])


def _write_metrics(out: Path, metrics: dict) -> dict:
    write_json(Path(out) / "metrics.json", metrics)
    return metrics


def _resp(sys, omega):
    return np.asarray(ct.frequency_response(sys, omega).complex).reshape(-1)


# ------------------------------------------------------------------ calibration
def calibration_metrics(linearized=None, *, omega=None, weight=None) -> dict:
    """How close the linearized prototype at the centre operating point is to eq. 9.

    * ``|G_lin/G_P - 1| <= |W_G|`` (eq. 10) over 0.1-30 rad/s (G_lin inside G_P(1 +- |W_G|));
    * within 3 dB and 20 deg of eq. 9 over 0.1-10 rad/s.

    Parameters
    ----------
    linearized : LTI, optional
        Default :func:`biped_zmp.sysid.linearize.linearize_prototype` at the centre.
    omega : array, optional
        Grid (default 600 log points over 0.1-30 rad/s).
    """
    if linearized is None:
        linearized = linearize_prototype().trunk_to_zmp
    weight = pm.uncertainty_weight_wg() if weight is None else weight
    omega = np.logspace(-1, math.log10(30), 600) if omega is None else np.asarray(omega)
    g = _resp(linearized, omega)
    gp = _resp(pm.plant_gp(), omega)
    wg = np.abs(_resp(weight, omega))
    ratio = g / gp
    dev = np.abs(ratio - 1)
    low = omega <= 10.0 + 1e-9
    gain_db = 20 * np.log10(np.abs(ratio))
    phase = np.degrees(np.angle(ratio))
    i_band = int(np.argmax(dev / wg))
    i_db = int(np.argmax(np.abs(gain_db[low])))
    i_ph = int(np.argmax(np.abs(phase[low])))
    return {
        "inside_eq10_band_0p1_30": bool(np.all(dev <= wg)),
        "max_deviation_over_weight": float((dev / wg)[i_band]),
        "at_rad_s": float(omega[i_band]),
        "max_gain_difference_dB_0p1_10": float(gain_db[low][i_db]),
        "gain_difference_at_rad_s": float(omega[low][i_db]),
        "max_phase_difference_deg_0p1_10": float(phase[low][i_ph]),
        "phase_difference_at_rad_s": float(omega[low][i_ph]),
        "within_3dB_20deg_of_eq9_0p1_10": bool(
            np.all(np.abs(gain_db[low]) <= 3.0) and np.all(np.abs(phase[low]) <= 20.0)
        ),
        "table": [
            {
                "omega_rad_s": float(w),
                "gain_diff_dB": float(d),
                "phase_diff_deg": float(p),
                "deviation": float(v),
                "W_G": float(m),
            }
            for w, d, p, v, m in zip(omega[::60], gain_db[::60], phase[::60], dev[::60], wg[::60])
        ],
    }


# ------------------------------------------------------------------ linearize / Bode
def linearize_command(
    out_dir,
    *,
    trunk_motor_rad=(70.0, 170.0, 270.0, 370.0, 470.0),
    ankle_motor_rad: float = 50.0,
    controller: str = "eq16",
    sample_period_s: float = 0.9e-3,
) -> dict:
    """Linearize the true prototype at the centre and along the travel; Bode against eq. 9.

    Writes ``bode_linearized`` and ``metrics.json`` (:func:`calibration_metrics`, the
    models' poles and zeros, and the loop margins of ``controller`` on the centre
    linearization, continuous and with the discrete outer loop at ``sample_period_s``).
    """
    out = Path(out_dir)
    t0 = time.perf_counter()
    lins = {}
    for g2 in trunk_motor_rad:
        lins[float(g2)] = linearize_prototype(OperatingPoint(ankle_motor_rad, float(g2)))
    centre = lins.get(270.0) or linearize_prototype(OperatingPoint(ankle_motor_rad, 270.0))
    wall = time.perf_counter() - t0
    models = {
        f"gamma_2 = {g:g}" + (" (centre)" if g == 270.0 else ""): lin.trunk_to_zmp
        for g, lin in lins.items()
    }
    figs = ff.plot_bode_linearized(models, out)
    cal = calibration_metrics(centre.trunk_to_zmp)
    c_paper = {"eq15": pm.controller_eq15(), "eq16": pm.controller_eq16()}[controller]
    c = unscaled_controller(c_paper)
    g = centre.minimal_trunk_to_zmp()
    cont = loop_transfer_functions(g, c, error_sign=pm.ERROR_SIGN)
    disc = loop_transfer_functions(
        g, discrete_outer_loop_controller(c, sample_period_s), error_sign=pm.ERROR_SIGN
    )
    gmin = ct.minreal(centre.trunk_to_zmp, verbose=False)
    models_info = {}
    for gval, lin in lins.items():
        m = lin.minimal_trunk_to_zmp()
        zeros = np.sort_complex(m.zeros())
        models_info[str(gval)] = {
            "dc_gain": float(np.real(np.squeeze(ct.evalfr(m, 0)))),
            "zeros": [[z.real, z.imag] for z in zeros],
            "poles": [[p.real, p.imag] for p in np.sort_complex(m.poles())],
            "order_minimal": m.nstates,
            "rhp_zero_rad_s": float(
                min((z.real for z in zeros if abs(z.imag) < 1e-6 and z.real > 0), default=math.nan)
            ),
        }
    metrics = {
        "figures": figs,
        "calibration": cal,
        "eq9": {"dc_gain": EQ9_DC_GAIN, "rhp_zero_rad_s": EQ9_RHP_ZERO_RAD_S},
        "models": models_info,
        "centre_order": centre.trunk_to_zmp.nstates,
        "centre_order_minimal": gmin.nstates,
        "loop": {
            "controller": controller,
            "continuous": {**cont.margins(), "stable": cont.stable},
            "discrete": {
                **disc.margins(),
                "stable": disc.stable,
                "sample_period_s": sample_period_s,
            },
        },
        "wall_s": wall,
    }
    return _write_metrics(out, metrics)


# ------------------------------------------------------------------ identification
def trunk_offset_range(amplitudes=DEFAULT_AMPLITUDES_MOTOR_RAD, prototype=None) -> tuple:
    """(lo, hi): the open interval of trunk offsets from the SMART centre [motor rad] at which
    a sweep of ``amplitudes`` stays between the trunk's end stops (which lie inside the SMART
    travel between its toggles)."""
    p = PrototypeParams() if prototype is None else prototype
    stops = PrototypeScalars(p)
    centre = p.trunk_smart.motor_angle_centre_rad
    reach = max(float(a) for a in amplitudes)
    return (float(stops.stop_lo[1]) + reach - centre, float(stops.stop_hi[1]) - reach - centre)


def check_operating_points(points, amplitudes=DEFAULT_AMPLITUDES_MOTOR_RAD) -> tuple:
    """The trunk offsets [motor rad] as floats, or a one-line error naming the range."""
    lo, hi = trunk_offset_range(amplitudes)
    allowed = (
        f"distinct finite offsets from the trunk SMART centre in ({lo:.1f}, {hi:.1f}) motor "
        f"rad (a sweep of +-{max(amplitudes):g} motor rad about each stays inside the "
        "trunk's end stops, within the SMART travel)"
    )
    if not isinstance(points, (list, tuple)) or not points:
        fail("operating_points", allowed, points)
    out = []
    for value in points:
        ok = is_number(value) and math.isfinite(value) and lo < value < hi
        if not ok or float(value) in out:
            fail("operating_points", allowed, value)
        out.append(float(value))
    return tuple(out)


def _points_dir(out: Path, offset: float) -> Path:
    """The point cache of one trunk offset (the centre keeps ``points/``)."""
    return out / "points" if offset == 0.0 else out / f"points_{offset:+g}"


def identify_command(
    out_dir,
    *,
    amplitudes=None,
    frequencies=None,
    n_frequencies: int = 20,
    settle_time_s: float = 4.0,
    min_measure_time_s: float = 4.0,
    max_workers: int | None = None,
    cover_order: int = 4,
    operating_points=None,
    export_csv=None,
    quiet: bool = False,
) -> dict:
    """Caballero et al. 2004, sec. 7.1 on the nonlinear prototype: families, nominal fit,
    cover (Figs. 13-15).

    Finished points are cached in ``out_dir/points`` (rerunning resumes).  ``metrics.json``
    holds the coefficient comparison with eq. 9, the right-half-plane zero, the cover
    against eq. 10 and whether eq. 10 bounds the families, and the wall time.

    Parameters
    ----------
    operating_points : sequence of float, optional
        Trunk offsets from the SMART centre [motor rad] (:func:`check_operating_points`):
        the sweep runs about each (cached in ``points_<offset>/``).  The figures,
        ``identification.npz`` and the eq. 9 comparison are those of the centre (offset 0)
        if it is listed, else of the first; ``metrics.json["operating_points"]`` has every
        point's fit.  Default: the centre only.
    export_csv : path, optional
        Write the families (every operating point) in the CSV format of
        :mod:`biped_zmp.sysid.frd_csv`, operating point = trunk motor angle [motor rad].
        With ``operating_points`` and no ``export_csv``: ``out_dir/families.csv``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    amps = tuple(amplitudes) if amplitudes else DEFAULT_AMPLITUDES_MOTOR_RAD
    offsets = (0.0,) if operating_points is None else check_operating_points(operating_points, amps)
    if frequencies is None:
        frequencies = np.logspace(-1, math.log10(30), int(n_frequencies))
    cfg = SineExperimentConfig(
        amplitudes_motor_rad=amps,
        frequencies_rad_s=tuple(float(w) for w in frequencies),
        settle_time_s=settle_time_s,
        min_measure_time_s=min_measure_time_s,
    )
    centre = cfg.trunk_centre_motor_rad
    results = {}
    # One plain line per finished point on stdout off a terminal, as always; a bar on one.
    total = len(offsets) * len(amps) * len(cfg.frequencies_rad_s)
    with Progress(total, "identify", sys.stdout, quiet) as bar:
        for offset in offsets:
            results[offset] = identify_prototype(
                dataclasses.replace(cfg, trunk_centre_motor_rad=centre + offset),
                cache_dir=_points_dir(out, offset),
                max_workers=max_workers,
                progress=bar,
            )
    primary = 0.0 if 0.0 in results else offsets[0]
    res = results[primary]
    res.save_npz(out / IDENTIFICATION_FILE)
    linearized = linearize_prototype(
        OperatingPoint(cfg.ankle_motor_rad, centre + primary)
    ).trunk_to_zmp
    metrics = analyse_identification(res, out, cover_order=cover_order, linearized=linearized)
    metrics["wall_s_this_run"] = float(sum(r.total_wall_s for r in results.values()))
    metrics["wall_s_per_point_sum"] = float(sum(r.wall_s.sum() for r in results.values()))
    metrics["config"] = {
        "amplitudes_motor_rad": amps,
        "frequencies_rad_s": list(cfg.frequencies_rad_s),
        "settle_time_s": settle_time_s,
        "min_measure_time_s": min_measure_time_s,
        "backend": cfg.backend,
        "integrator": cfg.integration,
        "step_s": cfg.step_s,
        "trunk_offsets_motor_rad": list(offsets),
        "analysed_trunk_offset_motor_rad": primary,
    }
    if operating_points is not None:
        metrics["operating_points"] = [
            _operating_point_metrics(r, offset, centre + offset, cover_order)
            for offset, r in results.items()
        ]
    if export_csv is None and operating_points is not None:
        export_csv = out / FAMILIES_CSV_FILE
    if export_csv is not None:
        path = identifications_to_csv(
            {centre + offset: r for offset, r in results.items()},
            export_csv,
            comments=(
                f"trunk offsets from the SMART centre {centre:g}: "
                + ", ".join(f"{o:+g}" for o in offsets)
                + " motor rad (biped-zmp identify)",
            ),
        )
        metrics["families_csv"] = str(path)
    return _write_metrics(out, metrics)


def _operating_point_metrics(res, offset: float, trunk_motor_rad: float, cover_order: int) -> dict:
    """One operating point's fit and cover, for ``metrics.json``."""
    fit = fit_nominal_model(res)
    cover = uncertainty_cover(res.families, fit.model, order=cover_order)
    return {
        "trunk_offset_motor_rad": offset,
        "trunk_motor_rad": trunk_motor_rad,
        "c3": fit.c3,
        "c0": fit.c0,
        "dc_gain": -fit.rigid.c0_normalised,
        "rhp_zero_rad_s": fit.rhp_zero_rad_s,
        "cover_bounds_all_points": bool(cover.covers()),
        "largest_deviation": float(cover.bound.max()),
        "min_fundamental_fraction": float(res.fundamental_fraction.min()),
        "wall_s": float(res.total_wall_s),
    }


def analyse_identification(res, out_dir, *, cover_order: int = 4, linearized=None) -> dict:
    """Fit, cover, figures and metrics for an :class:`IdentificationResult` (no simulation)."""
    out = Path(out_dir)
    fit = fit_nominal_model(res)
    cover_eq9 = uncertainty_cover(res.families, pm.plant_gp(), order=cover_order)
    cover_fit = uncertainty_cover(res.families, fit.model, order=cover_order)
    labels = [f"A = {a:g} motor rad" for a in res.amplitudes]
    figs = []
    figs += ff.plot_family_magnitude(res, out, nominal=fit.model, linearized=linearized)
    figs += ff.plot_family_phase(res, out, nominal=fit.model, linearized=linearized)
    figs += ff.plot_uncertainty_cover(cover_eq9, out, labels=labels)
    figs += ff.plot_uncertainty_cover(
        cover_fit, out, stem="fig15_uncertainty_cover_fitted_nominal", labels=labels
    )
    figs += ff.plot_identification_quality(res, out)
    pts = [p for p in res.points if p.trace]
    if pts:
        chosen = []
        for a in (res.amplitudes[0], res.amplitudes[-1]):
            for w in (res.omega[len(res.omega) // 3], res.omega[-3]):
                chosen += [
                    p
                    for p in pts
                    if p.amplitude_motor_rad == a and abs(p.frequency_rad_s - w) < 1e-9
                ]
        figs += ff.plot_example_traces(chosen, out)
    wg10 = np.abs(_resp(pm.uncertainty_weight_wg(), res.omega))
    bounded = cover_eq9.bound <= wg10
    metrics = {
        "figures": figs,
        "nominal_fit": fit.comparison_with_eq9(),
        "nominal_fit_rigid_rms_relative_error": fit.rigid.weighted_rms_relative_error,
        "nominal_model": {"num": fit.numerator.tolist(), "den": fit.denominator.tolist()},
        "nominal_fit_points_used": fit.rigid.n_points,
        "rhp_zero_rad_s": fit.rhp_zero_rad_s,
        "rhp_zero_relative_to_eq9": fit.rhp_zero_rad_s / EQ9_RHP_ZERO_RAD_S - 1.0,
        "families_bounded_by_eq10": bool(np.all(bounded)),
        "families_max_deviation_over_eq10": float(np.max(cover_eq9.bound / wg10)),
        "families_max_deviation_over_eq10_at_rad_s": float(
            res.omega[int(np.argmax(cover_eq9.bound / wg10))]
        ),
        "cover_relative_to_eq9": {
            "num": [float(c) for c in cover_eq9.weight.num[0][0]],
            "den": [float(c) for c in cover_eq9.weight.den[0][0]],
            "info": cover_eq9.info,
            "compare_eq10": cover_eq9.compare(),
        },
        "cover_relative_to_fitted_nominal": {
            "num": [float(c) for c in cover_fit.weight.num[0][0]],
            "den": [float(c) for c in cover_fit.weight.den[0][0]],
            "info": cover_fit.info,
            "compare_eq10": cover_fit.compare(),
        },
        "min_fundamental_fraction": float(res.fundamental_fraction.min()),
        "max_residual_fraction": float(res.residual_fraction.max()),
        "points": [
            {
                "A": float(a),
                "omega": float(w),
                "gain_dB": float(20 * np.log10(abs(g))),
                "phase_deg": float(np.degrees(np.angle(g))),
                "servo_gain": float(abs(s)),
                "fundamental_fraction": float(res.fundamental_fraction[i, k]),
                "deviation_from_eq9": float(abs(g / gp - 1)),
            }
            for i, a in enumerate(res.amplitudes)
            for k, (w, g, s, gp) in enumerate(
                zip(
                    res.omega,
                    res.response_array()[i],
                    res.response_array("servo")[i],
                    _resp(pm.plant_gp(), res.omega),
                )
            )
        ],
    }
    return metrics


def find_identification(*places):
    """The first of ``places`` (directories of :func:`identify_command`, or
    ``identification.npz`` files) holding a finished identification; None if none does."""
    for place in places:
        if place is None:
            continue
        p = Path(place)
        p = p / IDENTIFICATION_FILE if p.is_dir() or p.suffix != ".npz" else p
        if p.is_file():
            return p
    return None


def _load_identification(identification):
    p = Path(identification)
    if p.is_dir():
        p = p / IDENTIFICATION_FILE
    if not p.exists():
        raise ValueError(f"no identification results at {p}: run identify_command first")
    return IdentificationResult.load_npz(p)


# ------------------------------------------------------------------ Nyquist
def nyquist_command(
    out_dir,
    *,
    identification=None,
    include_ours: bool = False,
    gamma_level: float | None = None,
    identify_dir=None,
    progress=None,
) -> dict:
    """Fig. 19 (Nyquist of L for every family member, full and reduced controller) and
    Fig. 18 (Bode of eq. 15 against eq. 16).

    Parameters
    ----------
    identification : path, optional
        ``identification.npz`` (or the directory of :func:`identify_command`).  Default:
        the first of ``out_dir`` and ``identify_dir`` holding one; if neither does, the
        identification is run (with defaults) into ``identify_dir``, or ``out_dir``.
    include_ours : bool
        Also our synthesized controller and its BST reduction.
    identify_dir : path, optional
        Where :func:`identify_command` writes (``biped-zmp identify --out D``: ``D/identify``).
    progress : callable, optional
        Told which identification is used, or that a sweep starts.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda msg: None)
    if identification is None:
        found = find_identification(out, identify_dir)
        if found is None:
            target = Path(identify_dir) if identify_dir is not None else out
            say(
                f"no identification in {target}: running the identification sweep "
                f"(sec. 7.1) into {target} now; finished points are cached in "
                f"{target / 'points'}"
            )
            identify_command(target, quiet=progress is None)
            found = target / IDENTIFICATION_FILE
        identification = found
    say(f"using the identification in {identification}")
    res = _load_identification(identification)
    controllers = paper_controllers()
    labels = {"eq15": "full controller, eq. 15", "eq16": "reduced controller, eq. 16"}
    info = {}
    if include_ours:
        ours, info = our_controllers(gamma_level=gamma_level)
        controllers.update(ours)
        labels.update(
            {
                "ours_full": f"ours, full (order {info['full_order']})",
                "ours_reduced": f"ours, BST reduced (order {info['reduced_order']})",
            }
        )
    families = {f"A = {a:g} motor rad": res.families[a] for a in res.amplitudes}
    omega_d = np.logspace(-2, 3, 2000)
    gp_d = _resp(pm.plant_gp(), omega_d)
    loops, nominal_loops, member_metrics = {}, {}, {}
    for key, c in controllers.items():
        analysis = member_loop_analysis(families, pm.plant_gp(), c)
        loops[labels[key]] = {m: (d["omega"], d["L"]) for m, d in analysis.items()}
        nominal_loops[labels[key]] = (omega_d, -gp_d * _resp(c, omega_d))
        member_metrics[key] = {
            m: {k: v for k, v in d.items() if k not in ("omega", "L")} for m, d in analysis.items()
        }
    figs = ff.plot_nyquist_families(loops, nominal_loops, out)
    figs += ff.plot_controller_bode(
        {
            "eq. 15 (full, order 9)": controllers["eq15"],
            "eq. 16 (reduced, order 6)": controllers["eq16"],
        },
        out,
    )
    c15 = _resp(controllers["eq15"], np.logspace(-1, 2, 300))
    c16 = _resp(controllers["eq16"], np.logspace(-1, 2, 300))
    ratio = c16 / c15
    metrics = {
        "figures": figs,
        "members": member_metrics,
        "eq15_vs_eq16_0p1_100": {
            "max_gain_difference_dB": float(np.max(np.abs(20 * np.log10(np.abs(ratio))))),
            "median_relative_difference": float(np.median(np.abs(ratio - 1))),
            "max_phase_difference_deg": float(np.max(np.abs(np.degrees(np.angle(ratio))))),
        },
        "ours": info,
    }
    return _write_metrics(out, metrics)


# ------------------------------------------------------------------ synthesis
def synthesize_command(
    out_dir,
    *,
    identification=None,
    gamma_factor: float = chain.GAMMA_MARGIN,
    gamma_level: float | None = None,
    reduced_order: int = chain.REDUCED_ORDER,
    identify_dir=None,
    progress=None,
) -> dict:
    """Our H-infinity design (eq. 14 weights) and the small-gain table.

    Small-gain ``||W_G T||_inf < 1`` with its peak frequency for eqs. 15, 16 and ours (full
    and BST-reduced), against eq. 10 on eq. 9, and, if ``identification`` is given (or
    ``out_dir`` or ``identify_dir`` holds one), against the fitted cover on eq. 9 and on the
    identified nominal.  The defaults are the design the cascade runs as "ours"
    (:func:`biped_zmp.design.chain.design_regulator`).  Writes ``fig18_controller_bode_ours``,
    the two controllers as ``controller_ours_full.json`` and ``controller_ours_reduced.json``
    and ``metrics.json``.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    say = progress or (lambda msg: None)
    t0 = time.perf_counter()
    ours, info = our_controllers(
        gamma_factor=gamma_factor, gamma_level=gamma_level, reduced_order=reduced_order
    )
    controllers = {**paper_controllers(), **ours}
    plants = {"eq9 / W_G eq10": pm.plant_gp()}
    weights = {"eq9 / W_G eq10": pm.uncertainty_weight_wg()}
    if identification is None:
        identification = find_identification(out, identify_dir)
    cover_info = None
    if identification is None:
        say(
            "no identification found: small gain against eq. 10 only (run identify first "
            "for the fitted covers)"
        )
    else:
        say(f"using the identification in {identification}")
        res = _load_identification(identification)
        fit = fit_nominal_model(res)
        cov9 = uncertainty_cover(res.families, pm.plant_gp())
        covf = uncertainty_cover(res.families, fit.model)
        plants["eq9 / W_G cover"] = pm.plant_gp()
        weights["eq9 / W_G cover"] = cov9.weight
        plants["identified nominal / W_G cover"] = fit.model
        weights["identified nominal / W_G cover"] = covf.weight
        cover_info = {
            "cover_eq9": {
                "num": cov9.weight.num[0][0].tolist(),
                "den": cov9.weight.den[0][0].tolist(),
            },
            "cover_fit": {
                "num": covf.weight.num[0][0].tolist(),
                "den": covf.weight.den[0][0].tolist(),
            },
        }
    table = small_gain_table(plants, controllers, weights)
    figs = ff.plot_controller_bode(
        {
            "eq. 15 (full)": controllers["eq15"],
            "eq. 16 (reduced)": controllers["eq16"],
            "ours (full)": controllers["ours_full"],
            "ours (BST reduced)": controllers["ours_reduced"],
        },
        out,
        stem="fig18_controller_bode_ours",
        title="Full against reduced controllers: paper (eqs. 15/16) and ours (cf. Fig. 18)",
    )
    files = {}
    for key, what in (
        ("ours_full", f"full (order {info['full_order']})"),
        ("ours_reduced", f"BST reduced (order {info['reduced_order']})"),
    ):
        files[key] = str(
            write_controller(
                out / f"controller_{key}.json",
                controllers[key],
                description=f"our eq. 14 H-infinity design, {what}, gamma {info['gamma']:.4g}",
            )
        )
    metrics = {
        "figures": figs,
        "design": info,
        "small_gain": [r.to_dict() for r in table],
        "covers": cover_info,
        "controller_files": files,
        "wall_s": time.perf_counter() - t0,
    }
    return _write_metrics(out, metrics)
