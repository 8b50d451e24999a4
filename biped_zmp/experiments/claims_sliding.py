"""E1.sliding (Caballero et al. 2004, sec. 8.1, Fig. 22): the quasi-sliding band's attraction
judged against the same runs without the sliding-mode law's switching term (k_s = 0, sec. 6,
eq. 6), on every event window of every case, on the runs whose amplifier follows the law."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.experiments import metrics as M
from biped_zmp.experiments.catalog import NO_SWITCHING_LOOP
from biped_zmp.experiments.results import Claim, Evidence, Value
from biped_zmp.paper.equations import SAMPLE_PERIOD_S

__all__ = [
    "INSIDE_SPREAD",
    "EXIT_SPREAD_SAMPLES",
    "RAIL_MAJORITY",
    "WindowStats",
    "window_stats",
    "sliding_row",
    "sliding_claim",
]

#: What roundoff alone moves between two runs of the same law on one event window: over a
#: roundoff ensemble of E1 (three kernel runs, initial ankle angles 1e-12 motor rad apart;
#: docs/experiments.md) the fraction of a window's samples inside the band moved by up to
#: 1.0 point and its longest exit by up to two 0.9 ms samples, with and without k_s.  A gain
#: of the law over its counterfactual counts only above these: more than 1 point inside, or
#: a longest exit shorter by more than two samples.
INSIDE_SPREAD = 0.01
EXIT_SPREAD_SAMPLES = 2
#: A window whose amplifier sits at its voltage rail on more than this fraction of the
#: samples is untested: the rail, not the law's U (eq. 4), sets the voltage more often than
#: not, so what holds phi in the band is a relay, whatever the law's terms.
RAIL_MAJORITY = 0.5

_JOINTS = ("ankle", "trunk")
_EVENT = {"load_placed": "placed", "load_removed": "removed"}


@dataclass(frozen=True)
class WindowStats:
    """One joint's sliding variable over one event window of one run."""

    inside_fraction: float  # of the samples with |phi| <= s_a
    longest_exit_s: float  # the longest run of samples outside the band
    rail_fraction: float  # of the samples with the amplifier at its voltage rail


def window_stats(log, window_s, s_a, voltage_limit_V: float) -> tuple[WindowStats, ...]:
    """Per joint (ankle, trunk): :class:`WindowStats` of ``log`` over ``window_s``."""
    t = np.asarray(log.t)
    t0, t1 = window_s
    exits = M.sliding_band_exits(t, np.asarray(log["sliding_variables"]), s_a, t0, t1)
    volts = np.asarray(log["motor_voltage_V"])
    return tuple(
        WindowStats(
            1.0 - ex["fraction_outside"],
            ex["longest_exit_s"],
            M.fraction_at_rail(t, volts[i], voltage_limit_V, t_start=t0, t_end=t1),
        )
        for i, ex in enumerate(exits)
    )


def _gains(law: WindowStats, cf: WindowStats) -> tuple[float, int]:
    """The law's gain over its counterfactual: points inside, samples off the return."""
    samples = round((cf.longest_exit_s - law.longest_exit_s) / SAMPLE_PERIOD_S)
    return law.inside_fraction - cf.inside_fraction, samples


def _attracts(law: WindowStats, cf: WindowStats) -> bool:
    inside, samples = _gains(law, cf)
    return inside > INSIDE_SPREAD or samples > EXIT_SPREAD_SAMPLES


def sliding_row(case: str, item: str, law: WindowStats, cf: WindowStats, voltage_V: float):
    """One event window and joint: the law against k_s = 0; untested at the rail
    (:data:`RAIL_MAJORITY`), else it meets when the law keeps more inside or returns faster
    than the counterfactual by more than roundoff's spread."""
    inside, samples = _gains(law, cf)
    # Steps coarser than a roundoff ensemble moves one window's statistics (1.0 point
    # inside, 1.8 ms of exit, 1.3 points at the rail): a row prints at most two neighbours.
    values = (
        Value("inside the band", law.inside_fraction, "%", step=2),
        Value("inside, k_s = 0", cf.inside_fraction, "%", step=2),
        Value("longest exit", 1e3 * law.longest_exit_s, "ms", step=5),
        Value("longest exit, k_s = 0", 1e3 * cf.longest_exit_s, "ms", step=5),
        Value("at the voltage rail", law.rail_fraction, "%", step=5),
    )
    if law.rail_fraction > RAIL_MAJORITY:
        why = (
            f"untested: amplifier at its {voltage_V:g} V rail on {values[4].number()} of the "
            "window's samples"
        )
        return Evidence(case, item, values, None, why, "untested")
    ok = _attracts(law, cf)
    why = (
        ""
        if ok
        else f"k_s = 0 keeps {values[1].number()} inside ({100 * inside:+.1f} points) and "
        f"returns {samples} samples later or sooner: within roundoff's "
        f"{100 * INSIDE_SPREAD:.1f} points / {EXIT_SPREAD_SAMPLES} samples"
    )
    return Evidence(case, item, values, ok, why)


_PAPER_WORDS = (
    '"the attraction effect exerted by the quasi-sliding planes, phi_1 = lambda_1 e_1 + '
    "e_1_dot = 0 and phi_2 = lambda_2 e_2 + e_2_dot = 0, on the system states is noticeable. "
    "Also, Figure 22 serves to illustrate that, in the presence of a large disturbance, one "
    'of the states escapes from the quasi-sliding region, but it returns very quickly" '
    "(sec. 8.1, Fig. 22)"
)


