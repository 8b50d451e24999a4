"""Uncertainty cover W_G (Caballero et al. 2004, sec. 7.1, eq. 10, Fig. 15)."""

import math

import control as ct
import numpy as np
import pytest

from biped_zmp.design.uncertainty import (
    CoverInputError,
    bound_ratio,
    fit_magnitude_weight,
    relative_deviations,
    uncertainty_cover,
)
from biped_zmp.paper import equations as pm
from biped_zmp.sysid.identification import make_frd

OMEGA = np.logspace(-1, math.log10(30), 20)


def _resp(sys, w):
    return np.asarray(ct.frequency_response(sys, w).complex).reshape(-1)


def _synthetic_family():
    """Eq. 9 with a lightly damped structural mode, a gain error and a delay: three members."""
    gp = pm.plant_gp()
    members = {}
    for k, (gain, wn, zeta, delay) in enumerate(
        ((1.1, 26.0, 0.08, 0.0), (0.85, 24.0, 0.12, 0.01), (1.3, 28.0, 0.06, 0.02))
    ):
        mode = ct.tf([wn**2], [1, 2 * zeta * wn, wn**2])
        g = _resp(gain * gp * mode, OMEGA) * np.exp(-1j * OMEGA * delay)
        members[f"m{k}"] = make_frd(g, OMEGA, name=f"m{k}")
    return members


def test_cover_bounds_every_grid_frequency_stable_minimum_phase():
    fam = _synthetic_family()
    cover = uncertainty_cover(fam, pm.plant_gp(), order=4)
    w = cover.weight
    assert cover.covers()
    assert np.all(cover.weight_magnitude >= cover.bound)
    assert np.all(bound_ratio(w, OMEGA, cover.bound) >= 1.0)
    assert np.all(np.real(w.poles()) < 0)
    assert np.all(np.real(w.zeros()) < 0)
    assert len(w.poles()) == 4
    # Not wildly conservative: within a factor 3 of the envelope everywhere on the grid.
    assert np.max(cover.weight_magnitude / cover.bound) < 3.0
    # Each member's deviation is covered.
    _, dev = relative_deviations(fam, pm.plant_gp())
    assert np.all(dev <= cover.weight_magnitude[None, :])


def test_cover_of_eq10_magnitude_is_close_to_eq10():
    """Asked to cover |W_G eq. 10| itself, the fit returns (nearly) eq. 10's magnitude."""
    mag = np.abs(_resp(pm.uncertainty_weight_wg(), OMEGA))
    w, info = fit_magnitude_weight(OMEGA, mag, 4)
    ratio = bound_ratio(w, OMEGA, mag)
    assert ratio.min() >= 1.0
    assert ratio.max() < 1.25, ratio
    assert info["stable"] and info["minimum_phase"]


def test_cover_accepts_pairs_and_a_nominal_frd():
    fam = _synthetic_family()
    pairs = [
        (OMEGA, np.asarray(f.frdata if hasattr(f, "frdata") else f.fresp).reshape(-1))
        for f in fam.values()
    ]
    nominal = make_frd(_resp(pm.plant_gp(), OMEGA), OMEGA)
    c1 = uncertainty_cover(pairs, nominal)
    c2 = uncertainty_cover(fam, pm.plant_gp())
    np.testing.assert_allclose(c1.bound, c2.bound, rtol=1e-12)


@pytest.mark.parametrize(
    "case, match",
    [
        ("empty", "empty"),
        ("empty_dict", "empty"),
        ("grids", "different frequency grid"),
        ("nan", "non-finite"),
        ("inf", "non-finite"),
        ("nominal_grid", "different frequency grid"),
        ("order", "order"),
        ("not_frd", "must be"),
    ],
)
def test_cover_rejects_inconsistent_input(case, match):
    fam = list(_synthetic_family().values())
    nominal = pm.plant_gp()
    order = 4
    if case == "empty":
        fam = []
    elif case == "empty_dict":
        fam = {}
    elif case == "grids":
        fam[1] = make_frd(_resp(nominal, OMEGA * 1.01), OMEGA * 1.01)
    elif case in ("nan", "inf"):
        g = _resp(nominal, OMEGA)
        g[5] = np.nan if case == "nan" else np.inf
        fam[0] = make_frd(g, OMEGA)
    elif case == "nominal_grid":
        nominal = make_frd(_resp(nominal, OMEGA[:-1]), OMEGA[:-1])
    elif case == "order":
        order = 25
    elif case == "not_frd":
        fam = [np.ones(3)]
    with pytest.raises(CoverInputError, match=match):
        uncertainty_cover(fam, nominal, order=order)
    assert issubclass(CoverInputError, ValueError)


def test_fit_rejects_bad_bounds():
    with pytest.raises(CoverInputError):
        fit_magnitude_weight(OMEGA, np.zeros_like(OMEGA))
    with pytest.raises(CoverInputError):
        fit_magnitude_weight(OMEGA[::-1], np.ones_like(OMEGA))
    with pytest.raises(CoverInputError):
        fit_magnitude_weight(OMEGA, np.ones(3))


def test_cover_compare_reports_eq10():
    cover = uncertainty_cover(_synthetic_family(), pm.plant_gp())
    cmp = cover.compare()
    assert cmp["other_dc_gain"] == pytest.approx(1441.0 / 2401.0)
    assert cmp["other_hf_gain"] == pytest.approx(14.8)
    assert cmp["cover_min_ratio_to_data"] >= 1.0
