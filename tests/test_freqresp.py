"""Whole-grid frequency responses against python-control's one-frequency-at-a-time path, and
the grid peaks and disk margins built on them against python-control's own numbers."""

from __future__ import annotations

import warnings

import control as ct
import numpy as np
import pytest
import scipy.optimize

from biped_zmp.design import chain, freqresp, hinf
from biped_zmp.design.certificates_margins import DISK_GRID_RAD_S, disk_margin_analysis
from biped_zmp.design.robustness import paper_controllers
from biped_zmp.paper import equations as pm


def _maps():
    """The design chain's closed-loop maps for eq. 16 and a near-optimal mixsyn design
    (a controller pole near -4e8 rad/s), each alone and stacked, as mixed_sensitivity_cost
    builds them."""
    g = pm.plant_gpe()
    w = hinf.MixedSensitivityWeights.paper()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        near_optimal = hinf.synthesize(g).controller
    out = []
    for c in (chain.paper_regulator("eq16") * (1.0 / pm.DU_OVER_DE), near_optimal):
        s, t, ks = hinf.closed_loop_maps(g, c)
        maps = [ct.ss(w.w_g) * t, ct.ss(w.w_p) * s, w.w_u * ks]
        out += maps + [hinf._stack_outputs(maps)]
    return out


@pytest.fixture(scope="module")
def maps():
    return _maps()


def _python_control(sys, omega):
    return np.asarray(sys.horner(1j * np.asarray(omega)))


def test_screening_is_within_its_bound_of_python_control(maps):
    np.random.seed(3)  # ct.rss draws from numpy's global generator
    systems = maps + [ct.rss(12, 2, 1, strictly_proper=False) for _ in range(3)]
    for sys in systems:
        poles = np.linalg.eigvals(sys.A)
        omega = hinf.covering_grid(np.logspace(-3, 4, 2000), poles[np.abs(poles) > 0])
        ref = _python_control(sys, omega)
        fast, bound = freqresp.screening_response(sys, omega)
        # tb05ad's algorithm on every frequency at once: python-control's numbers to roundoff
        # of the peak, well inside the bound
        assert np.max(np.abs(fast - ref)) <= 0.1 * bound
        assert bound <= 1e-7 * np.max(np.abs(ref))


def test_stacked_screen_from_the_parts_is_within_its_bound(maps):
    # mixed_sensitivity_cost screens the stacked map by its three maps' responses one above
    # the other: python-control's stacked response to roundoff of the peak, inside the bound.
    for k in range(0, len(maps), 4):
        parts, stack = maps[k : k + 3], maps[k + 3]
        poles = np.linalg.eigvals(stack.A)
        omega = hinf.covering_grid(np.logspace(-3, 4, 2000), poles)
        fast = np.concatenate([freqresp.grid_response(m, omega) for m in parts], axis=0)
        bound = freqresp.screening_bound(fast)
        assert np.max(np.abs(fast - _python_control(stack, omega))) <= 0.1 * bound


def test_the_costs_norms_are_each_maps_own(maps):
    for k in range(0, len(maps), 4):
        parts, stack = maps[k : k + 3], maps[k + 3]
        checks, stacked = hinf._norms_and_stacked_norm(parts, hinf.DEFAULT_GRID_RAD_S)
        assert checks == [hinf.hinf_norm_checked(m) for m in parts]
        assert stacked == hinf.hinf_norm_checked(stack)


def test_laub_points_are_python_controls_bits(maps):
    omega = np.logspace(-3, 4, 500)
    for sys in maps:
        ref = _python_control(sys, omega)
        pick = np.array([0, 7, 250, 499])
        assert np.array_equal(freqresp.laub_points(sys, omega[0], omega[pick]), ref[:, :, pick])


def _grid_peak_python_control(sys, grid):
    """The grid peak from python-control's response of the whole grid."""

    def gain(w):
        resp = np.asarray(np.atleast_1d(sys(1j * np.atleast_1d(w)))).reshape(sys.noutputs, -1)
        return np.sqrt(np.sum(np.abs(resp) ** 2, axis=0))

    mags = gain(grid)
    i = int(np.argmax(mags))
    best, w_best = float(mags[i]), float(grid[i])
    lo, hi = np.log10(grid[max(i - 1, 0)]), np.log10(grid[min(i + 1, len(grid) - 1)])
    res = scipy.optimize.minimize_scalar(
        lambda x: -gain(10.0**x)[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-9}
    )
    if -res.fun > best:
        best, w_best = float(-res.fun), float(10.0**res.x)
    return best, w_best


def test_grid_peak_is_python_controls_to_the_bit(maps):
    for sys in maps:
        poles = np.linalg.eigvals(sys.A)
        grid = hinf.covering_grid(hinf.DEFAULT_GRID_RAD_S, poles)
        assert hinf._grid_peak(sys, grid) == _grid_peak_python_control(sys, grid)


def test_disk_margins_are_python_controls():
    design = chain.design_reduced_regulator()
    for c in (*paper_controllers().values(), design.reduced_unscaled):
        d = disk_margin_analysis(c)
        loop = pm.ERROR_SIGN * (ct.ss(c) * ct.ss(pm.plant_gp()))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            curve = ct.disk_margins(loop, DISK_GRID_RAD_S, skew=0.0, returnall=True)[0]
            dm, dgm_db, dpm = ct.disk_margins(loop, DISK_GRID_RAD_S, skew=0.0)
        m = d["input"]
        # the worst margins to the bit, the curve to roundoff
        assert (m.disk_margin, m.disk_gain_margin_db, m.disk_phase_margin_deg) == (dm, dgm_db, dpm)
        assert m.worst_frequency_rad_s == DISK_GRID_RAD_S[int(np.argmin(curve))]
        rel = np.abs(d["disk_margin_over_frequency"] - curve) / curve
        assert rel.max() <= 1e-12
        lw = _python_control(loop, DISK_GRID_RAD_S).reshape(-1)
        half_gap = np.abs(1.0 / (1.0 + lw) - lw / (1.0 + lw)) / 2.0
        assert m.disk_margin_from_sensitivity == 1.0 / float(np.max(half_gap))
