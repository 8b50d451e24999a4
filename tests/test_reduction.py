"""Tests for biped_zmp.design.reduction (balanced stochastic truncation).

Reference data:

* SLICOT AB09HD example: repository SLICOT/SLICOT-Reference, files
  ``examples/AB09HD.dat`` (program data) and ``doc/AB09HD.html`` (sections
  "Program Data" and "Program Results"; results printed with 4 decimals).
* Paper controllers: Caballero et al. 2004, sec. 7.2, eq. 15 (9th order) and
  eq. 16 (6th order, obtained in the paper by stochastic balanced truncation).

Run ``pytest -s tests/test_reduction.py`` to see the printed summaries.
"""

import dataclasses

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose
from roots import assert_same_roots

from biped_zmp.design.reduction import StochasticTruncationResult, stochastic_balanced_truncation

# ---------------------------------------------------------------------------
# Reference data
# ---------------------------------------------------------------------------

# SLICOT/SLICOT-Reference examples/AB09HD.dat: N=7, M=2, P=3, ALPHA=0.0, BETA=1.0,
# TOL1=0.1, TOL2=0.0, DICO='C', JOB='F' (balancing-free square root), EQUIL='N',
# ORDSEL='A' (order chosen as the number of HSVs > TOL1 = 0.1 -> NR = 5).
AB09HD_A = np.array(
    [
        [-0.04165, 0.0000, 4.9200, -4.9200, 0.0000, 0.0000, 0.0000],
        [-5.2100, -12.500, 0.0000, 0.0000, 0.0000, 0.0000, 0.0000],
        [0.0000, 3.3300, -3.3300, 0.0000, 0.0000, 0.0000, 0.0000],
        [0.5450, 0.0000, 0.0000, 0.0000, -0.5450, 0.0000, 0.0000],
        [0.0000, 0.0000, 0.0000, 4.9200, -0.04165, 0.0000, 4.9200],
        [0.0000, 0.0000, 0.0000, 0.0000, -5.2100, -12.500, 0.0000],
        [0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 3.3300, -3.3300],
    ]
)
AB09HD_B = np.array(
    [
        [0.0, 0.0],
        [12.5, 0.0],
        [0.0, 0.0],
        [0.0, 0.0],
        [0.0, 0.0],
        [0.0, 12.5],
        [0.0, 0.0],
    ]
)
AB09HD_C = np.array(
    [
        [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
    ]
)
AB09HD_D = np.zeros((3, 2))
AB09HD_ALPHA = 0.0
AB09HD_BETA = 1.0
AB09HD_NR = 5
# SLICOT/SLICOT-Reference doc/AB09HD.html, "Program Results".
AB09HD_HSV = np.array([0.8803, 0.8506, 0.8038, 0.4494, 0.3973, 0.0214, 0.0209])
AB09HD_AR = np.array(
    [
        [1.2729, 0.0000, 6.5947, 0.0000, -3.4229],
        [0.0000, 0.8169, 0.0000, 2.4821, 0.0000],
        [-2.9889, 0.0000, -2.9028, 0.0000, -0.3692],
        [0.0000, -3.3921, 0.0000, -3.1126, 0.0000],
        [-1.4767, 0.0000, -2.0339, 0.0000, -0.6107],
    ]
)
AB09HD_BR = np.array(
    [
        [0.1331, -0.1331],
        [-0.0862, -0.0862],
        [-2.6777, 2.6777],
        [-3.5767, -3.5767],
        [-2.3033, 2.3033],
    ]
)
AB09HD_CR = np.array(
    [
        [-0.6907, -0.6882, 0.0779, 0.0958, -0.0038],
        [0.0676, 0.0000, 0.6532, 0.0000, -0.7522],
        [0.6907, -0.6882, -0.0779, 0.0958, 0.0038],
    ]
)
AB09HD_DR = np.zeros((3, 2))

# Caballero et al. 2004, sec. 7.2, eq. 15: 9th-order H-infinity controller.
EQ15_GAIN = -4.015
EQ15_ZEROS = [-8.35, -6.47 + 2.68j, -6.47 - 2.68j, -2.68 + 6.47j, -2.68 - 6.47j, -23.2, 13.0, -47.9]
EQ15_POLES = [
    -0.02,
    -3.8 + 1.1j,
    -3.8 - 1.1j,
    -1.6 + 4.0j,
    -1.6 - 4.0j,
    -6.6 + 4.6j,
    -6.6 - 4.6j,
    -101 + 101j,
    -101 - 101j,
]
# Caballero et al. 2004, sec. 7.2, eq. 16: C_red = K_red N_red / (s D_red), 6th order.
EQ16_GAIN = -4.015
EQ16_ZEROS = [-2.98 + 6.24j, -2.98 - 6.24j, -30.0, 13.0, -42.4]
EQ16_POLES = [0.0, -2.94, -1.47 + 3.96j, -1.47 - 3.96j, -100.3 + 100.3j, -100.3 - 100.3j]


def eq15():
    """Eq. 15, gain read as the coefficient of the monic zero/pole form (see test)."""
    return ct.zpk(EQ15_ZEROS, EQ15_POLES, EQ15_GAIN, inputs="e", outputs="u")


def eq16():
    return ct.zpk(EQ16_ZEROS, EQ16_POLES, EQ16_GAIN, inputs="e", outputs="u")


def freqresp(sys, w):
    """Complex frequency response, shape (p, m, len(w))."""
    return np.asarray(sys(1j * np.asarray(w))).reshape(sys.noutputs, sys.ninputs, len(w))


def siso(sys, w):
    return freqresp(sys, w)[0, 0]


def db(x):
    return 20.0 * np.log10(np.abs(x))


def nearest_match(computed, reference):
    """For each reference root, |nearest computed root - reference root|."""
    computed = np.asarray(computed)
    return np.array([np.min(np.abs(computed - r)) for r in reference])


W_DENSE = np.logspace(-2, 3, 2000)  # 0.01 .. 1000 rad/s (paper Bode range)
BAND = (W_DENSE >= 0.1) & (W_DENSE <= 30)  # band where the controller acts (paper Fig. 18)


# ---------------------------------------------------------------------------
# 1. SLICOT AB09HD worked example
# ---------------------------------------------------------------------------


def test_slicot_ab09hd_example():
    sys = ct.ss(AB09HD_A, AB09HD_B, AB09HD_C, AB09HD_D)
    res = stochastic_balanced_truncation(sys, AB09HD_NR, alpha=AB09HD_ALPHA, beta=AB09HD_BETA)
    assert isinstance(res, StochasticTruncationResult)
    assert res.order == AB09HD_NR and res.reduced.nstates == AB09HD_NR
    assert res.n_unreduced == 0 and res.beta == AB09HD_BETA

    # HSVs printed with 4 decimals.
    assert_allclose(res.hankel_singular_values, AB09HD_HSV, atol=5.1e-5, rtol=0)
    # ORDSEL='A', TOL1=0.1 in the example picks the HSVs > 0.1: that is NR = 5.
    assert np.sum(res.hankel_singular_values > 0.1) == AB09HD_NR
    # The a-priori bound from the two truncated HSVs.
    s = res.hankel_singular_values[AB09HD_NR:]
    assert_allclose(res.error_bound, np.prod((1 + s) / (1 - s)) - 1, rtol=1e-12)

    # JOB='F' (balancing-free) gives another state basis than our square-root
    # balanced one, so compare invariants: eigenvalues and transfer function.
    ref = ct.ss(AB09HD_AR, AB09HD_BR, AB09HD_CR, AB09HD_DR)
    ev = np.linalg.eigvals(res.reduced.A)
    ev_ref = np.linalg.eigvals(AB09HD_AR)
    assert_same_roots(ev, ev_ref, atol=2e-4)  # printed matrices rounded to 1e-4
    w = np.logspace(-2, 2, 200)
    Gr = freqresp(res.reduced, w)
    Gref = freqresp(ref, w)
    # Tolerance: perturbing the printed entries by +-5e-5 (their rounding) moves
    # the reference response by up to ~6e-4 near the lightly damped pair
    # -0.456 +- 3.128j (|G| ~ 2); the observed difference is 4.7e-4.
    assert_allclose(Gr, Gref, atol=1e-3, rtol=0)
    assert_allclose(res.reduced.D, AB09HD_DR, atol=0)


# ---------------------------------------------------------------------------
# 2. A-priori relative error bound on a dense grid
# ---------------------------------------------------------------------------


def _random_roots(rng, n, lo=0.1, hi=30.0, sign=-1.0):
    """n roots: complex pairs and reals with |Re| in [lo, hi] (left half plane)."""
    roots = []
    while len(roots) < n:
        if n - len(roots) >= 2 and rng.random() < 0.5:
            re = -np.exp(rng.uniform(np.log(lo), np.log(hi)))
            im = abs(re) * rng.uniform(0.2, 3.0)
            roots += [re + 1j * im, re - 1j * im]
        else:
            roots.append(sign * np.exp(rng.uniform(np.log(lo), np.log(hi))))
    return roots


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_relative_error_bound_random_minimum_phase_siso(seed):
    rng = np.random.default_rng(seed)
    n = 8
    poles = _random_roots(rng, n)
    zeros = _random_roots(rng, n)  # minimum phase, biproper (D != 0)
    gain = rng.uniform(0.5, 5.0) * rng.choice([-1, 1])
    sys = ct.ss(ct.zpk(zeros, poles, gain))
    w = np.logspace(-3, 4, 2000)
    G = siso(sys, w)
    for order in (2, 4, 6):
        res = stochastic_balanced_truncation(sys, order)
        assert res.beta == 0.0  # D nonsingular: pure relative-error BST
        assert np.all(np.diff(res.hankel_singular_values) <= 1e-12)
        assert np.all((res.hankel_singular_values >= 0) & (res.hankel_singular_values <= 1))
        rel = np.max(np.abs((G - siso(res.reduced, w)) / G))
        assert rel <= res.error_bound * (1 + 1e-6) + 1e-12, (order, rel, res.error_bound)


def test_relative_error_bound_random_minimum_phase_mimo():
    rng = np.random.default_rng(7)
    n, m = 6, 2
    # Stable A, and C = D K with A - B K stable, so that the zeros
    # eig(A - B D^{-1} C) = eig(A - B K) are stable (minimum phase).
    while True:
        A = rng.standard_normal((n, n)) - 4.0 * np.eye(n)
        B = rng.standard_normal((n, m))
        K = rng.standard_normal((m, n))
        if np.all(np.linalg.eigvals(A).real < -0.1) and np.all(
            np.linalg.eigvals(A - B @ K).real < -0.1
        ):
            break
    D = np.eye(m) + 0.3 * rng.standard_normal((m, m))
    sys = ct.ss(A, B, D @ K, D)
    w = np.logspace(-3, 3, 2000)
    G = freqresp(sys, w)
    for order in (2, 4):
        res = stochastic_balanced_truncation(sys, order)
        Gr = freqresp(res.reduced, w)
        rel = max(
            np.linalg.norm(np.linalg.solve(G[:, :, k], G[:, :, k] - Gr[:, :, k]), 2)
            for k in range(len(w))
        )
        assert rel <= res.error_bound * (1 + 1e-6) + 1e-12, (order, rel, res.error_bound)


def test_relative_error_bound_non_minimum_phase_siso():
    # The bound also holds pointwise on the jw-axis (L-infinity) for a NMP G.
    sys = ct.ss(
        ct.zpk(
            [5.0, -1.0, -3.0 + 4.0j, -3.0 - 4.0j, -20.0],
            [-0.5, -2.0, -1.0 + 6.0j, -1.0 - 6.0j, -8.0],
            2.0,
        )
    )
    res = stochastic_balanced_truncation(sys, 3)
    assert_allclose(res.hankel_singular_values[0], 1.0, atol=1e-9)  # RHP zero -> HSV 1
    z = res.reduced.zeros()
    assert np.min(np.abs(z - 5.0)) < 0.05 * 5.0  # the RHP zero is kept (approximately)
    w = np.logspace(-3, 4, 2000)
    G = siso(sys, w)
    rel = np.max(np.abs((G - siso(res.reduced, w)) / G))
    assert rel <= res.error_bound * (1 + 1e-6)


def test_error_bound_paper_controller():
    sys = eq15()
    G = siso(sys, W_DENSE)

    # (a) factor out the near-integrator (-0.02): pure relative-error BST of the
    #     biproper rest, so the bound is a true relative error bound for eq. 15.
    res = stochastic_balanced_truncation(sys, 6, alpha=-0.1, marginal="factor")
    assert res.beta == 0.0
    rel = np.max(np.abs((G - siso(res.reduced, W_DENSE)) / G))
    print(f"\n[eq.15 -> 6, factor] max relative error {rel:.5f} <= bound {res.error_bound:.5f}")
    assert rel <= res.error_bound * (1 + 1e-6)

    # (b) default: -0.02 treated as stable, strictly proper -> beta > 0; the
    #     bound is on |G - Gr| / sqrt(|G|^2 + beta^2).
    res = stochastic_balanced_truncation(sys, 6)
    assert res.beta > 0 and res.n_unreduced == 0
    Gr = siso(res.reduced, W_DENSE)
    weighted = np.max(np.abs(G - Gr) / np.sqrt(np.abs(G) ** 2 + res.beta**2))
    rel = np.max(np.abs((G - Gr) / G))
    print(
        f"[eq.15 -> 6, default beta={res.beta:.3g}] weighted error {weighted:.5f} <= bound "
        f"{res.error_bound:.5f}; plain relative error {rel:.5f}"
    )
    assert weighted <= res.error_bound * (1 + 1e-6)

    # (c) additive split of -0.02 (bstmr-like): bound relative to the stable part G1.
    res = stochastic_balanced_truncation(sys, 6, alpha=-0.1)
    assert res.n_unreduced == 1 and res.beta > 0
    p0 = -0.02
    residue = (
        EQ15_GAIN
        * np.prod([p0 - z for z in EQ15_ZEROS])
        / np.prod([p0 - p for p in EQ15_POLES if p != p0])
    )
    G1 = G - residue.real / (1j * W_DENSE - p0)
    Gr = siso(res.reduced, W_DENSE)
    weighted = np.max(np.abs(G - Gr) / np.sqrt(np.abs(G1) ** 2 + res.beta**2))
    rel = np.max(np.abs((G - Gr) / G))
    print(
        f"[eq.15 -> 6, split beta={res.beta:.3g}] weighted (G1) error {weighted:.5f} <= bound "
        f"{res.error_bound:.5f}; plain relative error {rel:.5f}"
    )
    assert weighted <= res.error_bound * (1 + 1e-6)


# ---------------------------------------------------------------------------
# 3. Paper: eq. 15 -> 6th order, compared with eq. 16
# ---------------------------------------------------------------------------


def test_gain_reading_of_eq15_and_eq16():
    """K_c multiplies the monic zero/pole form (= high-frequency gain lim s C(s)).

    With this reading eq. 15 and eq. 16 agree over 0.1-30 rad/s as the paper's
    Fig. 18 says; reading K_c as a DC gain (N(0) = D(0) = 1 normalisation) of
    both instead does not.
    """
    f15 = siso(eq15(), W_DENSE)
    f16 = siso(eq16(), W_DENSE)
    monic_band = np.max(np.abs(db(f15) - db(f16))[BAND])
    z15, p15 = np.array(EQ15_ZEROS), np.array(EQ15_POLES)
    z16, p16 = np.array(EQ16_ZEROS), np.array(EQ16_POLES[1:])
    dc15 = ct.zpk(z15, p15, EQ15_GAIN * np.real(np.prod(-p15) / np.prod(-z15)))
    dc16 = ct.zpk(z16, EQ16_POLES, EQ16_GAIN * np.real(np.prod(-p16) / np.prod(-z16)))
    dc_band = np.max(np.abs(db(siso(dc15, W_DENSE)) - db(siso(dc16, W_DENSE)))[BAND])
    print(
        f"\n[gain reading] monic: eq15 vs eq16 max |dB diff| 0.1-30 rad/s = {monic_band:.3f} dB; "
        f"DC-normalised: {dc_band:.1f} dB"
    )
    assert monic_band < 0.4  # measured 0.35 dB
    assert dc_band > 20.0  # measured ~34 dB: the DC reading is inconsistent


def _summary(label, red, f15, f16):
    z = np.sort_complex(red.zeros())
    p = np.sort_complex(red.poles())
    fr = siso(red, W_DENSE)
    d15 = np.abs(db(fr) - db(f15))
    d16 = np.abs(db(fr) - db(f16))
    print(f"\n[{label}]")
    print("  poles:", np.array2string(p, precision=3, max_line_width=200))
    print("  zeros:", np.array2string(z, precision=3, max_line_width=200))
    print(
        f"  max |dB diff| vs eq.15: 0.01-1000 rad/s {d15.max():.3f}, 0.1-30 rad/s {d15[BAND].max():.3f}"
    )
    print(
        f"  max |dB diff| vs eq.16: 0.01-1000 rad/s {d16.max():.3f}, 0.1-30 rad/s {d16[BAND].max():.3f}"
    )
    return p, z, d15, d16


def test_paper_eq15_to_eq16():
    f15 = siso(eq15(), W_DENSE)
    f16 = siso(eq16(), W_DENSE)
    d_printed = np.abs(db(f15) - db(f16))
    print(
        f"\n[printed eq.16 vs eq.15] max |dB diff| 0.01-1000 {d_printed.max():.3f}, "
        f"0.1-30 {d_printed[BAND].max():.3f}"
    )

    # Variant A: factor out the near-integrator pole -0.02 (K N / ((s+0.02) D)),
    # pure BST of the biproper 8th-order K N / D down to 5 states.
    resA = stochastic_balanced_truncation(eq15(), 6, alpha=-0.1, marginal="factor")
    print(
        "\nHSV (phase matrix of K N/D, factor):",
        np.array2string(resA.hankel_singular_values, precision=6),
        f"bound(6) = {resA.error_bound:.5f}",
    )
    pA, zA, d15A, d16A = _summary("A: factor (alpha=-0.1), pole -0.02 kept", resA.reduced, f15, f16)
    # Same, with the kept pole -0.02 replaced by an exact integrator, as in eq. 16.
    tfA = ct.tf(resA.reduced)
    numA, denA = np.ravel(tfA.num[0][0]), np.ravel(tfA.den[0][0])
    den_rest, rem = np.polydiv(denA, [1.0, 0.02])
    assert np.max(np.abs(rem)) < 1e-8 * np.max(np.abs(denA))  # -0.02 is an exact pole
    zpkA = ct.tf(numA, np.polymul(den_rest, [1.0, 0.0]))
    # gain check: the high-frequency gain lim s C(s) is preserved (D of K N / D is kept)
    assert_allclose(np.real(1e6j * siso(resA.reduced, [1e6])[0]), EQ15_GAIN, rtol=1e-3)
    pA0, zA0, d15A0, d16A0 = _summary("A0: factor, -0.02 -> 0 (eq. 16 form)", zpkA, f15, f16)

    # Variant B: default (no split; -0.02 reduced with the rest; beta > 0).
    resB = stochastic_balanced_truncation(eq15(), 6)
    print(
        "\nHSV (default, beta=%.4g):" % resB.beta,
        np.array2string(resB.hankel_singular_values, precision=6),
        f"bound(6) = {resB.error_bound:.5f}",
    )
    pB, zB, d15B, d16B = _summary("B: default (no split, beta>0)", resB.reduced, f15, f16)

    # Variant C: additive split of -0.02 (bstmr-like), beta > 0.
    resC = stochastic_balanced_truncation(eq15(), 6, alpha=-0.1)
    print(
        "\nHSV (split stable part, beta=%.4g):" % resC.beta,
        np.array2string(resC.hankel_singular_values, precision=6),
        f"bound(6) = {resC.error_bound:.5f}",
    )
    pC, zC, d15C, d16C = _summary("C: additive split (alpha=-0.1)", resC.reduced, f15, f16)

    # -- what holds -----------------------------------------------------------
    # Every variant reproduces eq. 15 closely over the band where the controller acts.
    for d in (d15A, d15B, d15C):
        assert d[BAND].max() < 0.3  # measured 0.13 / 0.13 / 0.23 dB
    # Factor variant: close to eq. 15 over the whole 0.01-1000 rad/s range ...
    assert d15A.max() < 0.2  # measured 0.13 dB
    # ... and its poles/zeros are those of eq. 16 within ~2 % (pole -0.02 vs 0 aside).
    ref_p = [pp for pp in EQ16_POLES if pp != 0.0]
    assert np.all(nearest_match(pA, ref_p) <= 0.02 * np.abs(ref_p) + 0.01)
    assert np.all(nearest_match(zA, EQ16_ZEROS) <= 0.02 * np.abs(EQ16_ZEROS) + 0.01)
    assert np.min(np.abs(pA + 0.02)) < 1e-9
    # With -0.02 -> 0 it matches the printed eq. 16 over the whole range.
    assert d16A0.max() < 0.3  # measured 0.24 dB
    # The RHP zero +13 is preserved by every variant.
    for z in (zA, zB, zC):
        assert np.min(np.abs(z - 13.0)) < 0.05


# ---------------------------------------------------------------------------
# Signal names, result object
# ---------------------------------------------------------------------------


def test_signal_names_and_result_frozen():
    sys = ct.ss(eq15())
    res = stochastic_balanced_truncation(sys, 6, alpha=-0.1, marginal="factor")
    assert res.reduced.input_labels == ["e"] and res.reduced.output_labels == ["u"]
    assert res.reduced.nstates == 6 and res.order == 6 and res.n_unreduced == 1
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.order = 3
    # Transfer functions are accepted too.
    res_tf = stochastic_balanced_truncation(eq15(), 6, alpha=-0.1, marginal="factor")
    assert_allclose(siso(res_tf.reduced, W_DENSE), siso(res.reduced, W_DENSE), rtol=1e-8)


def test_unstable_part_is_kept():
    # Unstable pole +1 and an exact integrator are split off and kept exactly.
    sys = ct.ss(ct.zpk([-3.0, -5.0, -7.0, -9.0, -11.0], [1.0, 0.0, -2.0, -4.0, -6.0, -8.0], 3.0))
    res = stochastic_balanced_truncation(sys, 4)
    assert res.n_unreduced == 2
    p = res.reduced.poles()
    assert np.min(np.abs(p - 1.0)) < 1e-10 and np.min(np.abs(p)) < 1e-10


def test_tiny_gain_high_relative_degree():
    # All-pole, relative degree 6, gain 1e-10: default beta; the gain
    # normalisation inside keeps the Riccati equation well scaled.
    sys = ct.ss(ct.zpk([], [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0], 1e-10))
    res = stochastic_balanced_truncation(sys, 3)
    assert res.beta > 0
    w = np.logspace(-3, 3, 2000)
    G, Gr = siso(sys, w), siso(res.reduced, w)
    weighted = np.max(np.abs(G - Gr) / np.sqrt(np.abs(G) ** 2 + res.beta**2))
    assert weighted <= res.error_bound * (1 + 1e-6)


# ---------------------------------------------------------------------------
# 4. Bad inputs
# ---------------------------------------------------------------------------


@pytest.fixture
def stable4():
    return ct.ss(ct.zpk([-1.5, -2.5, -3.5, -4.5], [-1.0, -2.0, -3.0, -4.0], 2.0))


@pytest.mark.parametrize("order", [2.5, "2", True, None])
def test_order_not_integer(stable4, order):
    with pytest.raises(ValueError, match=r"order must be an integer in \[1, 3\]"):
        stochastic_balanced_truncation(stable4, order)


@pytest.mark.parametrize("order", [0, -1, 4, 5])
def test_order_out_of_range(stable4, order):
    with pytest.raises(ValueError, match=r"order must be an integer in \[1, 3\]"):
        stochastic_balanced_truncation(stable4, order)


def test_numpy_integer_order_accepted(stable4):
    assert stochastic_balanced_truncation(stable4, np.int64(2)).order == 2


def test_order_below_unstable_part():
    sys = ct.ss(ct.zpk([-3.0, -5.0, -7.0, -9.0], [1.0, 2.0, -2.0, -4.0, -6.0], 1.0))
    with pytest.raises(ValueError, match=r"order must be an integer in \[2, 4\].*2 poles"):
        stochastic_balanced_truncation(sys, 1)


def test_fully_unstable_no_split_possible():
    sys = ct.ss(ct.zpk([-1.0], [1.0, 2.0, 0.0], 1.0))
    with pytest.raises(ValueError, match="no poles with real part < alpha"):
        stochastic_balanced_truncation(sys, 2)


def test_non_square():
    sys = ct.ss(AB09HD_A, AB09HD_B, AB09HD_C, AB09HD_D)
    with pytest.raises(ValueError, match=r"sys must be square .*3 outputs x 2 inputs"):
        stochastic_balanced_truncation(sys, 5)


@pytest.mark.parametrize("name", ["A", "B", "C", "D"])
def test_nan_entries(stable4, name):
    mats = {k: np.array(getattr(stable4, k), dtype=float) for k in "ABCD"}
    mats[name][0, 0] = np.nan
    sys = ct.ss(mats["A"], mats["B"], mats["C"], mats["D"])
    with pytest.raises(ValueError, match=f"sys.{name} contains NaN"):
        stochastic_balanced_truncation(sys, 2)


def test_discrete_time(stable4):
    sysd = ct.c2d(stable4, 0.01)
    with pytest.raises(ValueError, match="continuous-time"):
        stochastic_balanced_truncation(sysd, 2)


def test_bad_type():
    with pytest.raises(ValueError, match="control.StateSpace or control.TransferFunction"):
        stochastic_balanced_truncation(np.eye(3), 2)


@pytest.mark.parametrize("beta", [-1.0, np.nan, "x"])
def test_bad_beta(stable4, beta):
    with pytest.raises(ValueError, match="beta must be a finite real number >= 0"):
        stochastic_balanced_truncation(stable4, 2, beta=beta)


@pytest.mark.parametrize("alpha", [0.5, np.inf])
def test_bad_alpha(stable4, alpha):
    with pytest.raises(ValueError, match="alpha must be a finite real number <= 0"):
        stochastic_balanced_truncation(stable4, 2, alpha=alpha)


def test_bad_marginal(stable4):
    with pytest.raises(ValueError, match="marginal must be one of"):
        stochastic_balanced_truncation(stable4, 2, marginal="keep")


def test_beta_zero_with_strictly_proper():
    with pytest.raises(ValueError, match="beta=0 .* needs a nonsingular D"):
        stochastic_balanced_truncation(eq15(), 6, beta=0.0)


def test_factor_needs_siso():
    sys = ct.ss(np.diag([0.0, -1.0, -2.0]), np.eye(3)[:, :2], np.eye(3)[:2], np.zeros((2, 2)))
    with pytest.raises(ValueError, match="marginal='factor' needs a SISO system"):
        stochastic_balanced_truncation(sys, 2, marginal="factor")


def test_factor_needs_relative_degree():
    sys = ct.ss(ct.zpk([-3.0, -5.0], [0.0, -2.0, -4.0], 1.0))  # relative degree 1, 2 kept poles
    with pytest.raises(ValueError, match="needs relative degree >= 2"):
        stochastic_balanced_truncation(sys, 2, alpha=-3.0, marginal="factor")


def test_cannot_truncate_rhp_zeros():
    sys = ct.ss(ct.zpk([2.0, 3.0, -5.0, -7.0], [-1.0, -2.0, -4.0, -6.0], 1.0))  # 2 RHP zeros
    with pytest.raises(ValueError, match=r"order=1 too small.*2 phase-matrix Hankel singular"):
        stochastic_balanced_truncation(sys, 1)


def test_order_above_minimal_order():
    # Non-minimal: the modes -3 and -4 are uncontrollable, minimal order 2; a
    # random similarity hides the structure (this used to upset the Riccati solver).
    A = np.diag([-1.0, -2.0, -3.0, -4.0])
    B = np.array([[1.0], [1.0], [0.0], [0.0]])
    C = np.ones((1, 4))
    T = np.random.default_rng(3).standard_normal((4, 4))
    sys = ct.ss(np.linalg.solve(T, A @ T), np.linalg.solve(T, B), C @ T, [[1.0]])
    res = stochastic_balanced_truncation(sys, 2)
    assert res.hankel_singular_values[2] < 1e-12
    with pytest.raises(ValueError, match=r"order=3 exceeds the minimal order.*\[1, 2\]"):
        stochastic_balanced_truncation(sys, 3)


def test_ill_conditioned_spectral_factorization_raises():
    # Slow lightly damped zeros at |s| ~ 0.2 next to poles at |s| ~ 300: the
    # Hamiltonian eigenvalues near 0 are computed inaccurately; without the
    # checks this returned HSVs and a bound violated by a factor 3.
    sys = ct.ss(
        ct.zpk(
            [-0.322, -14.18, -0.0646 + 0.1747j, -0.0646 - 0.1747j, -5.82],
            [-33.56 + 62.28j, -33.56 - 62.28j, -105.4 + 277.5j, -105.4 - 277.5j, -1.025],
            6.55,
        )
    )
    with pytest.raises(ValueError, match="Riccati|spectral factorization"):
        stochastic_balanced_truncation(sys, 3)
