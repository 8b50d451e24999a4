"""A campaign's summary beside the frequency-domain prediction: per scenario the fraction
stable, falls, numerical failures and the distributions of settling time and margin
(:func:`summarize`; its histograms are drawn by :mod:`biped_zmp.report.campaign_figures`), and the small-gain test of eq. 10
(Caballero et al. 2004, sec. 7, eqs. 9, 10 and 16) with a per-sample index
(:func:`small_gain_prediction`, :func:`trunk_zmp_model`).
"""

from __future__ import annotations

from pathlib import Path

import control as ct
import numpy as np

from biped_zmp.design.robustness import paper_controllers, small_gain_test
from biped_zmp.experiments.campaign_results import read_results
from biped_zmp.experiments.campaign_sampling import (
    SCENARIO_ALIASES,
    CampaignSpec,
    sample_prototypes,
)
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.paper import equations as pm
from biped_zmp.paper.equations import G_P_DEN
from biped_zmp.util.jsonio import to_jsonable, write_json

__all__ = ["trunk_zmp_model", "small_gain_prediction", "summarize"]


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
    p = PrototypeParams() if params is None else params
    g = p.gravity_m_per_s2
    m2, lc2, I2 = p.trunk.mass_kg, p.trunk.com_distance_m, p.trunk.inertia_about_com_kg_m2
    k, c = p.trunk_compliance.stiffness_N_m_per_rad, p.trunk_compliance.damping_N_m_s_per_rad
    J2 = I2 + m2 * lc2**2
    lk = SmartLinkage(p.trunk_smart)
    dq = lk.velocity_ratio(p.trunk_smart.motor_angle_centre_rad)
    h = p.foot.ankle_height_m + p.leg.length_m + lc2 + I2 / (m2 * lc2)
    gain = -dq * m2 * lc2 / p.total_mass_kg / (0.5 * p.foot.length_m)
    den = np.asarray(G_P_DEN, float)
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

    return {
        "test": test.to_dict(),
        "nominal_index": index(None),
        "index": [index(p) for p in prototypes],
    }


def _quantiles(values) -> dict:
    v = np.asarray([x for x in values if x is not None], float)
    if v.size == 0:
        return {"n": 0}
    q = np.quantile(v, [0.05, 0.25, 0.5, 0.75, 0.95])
    return {
        "n": int(v.size),
        "min": float(v.min()),
        "p05": float(q[0]),
        "p25": float(q[1]),
        "median": float(q[2]),
        "p75": float(q[3]),
        "p95": float(q[4]),
        "max": float(v.max()),
        "mean": float(v.mean()),
    }


def summarize(results_path, out_dir=None, *, small_gain: bool = True) -> dict:
    """Summary of a results file: per scenario the fraction stable, falls, numerical
    failures and the distributions of settling time and margin, beside the small-gain
    prediction.  With ``out_dir``: writes ``campaign_summary.json`` there (the histograms:
    :func:`biped_zmp.report.campaign_figures.summarize_with_figure`).
    """
    header, runs = read_results(results_path)
    if header is None:
        raise ValueError(
            f"results file {str(results_path)!r} has no campaign header; allowed "
            "range: a file written by run_campaign"
        )
    spec = CampaignSpec.from_dict(header["spec"])
    summary = {
        "results_path": str(results_path),
        "fingerprint": header.get("fingerprint"),
        "spec": spec.to_dict(),
        "scenarios": {},
    }
    for scen in spec.scenarios:
        recs = [runs[(scen, i)] for i in range(spec.n_samples) if (scen, i) in runs]
        m = [r["metrics"] for r in recs]
        n = len(recs)
        settled = [x.get("settling_time_s") for x in m]
        falls = [r for r in recs if r["outcome"]["status"] == "tipped"]
        s = {
            "label": SCENARIO_ALIASES.get(scen, scen),
            "n_runs": n,
            "n_expected": spec.n_samples,
            "n_stable": int(sum(bool(x.get("stable")) for x in m)),
            "fraction_stable": (sum(bool(x.get("stable")) for x in m) / n) if n else None,
            "falls": len(falls),
            "fall_causes": {
                c: sum(r["outcome"]["cause"] == c for r in falls)
                for c in ("toe_edge", "heel_edge", "lift_off")
            },
            "fall_times_s": _quantiles([r["outcome"]["time_s"] for r in falls]),
            "numerical_failures": int(
                sum(r["outcome"]["status"] == "numerical_failure" for r in recs)
            ),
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
            "test": sg["test"],
            "nominal_index": sg["nominal_index"],
            "index": _quantiles(sg["index"]),
            "fraction_index_below_1": float(np.mean(np.asarray(sg["index"]) < 1.0))
            if sg["index"]
            else None,
        }
        for scen in spec.scenarios:
            pred = [i for i in ids if (scen, i) in runs and idx[i] < 1.0]
            summary["scenarios"][scen]["stable_among_predicted"] = (
                sum(bool(runs[(scen, i)]["metrics"].get("stable")) for i in pred) / len(pred)
                if pred
                else None
            )
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "campaign_summary.json", summary)
    return to_jsonable(summary)
