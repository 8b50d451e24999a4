"""The report's figures: what each shows, the paper's figure, what to look for, and where
the report puts it.

:func:`caption_for` maps a figure's file stem (``fig21_load_steps``) to a
:class:`FigureCaption`; a stem it does not know gets a caption made from its name, so a new
figure still reads sensibly in ``report.html`` and ``report.md``.  :func:`report_figures`
finds the figures of a reproduction folder.  Figure numbers are those of Caballero et al. 2004.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

#: Folders of a reproduction that hold no report figures (run caches, animation pages).
_SKIP_DIRS = {"animations", "experiments", "points", "runs"}
#: Image files of a reproduction folder that are not figures.
_SKIP_NAMES = re.compile(r"^(cascade|report|screenshot)", re.I)
_SUFFIXES = (".svg", ".png", ".jpg", ".jpeg", ".gif")

__all__ = [
    "FigureCaption",
    "CAPTIONS",
    "ReportFigure",
    "caption_for",
    "section_of",
    "report_figures",
]


@dataclass(frozen=True)
class FigureCaption:
    """One figure's caption."""

    title: str  # a few words, the figure's name in the report
    shows: str  # what is plotted
    look_for: str = ""  # what to read off it
    paper: str = ""  # the paper's figure, "Fig. 21" ("" when the paper has none)
    section: str = "other"  # where the report puts it: an experiment name, "identify", ...
    diagnostic: bool = False  # a check of the method rather than a result: shown folded

    def text(self) -> str:
        """The caption as one paragraph of plain text."""
        head = self.title + (f" (cf. Caballero et al. 2004, {self.paper})" if self.paper else "")
        parts = [head + ".", self.shows.rstrip(".") + "."]
        if self.look_for:
            parts.append("Look for: " + self.look_for.rstrip(".") + ".")
        return " ".join(parts)