def sliding_claim(
    sset, metrics, runs, voltage_V: float, gains: SlidingModeGains | None = None
) -> Claim:
    """E1.sliding on every step event window (``metrics``: case -> CaseMetrics) of every
    case of ``sset`` (``runs``: (case, loop) -> RunRecord, its closed loop and
    :data:`NO_SWITCHING_LOOP`)."""
    g = SlidingModeGains() if gains is None else gains
    rows, pairs = [], []
    for case in sset.cases:
        law_log = runs[(case.name, "closed")].log
        cf_log = runs[(case.name, NO_SWITCHING_LOOP)].log
        for ev in metrics[case.name].closed.steps:
            law = window_stats(law_log, ev.window_s, g.s_a, voltage_V)
            cf = window_stats(cf_log, ev.window_s, g.s_a, voltage_V)
            event = _EVENT.get(ev.kind, ev.kind)
            for joint, a, b in zip(_JOINTS, law, cf):
                rows.append(sliding_row(case.name, f"{event}, {joint}", a, b, voltage_V))
                pairs.append((a, b))
    judged = [r for r in rows if r.ok is not None]
    untested = [r for r in rows if r.status == "untested"]
    inside_lo = min((_gains(a, b)[0] for a, b in pairs), default=None)
    inside_hi = max((_gains(a, b)[0] for a, b in pairs), default=None)
    exit_gain = max((_gains(a, b)[1] for a, b in pairs), default=None)
    rail = min((a.rail_fraction for a, _ in pairs), default=None)
    anyway = all(_attracts(a, b) for a, b in pairs)
    if not rows:
        verdict, fail_text = "untested", "no event window"
    elif not judged:
        verdict = "untested"
        fail_text = (
            f"on every event window the amplifier is at its {voltage_V:g} V rail on more than "
            f"{100 * RAIL_MAJORITY:.0f} % of the samples: the rail, not eq. 4's law, sets the "
            "voltage (judged anyway against k_s = 0 it would "
            + ("pass" if anyway else "fail")
            + ")"
        )
    else:
        verdict, fail_text = all(r.ok for r in judged), ""
    linear_V_s = g.linear_speed_gain_V_s_per_rad()
    switching_V = tuple(e * k for e, k in zip(g.e_rk, g.k_s))
    return Claim(
        id="E1.sliding",
        claim="the sliding-mode law attracts the joint errors to the quasi-sliding band "
        "|phi_i| <= s_a and returns an escaped state quickly, visibly more than the same "
        "runs without its switching term (k_s = 0), on every event window",
        paper_words=_PAPER_WORDS,
        paper_value="errors attracted, quick return",
        reading="Counterfactual: every E1 case also runs with k_s = 0 (eq. 6's switching "
        "term removed, E_RK k_l phi kept). On each event window (the mass placed, the mass "
        "removed; the 2 kg cases are the paper's large disturbance) and joint, the law "
        "attracts when it keeps more samples inside s_a than the counterfactual by more than "
        f"{100 * INSIDE_SPREAD:.1f} points, or ends its longest exit at least "
        f"{EXIT_SPREAD_SAMPLES + 1} controller samples sooner: the spreads a roundoff "
        "ensemble measured for these statistics. A window whose amplifier is at its "
        f"{voltage_V:g} V rail on more than {100 * RAIL_MAJORITY:.0f} % of the samples is "
        "untested: there the rail sets the voltage more often than the law (eq. 4) does.",
        values=(
            Value("event windows judged", len(judged), digits=2),
            Value("of", len(rows), digits=2),
            Value("untested at the rail", len(untested), digits=2),
            Value("attracted beyond k_s = 0", sum(r.ok is True for r in judged), digits=2),
            # Coarser than the roundoff ensemble's spread of the chatter statistics.
            Value(
                "the switching term moves the fraction inside by",
                inside_lo,
                "%",
                step=1,
                rounding="down",
                signed=True,
            ),
            Value("to", inside_hi, "%", step=1, rounding="up", signed=True),
            Value(
                "and shortens the longest exit by at most",
                None if exit_gain is None else 1e3 * SAMPLE_PERIOD_S * exit_gain,
                "ms",
                step=5,
                rounding="up",
            ),
            Value(
                f"amplifier at its {voltage_V:g} V rail on more than",
                rail,
                "%",
                step=25,
                rounding="down",
            ),
        ),
        evidence=tuple(rows),
        verdict=verdict,
        figures=("fig22_phase_portraits",),
        notes=(
            f"inside the band the law's gain on phi is E_RK (k_l + k_s / s_a) = "
            f"{linear_V_s[0]:.2f} / {linear_V_s[1]:.2f} V s/rad, at the {voltage_V:g} V rail "
            f"from |phi| = {voltage_V / linear_V_s[0]:.1f} / {voltage_V / linear_V_s[1]:.1f} "
            f"motor rad/s, against s_a = {g.s_a[0]:g} / {g.s_a[1]:g}; the switching term's "
            f"amplitude E_RK k_s is {switching_V[0]:.1f} / {switching_V[1]:.1f} V: the "
            "sampled loop chatters between the rails and the band holds by that chatter "
            "(docs/inner_loop.md)",
        ),
        cases=tuple(c.name for c in sset.cases),
        fail_text=fail_text,
    )
