"""``biped-zmp simulate`` and ``biped-zmp scenarios``: the scenario files, one experiment.

``simulate NAME[:CASE] [--duration S] [--controller eq16|ours|...|FILE]`` runs a shipped
scenario file, one case of it, an alias of the campaign (``E1`` ... ``E6``) or a user's YAML
file; ``scenarios`` lists the shipped files with their cases and paths.
"""

from __future__ import annotations

import argparse
import dataclasses
import re
from pathlib import Path

from biped_zmp.cli.arguments import add_command, float_in, int_in, say
from biped_zmp.experiments.campaign import SCENARIO_ALIASES
from biped_zmp.experiments.runs import BACKENDS
from biped_zmp.experiments.scenarios import (
    CONTROLLERS,
    EXPERIMENT_CASES,
    EXPERIMENT_OPTIONAL_CASES,
    SCENARIO_DIR,
    list_scenarios,
    load_scenario,
)
from biped_zmp.pipeline.experiments import read_controller, run_and_report

__all__ = [
    "EXAMPLES",
    "MAX_DURATION_S",
    "ControllerFile",
    "controller_option",
    "add_parsers",
    "load_name",
    "select_scenarios",
    "cmd_simulate",
    "cmd_scenarios",
]

EXAMPLES = {
    "simulate": "biped-zmp simulate e1_load_steps:m1_front --duration 4 --out e1   "
    "(or E1, e2_platform_step, my.yaml, my.yaml:CASE)",
    "scenarios": "biped-zmp scenarios",
}

#: Longest simulated time a command accepts [s] (the scenario files' limit).
MAX_DURATION_S = 600.0


@dataclasses.dataclass(frozen=True)
class ControllerFile:
    """``--controller FILE``: the path and the controller read from it."""

    path: Path
    system: object


def controller_option(text: str):
    """``--controller``: one of the scenario controllers, or a controller file (read and
    checked now, so a bad file is refused before any simulation)."""
    if text in CONTROLLERS:
        return text
    path = Path(text)
    if not path.is_file():
        raise argparse.ArgumentTypeError(
            f"{text!r} is outside the allowed range: one of {', '.join(CONTROLLERS)}, or an "
            "existing controller file (JSON/YAML)"
        )
    try:
        return ControllerFile(path, read_controller(path))
    except ValueError as error:
        raise argparse.ArgumentTypeError(str(error)) from None


def add_parsers(subparsers) -> None:
    """Add ``simulate`` and ``scenarios``."""
    aliases = ", ".join(f"{k} = {v}" for k, v in SCENARIO_ALIASES.items())
    p = add_command(
        subparsers,
        "simulate",
        "run one scenario (a shipped name, an alias, a YAML file, or "
        "one case of it), open and closed loop; figures and metrics",
        cmd_simulate,
        EXAMPLES["simulate"],
        description="Run a scenario file's cases, closed loop and (where the file asks for "
        "it) open loop, then write the figures and NAME_metrics.json under --out "
        "(finished runs are cached in OUT/runs).  Each disturbance event's "
        "settling time is printed with its band.  The paper's claims are judged "
        "on a whole shipped experiment as it stands; a selected case, --duration "
        "or --controller gives the metrics only.",
    )
    p.add_argument(
        "scenario",
        metavar="NAME[:CASE]",
        help="a shipped scenario (biped-zmp scenarios), a path to a YAML file, or "
        f"a campaign alias ({aliases}); ':CASE' selects one case",
    )
    p.add_argument(
        "--duration",
        type=float_in(0.0, MAX_DURATION_S, lo_open=True, unit="s"),
        default=None,
        help="simulated time of every case [s], at most "
        f"{MAX_DURATION_S:g} (default: the scenario's)",
    )
    p.add_argument(
        "--controller",
        type=controller_option,
        default=None,
        metavar="|".join(CONTROLLERS) + "|FILE",
        help="outer-loop controller of every case: eq16 / eq15 (the printed eqs. "
        "16 / 15), ours (our eq. 14 design, BST-reduced), '+end' scheduled "
        "with an end-region regulator, or a controller file (JSON/YAML with "
        "num/den or A/B/C/D, as biped-zmp synthesize writes) (default: the "
        "scenario's)",
    )
    p.add_argument("--jobs", type=int_in(1, 1024), default=1, help="worker processes, at most 1024")
    p.add_argument(
        "--backend",
        choices=BACKENDS,
        default="drake",
        help="where the runs are simulated: the Drake diagram (default, the reference) or "
        "the compiled kernel (the same float core in numba, about 100x faster; the figures "
        "are drawn from its logs)",
    )
    add_command(
        subparsers,
        "scenarios",
        "list the shipped scenario files: names, aliases, cases and the path to copy",
        cmd_scenarios,
        EXAMPLES["scenarios"],
        out_default=None,
        out_help="also write the listing to OUT/scenarios.txt (an existing directory, or a "
        "new one inside an existing directory) (default: print it only)",
    )