CAPTIONS: dict[str, FigureCaption] = {
    "fig01_smart_transmission": FigureCaption(
        "SMART transmission",
        "Joint angle q against motor angle gamma and the transmission ratio tr(q) of the ankle "
        "and trunk linkages, exact kinematics against the eq. 1 approximation",
        "how far from the centre eq. 1 follows the exact linkage; the ratio grows without "
        "bound at the toggle positions, the ends of the travel",
        "Figs. 1-2",
        "model",
    ),
    "bode_linearized": FigureCaption(
        "Linearized prototype against eq. 9",
        "Bode plot of trunk set point to ZMP of the prototype linearized at five trunk "
        "positions (ideal inner-loop servo), eq. 9 and the eq. 10 uncertainty band; bottom: the "
        "relative deviation |G/G_P - 1| against |W_G|",
        "whether the curves stay inside the grey band and below |W_G| up to the structural "
        "resonance (about 26 rad/s); the phase starts at 180 deg since eq. 9's DC gain is "
        "negative",
        "",
        "linearize",
    ),
    "fig13_family_magnitude": FigureCaption(
        "Identified families, magnitude",
        "Gain of trunk set point to ZMP identified from sine experiments on the simulated "
        "prototype, one family per excitation amplitude, with eq. 9",
        "how far the families spread with the amplitude (the SMART nonlinearity) and how "
        "closely the identified nominal fit follows eq. 9",
        "Fig. 13",
        "identify",
    ),
    "fig14_family_phase": FigureCaption(
        "Identified families, phase",
        "Phase of the same identified families with eq. 9",
        "up to which frequency the families follow eq. 9's phase",
        "Fig. 14",
        "identify",
    ),
    "fig15_uncertainty_cover": FigureCaption(
        "Multiplicative uncertainty cover",
        "Relative deviation |G/G_P - 1| of each identified family from eq. 9 (dots), the "
        "fitted fourth-order cover |W_G| (red) and eq. 10 (dashed)",
        "whether every dot lies under the fitted cover, and how far the cover lies below "
        "eq. 10, the paper's weight",
        "Fig. 15",
        "identify",
    ),
    "fig15_uncertainty_cover_fitted_nominal": FigureCaption(
        "Uncertainty cover about the identified nominal",
        "As Fig. 15, with the deviations taken from the identified nominal model instead of eq. 9",
        "how much lower the cover is when the nominal sits in the middle of the families",
        "Fig. 15",
        "identify",
    ),
    "identification_quality": FigureCaption(
        "Identification quality",
        "Per identification point: the share of the ZMP signal in the fundamental harmonic and "
        "the residual",
        "fundamental fractions close to 1 (a clean sine response at every point)",
        "",
        "identify",
        True,
    ),
    "identification_traces": FigureCaption(
        "Identification analysis windows",
        "ZMP and trunk motor traces of a few identification points with the window analysed",
        "a settled periodic response inside each window",
        "",
        "identify",
        True,
    ),
    "fig18_controller_bode": FigureCaption(
        "Full against reduced controller (paper)",
        "Bode plot of the printed ninth-order eq. 15 and sixth-order eq. 16 controllers",
        "how closely the two agree between 0.1 and 30 rad/s; eq. 16 has an exact integrator "
        "where eq. 15 has a pole at -0.02",
        "Fig. 18",
        "nyquist",
    ),
    "fig18_controller_bode_ours": FigureCaption(
        "Full against reduced controller (ours)",
        "Bode plot of eqs. 15/16 and of this package's synthesis, full (ninth order) and "
        "reduced by stochastic balanced truncation (sixth order)",
        "whether our full and reduced controllers overlap (the reduction's quality) and where "
        "they depart from eqs. 15/16",
        "Fig. 18",
        "small_gain",
    ),
    "fig19_nyquist_families": FigureCaption(
        "Nyquist plot of the loop",
        "Loop L = -G C with eq. 15 (left) and eq. 16 (right) for the eq. 9 nominal and the "
        "identified families",
        "whether any curve encircles -1 or enters the circle |1 + L| = 0.5",
        "Fig. 19",
        "nyquist",
    ),
    "fig21_load_steps": FigureCaption(
        "E1: load steps",
        "Measured ZMP after a mass is placed (1 s) and removed (5 s) on the front (top) or rear "
        "(bottom) of the foot, open loop (dashed) and closed loop (solid), with the settling "
        "band (green)",
        "whether the closed loop returns into the green band within 1-3 s while the open loop "
        "stays shifted; a closed-loop peak above the open-loop one is the right-half-plane zero "
        "of eq. 9; a ZMP that stays off the reference means the trunk reached its travel limit",
        "Fig. 21",
        "e1_load_steps",
    ),
    "fig22_phase_portraits": FigureCaption(
        "E1: sliding-mode inner loop",
        "Joint tracking errors (e, e_dot) of the ankle and trunk against the sliding lines "
        "phi_i = 0 and the quasi-sliding band |phi_i| <= s_a (top), and phi_i over time for the "
        "largest load (bottom)",
        "whether the errors stay near the line and inside the band, and how fast phi returns "
        "after a large load step drives it out",
        "Fig. 22",
        "e1_load_steps",
    ),
    "fig23_platform_step": FigureCaption(
        "E2: platform step",
        "Measured ZMP, platform tilt and trunk set point after a 0.02 rad platform tilt step, "
        "open against closed loop",
        "the closed loop's return to the reference (the paper: about 4 s) against the open "
        "loop's lasting offset",
        "Fig. 23",
        "e2_platform_step",
    ),
    "fig24_platform_sinusoid": FigureCaption(
        "E3: platform sinusoid",
        "Measured ZMP under a 0.5 Hz platform tilt sinusoid about level (left) and about a "
        "tilted mean (right), open against closed loop",
        "whether the closed-loop amplitude is smaller than the open-loop one (the paper: "
        "margin 0.2 -> 0.1); where the loop's sensitivity |S| exceeds 1 at 0.5 Hz it amplifies; "
        "about a tilted mean, how much of the mean the closed loop removes",
        "Fig. 24",
        "e3_platform_sinusoid",
    ),
    "fig25_combined": FigureCaption(
        "E4: combined disturbances",
        "Measured ZMP, platform tilt and trunk set point under platform rotation with 1 kg "
        "masses placed at the front and rear",
        "the ZMP's largest excursion against the paper's bound 0.1, closed and open loop",
        "Fig. 25",
        "e4_combined",
    ),
    "fig26_ankle_feedforward": FigureCaption(
        "E5: ankle feedforward",
        "Measured ZMP, ankle reference and trunk set point under an ankle sinusoid without "
        "feedforward, with K_FF = 1.25 and with K_FF = -1.25, against the open loop",
        "whether K_FF = 1.25 shrinks the ZMP oscillation (the paper: by a factor 2.5) and what "
        "the opposite sign does",
        "Fig. 26",
        "e5_ankle_sinusoid",
    ),
    "fig27_switching": FigureCaption(
        "E6: regulator switching",
        "Active regulator, trunk set point and measured ZMP when the trunk works outside the "
        "flat SMART region, scheduled centre/end regulators against eq. 16 everywhere",
        "the switch times (top) and whether the trunk set point and the ZMP stay smooth across "
        "each switch",
        "Fig. 27",
        "e6_switching",
    ),
    "bumpless_e6": FigureCaption(
        "E6: bumpless transfer against the counterfactual",
        "At every switch of the scheduled run, the trunk speed set point with the observability "
        "transfer, with the standby regulator in tracking mode only and with no transfer, "
        "against the same run with the outgoing regulator kept on; their differences from it, "
        "and the ZMP's",
        "whether the set point steps at the switch (tracking mode: about 6 motor rad/s in one "
        "sample at the end regulator's switch-in) and how far it departs in the 0.2 s after",
        "Fig. 27",
        "e6_switching",
    ),
    "eq2_against_full_zmp": FigureCaption(
        "Eq. 2 against the full prototype",
        "The true ZMP of the full prototype and eq. 2 evaluated on the logged motor motion, raw "
        "and low-passed at the edge of the band where eq. 2 holds, for one E1 and one E3 run",
        "in band eq. 2 follows the load step; the raw curve carries the inner loop's chatter "
        "through the motor acceleration; under platform motion (E3) eq. 2 misses what the "
        "platform does, which it has no term for",
        "Fig. 5",
        "reduced_order",
    ),
    "single_support_impulse": FigureCaption(
        "Single support: trunk impulses",
        "True ZMP and foot angle against time for the largest impulse survived and the first "
        "one that rotates the foot, open loop (inner loop only) and closed loop",
        "the ZMP reaching +-1 and the foot angle leaving zero: tipping as an event of the dynamics",
        "Fig. 3",
        "single_support",
    ),
    "campaign_summary": FigureCaption(
        "Monte Carlo campaign",
        "Settling time and ZMP stability margin over the sampled prototypes, per scenario",
        "the spread: a narrow distribution means the loop's behaviour barely changes over the "
        "prototype's uncertainty",
        "",
        "campaign",
    ),
    "robustness_mu": FigureCaption(
        "Structured singular value",
        "Per regulator, mu over frequency for robust stability (eq. 10's W_G, the SMART gain's "
        "range over the region, the loop delay) and robust performance (plus eq. 13's W_P and "
        "eq. 12's W_u): the AB13MD upper bound as a line, the worst-case lower bound as circles",
        "the peak against the dashed 1 (below it is a proof); the bounds meeting means the "
        "peak is exact",
        "",
        "robustness",
    ),
    "robustness_disk_margins": FigureCaption(
        "Disk margins",
        "The balanced disk margin alpha(w) of each loop at the plant input; the legend gives "
        "its minimum as a disk-based gain and phase margin",
        "the dip: the frequency where a combined gain-and-phase change is closest to destabilising",
        "",
        "robustness",
    ),
    "robustness_dwell_time": FigureCaption(
        "Dwell time under switching",
        "Per schedule, the dwell time proven for the sampled loop at 0.9 ms, beside the "
        "shortest time between switches in the E6 and N-region runs",
        "a run whose shortest interval is above its schedule's bound is covered by the proof",
        "",
        "robustness",
    ),
}


