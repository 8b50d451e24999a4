"""The uncertainty structure of the ZMP loop for mu-analysis (Caballero et al. 2004, sec. 7.2,
eqs. 10-14): W_G's multiplicative complex block (eq. 10), the SMART gain's variation over a
region as a real block (its range from the exact four-bar), and the sampled loop's delay as a
complex block under a frequency weight; plus eq. 13/12's performance channel.

:func:`loop_interconnection` closes any SISO regulator around the scaled plant with these
blocks pulled out (python-control ``interconnect`` on named signals), giving N(s) with inputs
``w_*`` (the perturbations' outputs) and outputs ``z_*`` (their inputs). Readings:
``docs/robustness.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import check_int, check_number, fail

__all__ = [
    "LOOP_DELAY_SAMPLES",
    "loop_delay_s",
    "DelayWeight",
    "delay_weight",
    "SmartGainRange",
    "smart_gain_range",
    "region_distances_motor_rad",
    "Block",
    "UncertaintyStructure",
    "loop_interconnection",
]

#: Delay of the sampled outer loop against the continuous design, in samples: the zero-order
#: hold's half sample, the forward-Euler position integral's half sample (T/(z-1) ~ e^{-sT/2}/s)
#: and the one-sample pipeline (the inner loop reads the set point computed one sample
#: earlier; ``ZmpHinfController``'s timing). The force-sensor filter is eq. 9's own lag, so it
#: is in G_P already and not counted again.
LOOP_DELAY_SAMPLES = 2.0


def loop_delay_s(
    samples: float = LOOP_DELAY_SAMPLES, sample_period_s: float = pm.SAMPLE_PERIOD_S
) -> float:
    """The measurement-to-actuation delay bound [s]: ``samples * sample_period_s``."""
    check_number("delay samples", samples, 0.0, lo_open=True)
    check_number("sample_period_s", sample_period_s, 0.0, lo_open=True, unit="s")
    return float(samples * sample_period_s)


@dataclass(frozen=True)
class DelayWeight:
    """W_d with |W_d(jw)| >= |exp(-jw tau) - 1| for every w and every delay up to tau."""

    delay_s: float
    weight: ct.TransferFunction
    scale: float  # factor applied to 2.1 tau s/(1 + tau s) to make it a cover
    min_ratio: float  # min_w |W_d|/|exp(-jw tau) - 1| on the check grid (>= 1)


def delay_weight(delay_s: float) -> DelayWeight:
    """First-order cover of a delay up to ``delay_s`` as a multiplicative perturbation.

    ``exp(-s tau) = 1 + W_d Delta_d``, |Delta_d| <= 1, with W_d = c 2.1 tau s/(1 + tau s)
    (the usual shape: |W_d| ~ tau w at low frequency, above 2 at high); c >= 1 is raised until
    it bounds ``|exp(-jw tau') - 1| = 2 |sin(w tau'/2)|`` for every tau' <= tau on a dense grid
    (that error grows with tau' below w tau' = pi and never exceeds 2 beyond).
    """
    tau = check_number("delay_s", delay_s, 0.0, lo_open=True, unit="s")
    base = ct.tf([2.1 * tau, 0.0], [tau, 1.0])
    # w tau up to pi (where the error peaks at 2) and beyond, where |W_d| only grows.
    x = np.unique(
        np.concatenate([np.logspace(-4, math.log10(math.pi), 4000), np.logspace(-4, 3, 6000)])
    )
    err = 2.0 * np.abs(np.sin(np.minimum(x, math.pi) / 2.0))
    mag = np.abs(np.asarray(ct.frequency_response(base, x / tau).complex)).reshape(-1)
    scale = max(1.0, float(np.max(err / mag))) * (1.0 + 1e-9)
    weight = ct.tf([2.1 * tau * scale, 0.0], [tau, 1.0], inputs="y0", outputs="z_d", name="W_d")
    return DelayWeight(tau, weight, scale, float(np.min(scale * mag / err)))


def region_distances_motor_rad(
    thresholds_motor_rad, hysteresis_motor_rad, travel_motor_rad: float
) -> list[tuple[float, float]]:
    """Per region, the distances from the trunk centre where its regulator can be active.

    Region i runs from boundary i-1's lower hand-over (t - h/2) to boundary i's upper one
    (t + h/2): the hysteresis keeps a regulator in charge across its band. The innermost
    starts at 0, the outermost ends at the travel limit.
    """
    t = [float(v) for v in thresholds_motor_rad]
    h = [float(v) for v in hysteresis_motor_rad]
    if len(t) != len(h):
        fail("hysteresis_motor_rad", f"{len(t)} widths (one per threshold)", len(h))
    lo = [0.0] + [ti - hi / 2.0 for ti, hi in zip(t, h)]
    hi_ = [ti + hi / 2.0 for ti, hi in zip(t, h)] + [float(travel_motor_rad)]
    return list(zip(lo, hi_))


@dataclass(frozen=True)
class SmartGainRange:
    """The trunk's SMART gain ratio k = (dq/dgamma)/(dq/dgamma at the centre) over a region.

    The plant there is k G_P (to first order, :func:`biped_zmp.design.chain.smart_gain_ratio`).
    As a real block: k = k_mid (1 + radius delta), delta in [-1, 1].
    """

    distance_lo_motor_rad: float
    distance_hi_motor_rad: float
    k_min: float
    k_max: float
    k_design: float  # the ratio the region's regulator was designed for
    design_distance_motor_rad: float

    @property
    def k_mid(self) -> float:
        return 0.5 * (self.k_min + self.k_max)

    @property
    def radius(self) -> float:
        """Relative half-range (k_max - k_min)/(k_max + k_min)."""
        return (self.k_max - self.k_min) / (self.k_max + self.k_min)

    def to_dict(self) -> dict:
        return {
            "distance_motor_rad": [self.distance_lo_motor_rad, self.distance_hi_motor_rad],
            "k_min": self.k_min,
            "k_max": self.k_max,
            "k_mid": self.k_mid,
            "radius": self.radius,
            "k_design": self.k_design,
            "design_distance_motor_rad": self.design_distance_motor_rad,
        }


def smart_gain_range(
    distance_lo_motor_rad: float,
    distance_hi_motor_rad: float,
    design_distance_motor_rad: float = 0.0,
    params: PrototypeParams | None = None,
    n_points: int = 801,
) -> SmartGainRange:
    """Range of the exact four-bar's gain ratio over ``|gamma - gamma_c|`` in [lo, hi], both
    sides of the centre (the linkage is not symmetric), sampled at ``n_points`` per side.

    ``design_distance_motor_rad``: where the region's regulator was designed (its k_design is
    the ratio on the positive side, as :func:`biped_zmp.design.chain.end_regulator` takes it).
    Distances past a toggle are clipped to it: the gain tends to 0 there (tr -> inf, eq. 1).
    """
    p = PrototypeParams() if params is None else params
    lo = check_number("distance_lo_motor_rad", distance_lo_motor_rad, 0.0, unit="motor rad")
    hi = check_number("distance_hi_motor_rad", distance_hi_motor_rad, lo, unit="motor rad")
    n = check_int("n_points", n_points, 2)
    linkage = SmartLinkage(p.trunk_smart)
    centre = p.trunk_smart.motor_angle_centre_rad
    ref = linkage.velocity_ratio(centre)
    d = np.linspace(lo, hi, n)
    g_min, g_max = linkage.toggle_motor_angles
    inset = 1e-6 * (g_max - g_min)  # the toggles themselves are outside the open travel
    ratios = []
    for side in (1.0, -1.0):
        for di in d:
            gamma = min(max(centre + side * di, g_min + inset), g_max - inset)
            ratios.append(linkage.velocity_ratio(gamma) / ref)
    ratios = np.asarray(ratios, float)
    dd = check_number("design_distance_motor_rad", design_distance_motor_rad, 0.0)
    k_design = linkage.velocity_ratio(centre + dd) / ref
    return SmartGainRange(lo, hi, float(ratios.min()), float(ratios.max()), float(k_design), dd)


@dataclass(frozen=True)
class Block:
    """One uncertainty block: ``size`` x ``size`` (performance: ``outputs`` x ``inputs``)."""

    name: str
    kind: str  # "complex", "real" or "full" (the performance block)
    inputs: int = 1  # w channels (what the block drives)
    outputs: int = 1  # z channels (what the block sees)


@dataclass(frozen=True)
class UncertaintyStructure:
    """Which blocks the plant set has, and their weights.

    Plant set: k_mid G_Pe (1 + W_d Delta_d)(1 + r delta_k)(1 + W_G Delta_G), |Delta| <= 1,
    delta_k real, all acting on the ZMP (SISO: the order of the factors does not matter).
    """

    w_g: ct.TransferFunction  # eq. 10 or a cover
    gain: SmartGainRange | None = None
    delay: DelayWeight | None = None
    w_g_name: str = "eq10"
    extra: dict = field(default_factory=dict)

    @property
    def blocks(self) -> list[Block]:
        out = [Block("W_G", "complex")]
        if self.gain is not None and self.gain.radius > 0:
            out.append(Block("smart_gain", "real"))
        if self.delay is not None:
            out.append(Block("delay", "complex"))
        return out

    @property
    def plant_gain(self) -> float:
        """k_mid: the nominal plant's SMART gain ratio (1 without a gain block)."""
        return 1.0 if self.gain is None else self.gain.k_mid

    def to_dict(self) -> dict:
        return {
            "w_g": self.w_g_name,
            "w_g_num": [float(c) for c in np.ravel(self.w_g.num[0][0])],
            "w_g_den": [float(c) for c in np.ravel(self.w_g.den[0][0])],
            "smart_gain": None if self.gain is None else self.gain.to_dict(),
            "delay_s": None if self.delay is None else self.delay.delay_s,
            "delay_weight_scale": None if self.delay is None else self.delay.scale,
            "blocks": [b.name for b in self.blocks],
        }