# ------------------------------------------------------------------------------------------
# simulate
# ------------------------------------------------------------------------------------------
def load_name(text: str, label: str = "NAME[:CASE]"):
    """(scenario set, case name or None) for ``NAME[:CASE]``: an alias, a shipped name or a
    YAML file, optionally with a case; one-line errors naming ``label`` (the option)."""
    target = SCENARIO_ALIASES.get(text, text)
    file_part, case = target, None
    if not Path(target).is_file() and ":" in target:
        file_part, case = target.rsplit(":", 1)
    is_path = "/" in file_part or "\\" in file_part or file_part.endswith((".yaml", ".yml"))
    known = Path(file_part).is_file() if is_path else file_part in list_scenarios()
    if is_path and not known:
        missing = "does not exist" if not Path(file_part).exists() else "is not a file"
        raise ValueError(f"{label} = {text!r}: the scenario file {file_part!r} {missing}")
    if not known:
        raise ValueError(
            f"{label} = {text!r} is outside the allowed range: "
            + (
                f"an existing YAML file ({file_part!r} is not a file)"
                if is_path
                else f"one of {', '.join(list_scenarios())}, an alias {', '.join(SCENARIO_ALIASES)}, "
                "NAME:CASE, or a path to a YAML file"
            )
        )
    sset = load_scenario(file_part)  # a bad field: one line naming the file and the field
    if case is not None and case not in [c.name for c in sset.cases]:
        raise ValueError(
            f"{label} = {text!r} is outside the allowed range: a case of "
            f"{sset.name}, one of "
            f"{', '.join(c.name for c in sset.cases)} ({case!r} is not one)"
        )
    return sset, case


def _last_start_s(case) -> float:
    """The latest instant a run of ``case`` must go past [s]: the disturbance events and the
    starts of the analysis and sliding windows."""
    d, m = case.disturbances, case.metrics
    times = [ld.place_time_s for ld in d.foot_loads]
    times += [s.start_time_s for s in d.platform_steps + d.platform_sinusoids]
    times += [s.times_s[0] for s in d.platform_profiles if s.times_s]
    if d.ankle_sinusoid is not None:
        times.append(d.ankle_sinusoid.start_time_s)
    times += [t for t in (m.analysis_start_s, m.sliding_start_s) if t is not None]
    return max(times, default=0.0)


def _with_duration(case, duration_s: float):
    """``case`` run for ``duration_s``; an analysis window ending later ends with the run."""
    metrics = case.metrics
    if metrics.analysis_end_s is not None and metrics.analysis_end_s > duration_s:
        metrics = dataclasses.replace(metrics, analysis_end_s=float(duration_s))
    return dataclasses.replace(case, duration_s=float(duration_s), metrics=metrics)


def _tag(text: str) -> str:
    return re.sub(r"[^a-z0-9_]+", "_", text.lower()).strip("_")


def select_scenarios(text: str, duration_s: float | None = None, controller=None):
    """The scenario set ``simulate`` runs: ``(set, shipped set, changed)``.

    ``changed`` when a case is picked out of several, or the duration or the controller is
    overridden; such a set is renamed (its files do not overwrite the whole experiment's)
    and has no experiment id (the paper's claims are judged on the shipped set only).
    """
    sset, case = load_name(text)
    cases = [c for c in sset.cases if case is None or c.name == case]
    parts = [sset.name] + ([case] if case is not None and len(sset.cases) > 1 else [])
    if duration_s is not None:
        for c in cases:
            last = _last_start_s(c)
            if not duration_s > last:
                raise ValueError(
                    f"--duration = {duration_s:g} is outside the allowed range: ({last:g}, "
                    f"{MAX_DURATION_S:g}] s for {text} (case {c.name} has an event or the "
                    f"start of its analysis window at t = {last:g} s)"
                )
        cases = [_with_duration(c, duration_s) for c in cases]
        parts.append(f"{duration_s:g}s")
    if isinstance(controller, ControllerFile):
        parts.append(controller.path.stem)
    elif controller is not None:
        cases = [dataclasses.replace(c, controller=controller) for c in cases]
        parts.append(controller)
    changed = len(parts) > 1
    new = dataclasses.replace(sset, cases=cases)
    if changed:
        new = dataclasses.replace(new, name=_tag("_".join(parts)) or "custom", experiment="")
    try:
        new.validate(new.name)
    except ValueError as error:
        flag = "--duration" if duration_s is not None else "NAME[:CASE]"
        raise ValueError(f"{flag}: {error}") from None
    return new, sset, changed