def _humanize(stem: str) -> str:
    text = re.sub(r"^fig(\d+)_", "", stem).replace("_", " ").strip()
    return text[:1].upper() + text[1:] if text else stem


def caption_for(path_or_stem) -> FigureCaption:
    """The caption of a figure file (``out/figures/fig21_load_steps.svg``) or stem."""
    stem = Path(str(path_or_stem)).stem
    if stem in CAPTIONS:
        return CAPTIONS[stem]
    match = re.match(r"fig(\d+)_", stem)
    paper = f"Fig. {int(match.group(1))}" if match else ""
    return FigureCaption(_humanize(stem), f"Figure {stem}", "", paper, "other")


def section_of(path_or_stem) -> str:
    """Where the report shows a figure: an experiment name, ``frequency``, ``campaign``..."""
    return caption_for(path_or_stem).section


@dataclass(frozen=True)
class ReportFigure:
    """A figure of the report: its file (SVG preferred), its PNG twin, caption and anchor."""

    stem: str
    path: Path  # what report.html shows
    png: Path | None  # what report.md shows (GitHub and most viewers render PNG)
    caption: FigureCaption
    section: str
    anchor: str


def _listed_paths(metrics) -> list[tuple[str | None, str]]:
    """(experiment or None, path) of every figure path named in ``metrics``."""
    found = []
    if not isinstance(metrics, dict):
        return found
    for name, entry in (metrics.get("experiments") or {}).items():
        if isinstance(entry, dict):
            found += [(name, str(p)) for p in entry.get("figures") or []]
    for step in (metrics.get("frequency") or {}).values():
        if isinstance(step, dict):
            found += [(None, str(p)) for p in step.get("figures") or []]
    camp = metrics.get("campaign")
    if isinstance(camp, dict):
        found += [(None, str(p)) for p in camp.get("figures") or []]
    return found