def loop_interconnection(
    regulator, structure: UncertaintyStructure, *, performance: bool = True, w_u: float = pm.W_U
) -> ct.StateSpace:
    """N(s): the loop with the blocks pulled out, in eq. 11's scaled units.

    Parameters
    ----------
    regulator : LTI
        Unscaled SISO regulator (``zmp_error`` [normalised ZMP, measured minus reference] ->
        ``trunk_motor_angle`` [motor rad]); scaled here by De/Du.
    structure : UncertaintyStructure
    performance : bool
        Also the reference input ``r`` and the outputs ``z_p = W_P e`` (eq. 13) and
        ``z_u = W_u u`` (eq. 12's constant W_u on the scaled motor command).
    w_u : float
        eq. 12's W_u.

    Returns
    -------
    StateSpace
        Inputs ``w_<block>`` in :attr:`UncertaintyStructure.blocks` order (then ``r``),
        outputs ``z_<block>`` likewise (then ``z_p``, ``z_u``).
    """
    c = ct.ss(regulator) * (1.0 / pm.DU_OVER_DE)
    if c.ninputs != 1 or c.noutputs != 1:
        fail("regulator", "a SISO system", f"{c.noutputs}x{c.ninputs}")
    k_mid = structure.plant_gain
    g = ct.ss(k_mid * pm.plant_gpe(), inputs="u", outputs="y0", name="G")
    ctrl = ct.ss(c.A, c.B, c.C, c.D, inputs="e", outputs="u", name="C")
    systems = [g, ctrl]
    names = [b.name for b in structure.blocks]
    chain_in = "y0"
    sums = []
    if "delay" in names:
        systems.append(ct.ss(structure.delay.weight, inputs="y0", outputs="z_delay", name="Wd"))
        sums.append(ct.summing_junction(["y0", "w_delay"], "y1", name="sum_d"))
        chain_in = "y1"
    if "smart_gain" in names:
        r = structure.gain.radius
        systems.append(ct.ss([], [], [], [[r]], inputs=chain_in, outputs="z_smart_gain", name="R"))
        sums.append(ct.summing_junction([chain_in, "w_smart_gain"], "y2", name="sum_k"))
        chain_in = "y2"
    systems.append(ct.ss(structure.w_g, inputs=chain_in, outputs="z_W_G", name="WG"))
    sums.append(ct.summing_junction([chain_in, "w_W_G"], "y", name="sum_g"))
    # e = zmp - zmp_ref (the printed controllers' convention, Caballero et al. 2004, eq. 15).
    sums.append(ct.summing_junction(["y", "-r"], "e", name="err"))
    inputs = [f"w_{n}" for n in names]
    outputs = [f"z_{n}" for n in names]
    if performance:
        systems.append(ct.ss(pm.performance_weight_wp_printed(), inputs="e", outputs="z_p"))
        systems.append(ct.ss([], [], [], [[w_u]], inputs="u", outputs="z_u", name="Wu"))
        inputs.append("r")
        outputs += ["z_p", "z_u"]
    else:
        inputs.append("r")  # kept so that the summing junction's input exists; dropped below
    n = ct.interconnect(
        systems + sums, inputs=inputs, outputs=outputs, name="N", check_unused=False
    )
    if not performance:
        n = n[:, : len(names)]
    return n