def cmd_simulate(args) -> int:
    """``biped-zmp simulate NAME[:CASE]``: one scenario set, figures and metrics."""
    sset, original, changed = select_scenarios(args.scenario, args.duration, args.controller)
    p = say(args)
    out = Path(args.out)
    target = SCENARIO_ALIASES.get(args.scenario)
    if target:
        p(f"{args.scenario} = {target} (the campaign's name for this case)")
    regulator = args.controller.system if isinstance(args.controller, ControllerFile) else None
    controller = (
        f"from {args.controller.path}"
        if regulator is not None
        else ", ".join(sorted({c.controller for c in sset.cases}))
    )
    p(
        f"{sset.name}: {len(sset.cases)} case(s) ({', '.join(c.name for c in sset.cases)}), "
        f"{', '.join(sorted({f'{c.duration_s:g}' for c in sset.cases}))} s simulated, "
        f"controller {controller}"
    )
    if changed and original.experiment:
        p(
            f"note: the paper's {original.experiment} claims are judged on the whole "
            f"{original.name} as shipped (biped-zmp simulate {original.name}); this run gives "
            "its metrics only"
        )
    out.mkdir(exist_ok=True)
    run_and_report(
        sset,
        out,
        progress=p if not args.quiet else None,
        jobs=args.jobs,
        regulator=regulator,
        backend=args.backend,
    )
    return 0


# ------------------------------------------------------------------------------------------
# scenarios
# ------------------------------------------------------------------------------------------
def _claim_cases(experiment: str) -> str:
    """The cases an experiment's claims read, in words (for a user's copy of the file)."""

    def name(key):
        return {"*": "every case", "[0]": "the first case"}.get(key, key)

    text = ", ".join(name(k) for k in EXPERIMENT_CASES.get(experiment, {}))
    optional = list(EXPERIMENT_OPTIONAL_CASES.get(experiment, {}))
    return text + (f" (and, if present, {', '.join(optional)})" if optional else "")


def cmd_scenarios(args) -> int:
    """``biped-zmp scenarios``: each shipped file with its aliases, cases and path."""
    by_file = {}
    for alias, target in SCENARIO_ALIASES.items():
        by_file.setdefault(target.split(":")[0], []).append(f"{alias} = {target}")
    lines = []
    p = lines.append
    for name in list_scenarios():
        sset = load_scenario(name)
        first = (sset.description or "").strip().splitlines()
        p(
            f"{name}"
            + (
                f"  ({sset.experiment}, paper Fig. {sset.paper_figure})"
                if sset.experiment and sset.paper_figure
                else ""
            )
        )
        if first:
            p(f"    {first[0]}")
        p(f"    cases: {', '.join(c.name for c in sset.cases)}")
        if sset.experiment:
            p(f"    the {sset.experiment} claims read: {_claim_cases(sset.experiment)}")
        if name in by_file:
            p(f"    alias: {'; '.join(by_file[name])}")
        p(f"    file: {SCENARIO_DIR / (name + '.yaml')}")
    p("")
    p("To run your own: copy a file, edit it, run it (every field: docs/scenario_reference.md):")
    p(f"    cp {SCENARIO_DIR / 'e1_load_steps.yaml'} my.yaml && biped-zmp simulate my.yaml")
    text = "\n".join(lines) + "\n"
    say(args)(text, end="")
    if args.out is not None:
        args.out.mkdir(exist_ok=True)
        (args.out / "scenarios.txt").write_text(text)
        say(args)(f"wrote {args.out / 'scenarios.txt'}")
    return 0
