"""The names of the experiments' world, with no simulation behind them: where the shipped
scenario files are, the controllers a scenario may name, the backends a run may use, the
cases each experiment's claims read and the campaign's aliases.  Light to import (the
command line's help and ``biped-zmp scenarios`` read it without Drake or numba)."""

from __future__ import annotations

from pathlib import Path

__all__ = [
    "SCENARIO_DIR",
    "CONTROLLERS",
    "BACKENDS",
    "EXPERIMENT_CASES",
    "EXPERIMENT_OPTIONAL_CASES",
    "SCENARIO_ALIASES",
    "CAMPAIGN_PATHS",
    "NO_SWITCHING_LOOP",
    "list_scenarios",
]

#: Where the shipped scenario files are.
SCENARIO_DIR = Path(__file__).resolve().parent / "scenarios"

#: Outer-loop controller choices of a scenario.
#:
#: * ``eq16``: the paper's printed sixth-order eq. 16 (the cascade's default);
#: * ``eq15``: the printed ninth-order eq. 15;
#: * ``ours``: our eq. 14 synthesis reduced to sixth order by BST
#:   (:func:`biped_zmp.design.chain.design_reduced_regulator`);
#: * ``eq16+end``, ``ours+end``: that centre regulator scheduled with an end-region regulator
#:   C_red_E for ``end_region_offset_motor_rad`` from the SMART centre
#:   (:func:`biped_zmp.design.chain.end_regulator`, ``end_regulator_method``, section 10).
#: A path to a ``schedule.yaml`` written by ``biped-zmp design`` runs its N regulators.
CONTROLLERS = ("eq16", "eq15", "ours", "eq16+end", "ours+end")

#: Where a run is simulated: the Drake diagram (the reference) or the compiled kernel.
BACKENDS = ("drake", "kernel")

#: The run of a case with ``sliding_counterpart``: its closed loop with the sliding-mode
#: law's switching term K_s v(s) removed (k_s = 0, Caballero et al. 2004, sec. 6, eq. 6),
#: the counterfactual E1.sliding compares the attraction of the quasi-sliding band against.
NO_SWITCHING_LOOP = "closed_no_switching"

#: The cases each experiment's claims (:mod:`biped_zmp.experiments.claims`) read, checked
#: when a file is loaded, before anything runs: ``{experiment: {case name: what it needs}}``.
#: ``"*"`` stands for every case (E1) and ``"[0]"`` for the first case (E2, E4), whatever
#: their names.  Needs: ``closed`` (a closed-loop run), ``open`` (the open-loop
#: counterpart), ``no_switching`` (the run without the law's switching term,
#: :data:`NO_SWITCHING_LOOP`), ``platform_sinusoid``, ``ankle_sinusoid`` (that disturbance).
EXPERIMENT_CASES = {
    "E1": {"*": ("closed", "no_switching")},
    "E2": {"[0]": ("closed",)},
    "E3": {"one_sided": ("closed", "open", "platform_sinusoid")},
    "E4": {"[0]": ("closed", "open")},
    "E5": {"no_ff": ("closed", "open", "ankle_sinusoid"), "ff": ("closed",)},
    "E6": {"scheduled": ("closed",)},
}
#: Cases the claims read when they are there (they add a claim or a comparison).
EXPERIMENT_OPTIONAL_CASES = {
    "E4": {"sinusoid_and_masses_in_reach": ("closed", "open", "platform_sinusoid")},
    "E3": {
        "one_sided_in_reach": ("closed", "open", "platform_sinusoid"),
        "level_mean": ("closed", "open", "platform_sinusoid"),
    },
    "E5": {
        "ff_literal": ("closed",),
        "no_ff_in_reach": ("closed", "open", "ankle_sinusoid"),
        "ff_in_reach": ("closed",),
    },
    "E6": {"centre_only": ("closed",)},
}

#: Short names of the paper's experiments -> ``"<scenario file>:<case>"``.
SCENARIO_ALIASES = {
    "E1": "e1_load_steps:m1_front",
    "E2": "e2_platform_step:tilt_step",
    "E3": "e3_platform_sinusoid:level_mean",
    "E4": "e4_combined:sinusoid_and_masses",
    "E5": "e5_ankle_sinusoid:ff",
    "E6": "e6_switching:scheduled",
}

#: ``CampaignSpec.path`` values: the simulation path of each task.
CAMPAIGN_PATHS = ("auto", "kernel", "batch", "drake")


def list_scenarios() -> list[str]:
    """Names of the shipped scenario files (without ``.yaml``), sorted."""
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))
