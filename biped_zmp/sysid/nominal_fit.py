"""The nominal model from identified families, eq. 9's procedure (Caballero et al. 2004,
sec. 7.1, eq. 9).

The rigid-body numerator ``c3 s^2 - c0`` by weighted least squares on 0.1-30 rad/s
(:func:`fit_rigid_numerator`), the lag's group delay, and four poles: eq. 9's own by default
(:func:`fit_nominal_model`), or a Levy/Sanathanan-Koerner fit (:func:`fit_denominator`). What
the fit gives on the simulated prototype: ``docs/identification.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control as ct
import numpy as np

from biped_zmp.design.frd import frd_response, make_frd
from biped_zmp.paper import equations as pm
from biped_zmp.sysid.sine_sweep import IdentificationResult
from biped_zmp.util.validation import fail

__all__ = [
    "average_family",
    "RigidFit",
    "fit_rigid_numerator",
    "fit_lag_group_delay",
    "fit_denominator",
    "NominalFit",
    "fit_nominal_model",
]


def average_family(families, omega=None) -> ct.FrequencyResponseData:
    """Complex mean over the family members (same grid required)."""
    items = list(families.values()) if isinstance(families, dict) else list(families)
    if not items:
        raise ValueError("average_family: empty family")
    w0, r0 = frd_response(items[0])
    acc = np.zeros_like(r0)
    for f in items:
        w, r = frd_response(f)
        if w.shape != w0.shape or not np.allclose(w, w0, rtol=1e-12):
            raise ValueError("average_family: family members on different frequency grids")
        acc = acc + r
    return make_frd(acc / len(items), w0, name="G_mean")


def _pooled(data, omega=None, quality=None, servo_tolerance: float = 0.02):
    """(omega, response, quality) pooled over all members.

    ``data``: an :class:`IdentificationResult` (quality from its points, below), an FRD, a
    dict/list of FRDs, or a complex array with ``omega``.  For an IdentificationResult the
    quality of a point is its fundamental fraction where the measured trunk motor followed
    its set point within ``servo_tolerance`` (``|servo - 1|``, complex), and 0 elsewhere:
    points where the amplifier saturated (the inner loop fell behind) say nothing about the
    plant's rigid response.  Otherwise quality is ``quality`` or 1.
    """
    if isinstance(data, IdentificationResult):
        g = data.response_array("families")
        sv = data.response_array("servo")
        w = np.tile(data.omega, (g.shape[0], 1))
        q = data.fundamental_fraction * (np.abs(sv - 1.0) <= servo_tolerance)
        return w.ravel(), g.ravel(), q.ravel().astype(float)
    if isinstance(data, ct.FrequencyResponseData):
        w, g = frd_response(data)
    elif isinstance(data, dict) or (
        isinstance(data, (list, tuple)) and data and isinstance(data[0], ct.FrequencyResponseData)
    ):
        items = list(data.values()) if isinstance(data, dict) else list(data)
        if not items:
            raise ValueError("empty family")
        ws, rs = zip(*(frd_response(f) for f in items))
        w, g = np.concatenate(ws), np.concatenate(rs)
    else:
        if omega is None:
            raise ValueError("omega is required with array data")
        w = np.asarray(omega, float).reshape(-1)
        g = np.asarray(data, complex).reshape(-1)
    if w.shape != g.shape:
        raise ValueError(f"{w.size} frequencies for {g.size} responses")
    q = np.ones(w.size) if quality is None else np.asarray(quality, float).reshape(-1)
    if q.shape != w.shape:
        raise ValueError("quality does not match the data")
    return w, g, q


@dataclass(frozen=True)
class RigidFit:
    """Rigid-body model ``c3 s^2 - c0`` in DC-normalised form (numerator / den(0)).

    ``G(s) ~ (c3n s^2 - c0n) H(s)`` with a unity-DC-gain lag H (eq. 9: c3n = 7.1/1.185e6,
    c0n = 144.1/1.185e6 = -G(0)).  The right-half-plane zero is ``sqrt(c0/c3)`` [rad/s].
    """

    c3_normalised: float  # [normalised ZMP per motor rad per (rad/s)^2]
    c0_normalised: float  # [normalised ZMP per motor rad]
    band_rad_s: tuple
    n_points: int  # points with nonzero weight
    weighted_rms_relative_error: float

    @property
    def rhp_zero_rad_s(self) -> float:
        return math.sqrt(self.c0_normalised / self.c3_normalised)


def fit_rigid_numerator(
    data,
    omega=None,
    *,
    band_rad_s=(0.1, 30.0),
    weights=None,
    quality=None,
    servo_tolerance: float = 0.02,
    rigid_corner_rad_s: float | None = 4 * math.pi,
    lag=None,
) -> RigidFit:
    """Weighted least squares of the rigid-body model ``c3 s^2 - c0`` (sec. 7.1).

    On s = jw the rigid model is real, ``-(c3 w^2 + c0)``: its phase is constant (180 deg)
    and only the magnitude carries (c3, c0).  The fit is therefore the linear least squares
    of ``c3 w^2 + c0 = |G(jw)|`` over the band with weights

        ``q_k / |G_k| / (1 + (w_k / rigid_corner)^4)``

    (relative error; ``q_k`` the point's quality, see :func:`_pooled`; a roll-off above the
    corner, default 2 Hz, where the paper's data left the rigid model).  ``weights``
    overrides all of it.  Exact data of any ``c3 s^2 - c0`` (or with a lag of unit
    magnitude) are recovered exactly.

    Parameters
    ----------
    data : IdentificationResult, FRD, dict/list of FRD (pooled), or complex array with omega
    band_rad_s : (float, float)
    weights : array, optional
        Per-point weights, same length as the pooled data.
    quality : array, optional
        Per-point quality for FRD/array data (an IdentificationResult supplies its own).
    servo_tolerance : float
        See :func:`_pooled`.
    rigid_corner_rad_s : float or None
        None: no roll-off.
    lag : LTI, optional
        A unity-DC-gain lag H already decided on (e.g. eq. 9's four poles): the data are
        divided by |H(jw)| first, so that ``(c3 s^2 - c0) H`` is what is fitted.
    """
    w, g, q = _pooled(data, omega, quality, servo_tolerance)
    if lag is not None:
        g = g / np.abs(np.asarray(ct.frequency_response(lag, w).complex).reshape(-1))
    if w.size == 0 or not (np.all(np.isfinite(w)) and np.all(np.isfinite(g))):
        raise ValueError("fit_rigid_numerator: data must be non-empty and finite")
    if weights is None:
        wt = q / np.maximum(np.abs(g), 1e-300)
        if rigid_corner_rad_s is not None:
            wt = wt / (1.0 + (w / rigid_corner_rad_s) ** 4)
    else:
        wt = np.asarray(weights, float).reshape(-1)
        if wt.size != w.size:
            raise ValueError("fit_rigid_numerator: weights do not match the data")
    m = (w >= band_rad_s[0] * (1 - 1e-12)) & (w <= band_rad_s[1] * (1 + 1e-12)) & (wt > 0)
    if m.sum() < 2:
        raise ValueError(
            f"fit_rigid_numerator: {m.sum()} usable points in the band "
            f"{band_rad_s}, need at least 2"
        )
    w, mag, wt = w[m], np.abs(g[m]), wt[m]
    X = np.column_stack([w**2, np.ones_like(w)]) * wt[:, None]
    coef, *_ = np.linalg.lstsq(X, mag * wt, rcond=None)
    c3, c0 = float(coef[0]), float(coef[1])
    if not (c3 > 0 and c0 > 0):
        raise ValueError(
            f"fit_rigid_numerator: fitted c3 = {c3:.3g}, c0 = {c0:.3g} are not "
            "both positive: the data do not look like c3 s^2 - c0"
        )
    rel = (c3 * w**2 + c0 - mag) / mag
    rms = float(np.sqrt(np.sum((wt * mag * rel) ** 2) / np.sum((wt * mag) ** 2)))
    return RigidFit(c3, c0, tuple(band_rad_s), int(w.size), rms)


def fit_lag_group_delay(
    data,
    rigid: RigidFit,
    omega=None,
    *,
    band_rad_s=(0.1, 4 * math.pi),
    quality=None,
    servo_tolerance: float = 0.02,
    with_offset: bool = True,
) -> float:
    """Low-frequency group delay b1 = a1/a0 [s] of the lag ``H = G / (c3n s^2 - c0n)``.

    For H = a0/D(s), ``angle H(jw) = -b1 w + O(w^3)``; least squares of the phase on
    ``(w, w^3)`` and, with ``with_offset``, a constant (the prototype's small-amplitude data
    carry a frequency-independent phase offset of a few degrees at low frequency: the
    ankle's inner loop lets the ankle move by a fixed ~0.7 motor rad in response to the
    trunk's reaction, a hysteresis-like effect), over the band, quality-weighted.
    Eq. 9: 93908/1.185e6 = 0.0792 s.  This is the one property of the four poles that data
    below ~10 rad/s determine well.
    """
    w, g, q = _pooled(data, omega, quality, servo_tolerance)
    m = (w >= band_rad_s[0] * (1 - 1e-12)) & (w <= band_rad_s[1] * (1 + 1e-12)) & (q > 0)
    if m.sum() < 2:
        raise ValueError("fit_lag_group_delay: fewer than 2 usable points in the band")
    w, g, q = w[m], g[m], q[m]
    n_rigid = rigid.c3_normalised * (1j * w) ** 2 - rigid.c0_normalised
    ph = np.angle(g / n_rigid)  # within +-pi: the lag is below 90 deg in this band
    cols = [w, w**3] + ([np.ones_like(w)] if with_offset else [])
    X = np.column_stack(cols) * q[:, None]
    coef, *_ = np.linalg.lstsq(X, ph * q, rcond=None)
    return float(-coef[0])


def fit_denominator(
    data,
    rigid: RigidFit,
    omega=None,
    *,
    order: int = 4,
    band_rad_s=(0.1, 30.0),
    quality=None,
    servo_tolerance: float = 0.02,
    iterations: int = 10,
) -> np.ndarray:
    """Monic denominator of ``G = (c3n s^2 - c0n) a0 / D(s)`` fitted to the lag ``H = G / N``.

    Linear least squares on ``D(jw)/a0 = 1/H(jw)`` (Levy), then Sanathanan-Koerner
    iterations (weights ``1/|D_prev(jw)|``), quality-weighted.  Returns the monic
    coefficients, highest power first.  Exact data of a rigid numerator over a 4th-order
    lag are recovered exactly; on the prototype's data the fit is ill-conditioned (below
    ~10 rad/s the lag is almost a pure group delay and the trunk's structural mode sits at
    26.6 rad/s), so :func:`fit_nominal_model` keeps eq. 9's poles by default.
    """
    w, g, q = _pooled(data, omega, quality, servo_tolerance)
    m = (w >= band_rad_s[0] * (1 - 1e-12)) & (w <= band_rad_s[1] * (1 + 1e-12)) & (q > 0)
    w, g, q = w[m], g[m], q[m]
    if w.size < order:
        raise ValueError(f"fit_denominator: {w.size} points for order {order}")
    s = 1j * w
    n_rigid = rigid.c3_normalised * s**2 - rigid.c0_normalised
    h_inv = n_rigid / g  # = D(s)/a0
    sk = np.ones(w.size)
    b = None
    for _ in range(max(1, iterations)):
        # unknowns b1..b_order: D/a0 = 1 + b1 s + ... + b_order s^order
        X = np.column_stack([s**k for k in range(1, order + 1)]) * (q * sk)[:, None]
        rhs = (h_inv - 1.0) * q * sk
        b, *_ = np.linalg.lstsq(
            np.vstack([X.real, X.imag]), np.concatenate([rhs.real, rhs.imag]), rcond=None
        )
        d_fit = 1.0 + sum(b[k - 1] * s**k for k in range(1, order + 1))
        sk = 1.0 / np.maximum(np.abs(d_fit), 1e-12)
    a0 = 1.0 / b[-1]
    return np.concatenate([[1.0], b[-2::-1] * a0, [a0]])  # s^n + ... + a0


@dataclass
class NominalFit:
    """Nominal model from identified data (eq. 9's procedure), compared with eq. 9."""

    rigid: RigidFit
    numerator: np.ndarray  # (c3, 0, -c0), highest power first, on the denominator's a0
    denominator: np.ndarray  # monic, order 4
    model: ct.TransferFunction
    denominator_source: str  # "eq9" or "fitted"
    lag_group_delay_s: float  # a1/a0 of the data's lag (fit_lag_group_delay)
    fitted_denominator: np.ndarray | None = None  # Levy/SK four poles, for information
    rigid_without_lag: RigidFit | None = None  # the paper's literal first step

    @property
    def c3(self) -> float:
        return float(self.numerator[0])

    @property
    def c0(self) -> float:
        return float(-self.numerator[-1])

    @property
    def rhp_zero_rad_s(self) -> float:
        return self.rigid.rhp_zero_rad_s

    def comparison_with_eq9(self) -> dict:
        """Coefficient-by-coefficient comparison with eq. 9 (relative differences)."""
        eq9_num = np.array(pm.G_P_NUM)
        eq9_den = np.array(pm.G_P_DEN)
        out = {
            "c3": {"fit": self.c3, "eq9": eq9_num[0]},
            "c0": {"fit": self.c0, "eq9": -eq9_num[-1]},
            "c3/a0": {"fit": self.rigid.c3_normalised, "eq9": eq9_num[0] / eq9_den[-1]},
            "c0/a0 (= -DC gain)": {
                "fit": self.rigid.c0_normalised,
                "eq9": -eq9_num[-1] / eq9_den[-1],
            },
            "rhp_zero_rad_s": {
                "fit": self.rhp_zero_rad_s,
                "eq9": math.sqrt(-eq9_num[-1] / eq9_num[0]),
            },
            "a1/a0 (lag group delay, s)": {
                "fit": self.lag_group_delay_s,
                "eq9": eq9_den[-2] / eq9_den[-1],
            },
        }
        for k, name in enumerate(("a3 (s^3)", "a2 (s^2)", "a1 (s^1)", "a0 (s^0)")):
            out[name] = {
                "fit": float(self.denominator[k + 1]),
                "eq9": float(eq9_den[k + 1]),
                "source": self.denominator_source,
            }
        for v in out.values():
            f, e = np.asarray(v["fit"], float), np.asarray(v["eq9"], float)
            v["relative_difference"] = ((f - e) / e).tolist()
        if self.rigid_without_lag is not None:
            r = self.rigid_without_lag
            out["rigid fit before the poles (c3/a0, c0/a0, zero)"] = {
                "fit": [r.c3_normalised, r.c0_normalised, r.rhp_zero_rad_s],
                "eq9": [
                    eq9_num[0] / eq9_den[-1],
                    -eq9_num[-1] / eq9_den[-1],
                    math.sqrt(-eq9_num[-1] / eq9_num[0]),
                ],
            }
        if self.fitted_denominator is not None:
            poles = np.sort_complex(np.roots(self.fitted_denominator))
            out["levy_fit_denominator"] = {
                "coefficients": self.fitted_denominator.tolist(),
                "poles": [[p.real, p.imag] for p in poles],
                "stable": bool(np.all(poles.real < 0)),
            }
        out["poles_eq9"] = [[p.real, p.imag] for p in np.sort_complex(np.roots(eq9_den))]
        return out


def fit_nominal_model(
    data,
    omega=None,
    *,
    band_rad_s=(0.1, 30.0),
    rigid_corner_rad_s: float | None = 4 * math.pi,
    denominator: str = "eq9",
    denominator_band_rad_s=(0.1, 4 * math.pi),
    denominator_order: int = 4,
    quality=None,
    servo_tolerance: float = 0.02,
) -> NominalFit:
    """Eq. 9's procedure: rigid numerator by weighted LS, then four poles.

    Parameters
    ----------
    data : IdentificationResult (preferred: its per-point quality is used), FRD(s), arrays
    denominator : {"eq9", "fit"}
        ``"eq9"`` (default): the paper's four poles "added far from the origin", eq. 9's
        denominator; the rigid numerator is then refitted on them (the data divided by the
        poles' |a0/D(jw)|), c3 = c3n a0, c0 = c0n a0.  The first, pole-free fit is kept in
        :attr:`NominalFit.rigid_without_lag`.
        ``"fit"``: the Levy/SK fit of :func:`fit_denominator` over
        ``denominator_band_rad_s`` (ill-conditioned on the prototype's data; see there).
        Either way the Levy fit (of ``denominator_order``) and the lag's group delay (over
        the band up to 4 pi rad/s; nan with fewer than 2 points there) are reported.
    quality : array, optional
        Per-point weights for FRD data, in the pooled order (members, then frequencies):
        e.g. :meth:`biped_zmp.sysid.frd_csv.MeasuredPoint.fit_quality`, the weights this
        function gives an IdentificationResult's points, read back from its CSV.
    """
    kw = dict(quality=quality, servo_tolerance=servo_tolerance)
    fit_kw = dict(band_rad_s=band_rad_s, rigid_corner_rad_s=rigid_corner_rad_s, **kw)
    rigid0 = fit_rigid_numerator(data, omega, **fit_kw)
    lag_band = (band_rad_s[0], min(band_rad_s[1], 4 * math.pi))
    try:
        b1 = fit_lag_group_delay(data, rigid0, omega, band_rad_s=lag_band, **kw)
    except ValueError:  # fewer than 2 points in the low band: the delay is only reported
        b1 = math.nan
    try:
        levy = fit_denominator(
            data,
            rigid0,
            omega,
            order=denominator_order,
            band_rad_s=denominator_band_rad_s,
            **kw,
        )
    except (ValueError, np.linalg.LinAlgError):
        levy = None
    if denominator == "fit":
        if levy is None:
            raise ValueError("fit_nominal_model: too few points to fit the denominator")
        den, src = levy, "fitted"
    elif denominator == "eq9":
        den, src = np.array(pm.G_P_DEN, float), "eq9"
    else:
        fail("denominator", "'eq9' or 'fit'", denominator)
    a0 = den[-1]
    # With the poles decided, refit the numerator on them (|data| / |a0 / D|).
    if np.all(np.real(np.roots(den)) < 0):
        rigid = fit_rigid_numerator(data, omega, lag=ct.tf([a0], den), **fit_kw)
    else:
        rigid = rigid0
    num = np.array([rigid.c3_normalised * a0, 0.0, -rigid.c0_normalised * a0])
    model = ct.tf(num, den, inputs="trunk_motor_angle", outputs="zmp", name="G_P_identified")
    return NominalFit(
        rigid=rigid,
        numerator=num,
        denominator=den,
        model=model,
        denominator_source=src,
        lag_group_delay_s=b1,
        fitted_denominator=levy,
        rigid_without_lag=rigid0,
    )