def _scan(out_dir: Path) -> list[Path]:
    if not out_dir.is_dir():
        return []
    return sorted(
        p
        for p in out_dir.rglob("*")
        if p.suffix.lower() in _SUFFIXES
        and not _SKIP_NAMES.match(p.name)
        and not _SKIP_DIRS.intersection(p.relative_to(out_dir).parts[:-1])
    )


def _relocate(path: Path, by_name: dict) -> Path | None:
    """A file named in metrics.json, found in the folder being reported (the metrics may come
    from a copy of the folder, with the original's absolute paths)."""
    candidates = by_name.get(path.name, [])
    if not candidates:
        return path if path.exists() else None
    return max(
        candidates,
        key=lambda c: sum(
            a == b for a, b in zip(reversed(c.parts[:-1]), reversed(path.parts[:-1]))
        ),
    )


def _order(stem: str) -> tuple:
    keys = list(CAPTIONS)
    return (keys.index(stem) if stem in keys else len(keys), stem)


def report_figures(out_dir, metrics=None, figures=None) -> list[ReportFigure]:
    """The figures of a report on ``out_dir``, in reading order.

    ``figures``: paths (or ``(caption, path)`` pairs, or ``{name: path or [paths]}``) to show;
    None: those named in ``metrics`` (experiments, frequency steps, campaign) plus every image
    under ``out_dir`` outside the run caches and animations.  A figure present as SVG and PNG
    is one figure.
    """
    out_dir = Path(out_dir)
    owner: dict = {}
    if figures is None:
        scanned = _scan(out_dir)
        by_name: dict = {}
        for p in scanned:
            by_name.setdefault(p.name, []).append(p)
        paths = []
        for exp, listed in _listed_paths(metrics):
            found = _relocate(Path(listed), by_name)
            if found is not None:
                paths.append(found)
                if exp:
                    owner.setdefault(found.stem, exp)
        paths += scanned
    else:
        paths = []
        if isinstance(figures, dict):
            for key, value in figures.items():
                for v in value if isinstance(value, (list, tuple)) else [value]:
                    paths.append(Path(v))
                    owner.setdefault(Path(v).stem, str(key))
        else:
            for item in figures:
                pair = isinstance(item, (list, tuple)) and len(item) == 2
                paths.append(Path(item[1] if pair else item))
    groups: dict = {}
    for p in paths:
        groups.setdefault((str(p.parent.resolve()), p.stem), []).append(p)
    result, anchors = [], set()
    for (_, stem), group in groups.items():
        svg = next((p for p in group if p.suffix.lower() == ".svg"), None)
        png = next((p for p in group if p.suffix.lower() != ".svg"), None)
        caption = caption_for(stem)
        section = owner.get(stem, caption.section)  # metrics.json knows its experiments
        anchor = "fig-" + re.sub(r"[^A-Za-z0-9_-]+", "-", stem)
        while anchor in anchors:
            anchor += "-2"
        anchors.add(anchor)
        result.append(ReportFigure(stem, svg or png, png, caption, section, anchor))
    return sorted(result, key=lambda f: _order(f.stem))
