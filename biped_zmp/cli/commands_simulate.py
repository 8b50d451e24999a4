"""``biped-zmp simulate``: one experiment from the scenario files.

``simulate NAME[:CASE] [--duration S] [--controller eq16|ours|...|FILE]`` runs a shipped
scenario file, one case of it, an alias of the campaign (``E1`` ... ``E6``) or a user's YAML
file (its options: :mod:`biped_zmp.cli.args_simulate`).
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from biped_zmp.cli.args_simulate import MAX_DURATION_S, ControllerPath
from biped_zmp.cli.arguments import say
from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.experiments.catalog import SCENARIO_ALIASES, list_scenarios
from biped_zmp.experiments.scenarios import load_scenario
from biped_zmp.pipeline.experiments import read_controller, run_and_report
from biped_zmp.util.yaml_files import load_yaml

__all__ = [
    "ControllerFile",
    "ScheduleFile",
    "is_schedule_yaml",
    "read_controller_option",
    "load_name",
    "check_duration",
    "select_scenarios",
    "cmd_simulate",
]


@dataclasses.dataclass(frozen=True)
class ControllerFile:
    """``--controller FILE``: the path and the controller read from it."""

    path: Path
    system: object


@dataclasses.dataclass(frozen=True)
class ScheduleFile:
    """``--controller schedule.yaml``: a regulator schedule (``biped-zmp design``'s output),
    run as a scenario's ``controller:`` runs it (its regulators and region boundaries)."""

    path: Path


def is_schedule_yaml(path) -> bool:
    """Whether a ``--controller`` file is a regulator schedule (``biped-zmp design``'s
    schedule.yaml: a YAML mapping with ``regions``) rather than a controller file (JSON or
    YAML with num/den or A/B/C/D); a file that does not parse is read as a controller file,
    whose reader names the error."""
    if Path(path).suffix.lower() not in (".yaml", ".yml"):
        return False
    try:
        data = load_yaml(path, "controller file")
    except ValueError:
        return False
    return isinstance(data, dict) and "regions" in data


def read_controller_option(controller):
    """``--controller`` as parsed (a controller name, or a :class:`ControllerPath`) with a
    controller file or a regulator schedule read and checked (before any simulation; a bad
    file: one line naming ``--controller``)."""
    if not isinstance(controller, ControllerPath):
        return controller
    try:
        if is_schedule_yaml(controller.path):
            load_regulator_schedule(controller.path)  # checked now, loaded again per case
            return ScheduleFile(controller.path.resolve())
        return ControllerFile(controller.path, read_controller(controller.path))
    except ValueError as error:
        raise ValueError(f"--controller: {error}") from None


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


def check_duration(case, duration_s: float, text: str, window: tuple = (0.0, "")) -> None:
    """Refuse ``--duration`` unless the run of ``case`` (of ``NAME[:CASE]`` = ``text``) goes
    past its last event and the starts of its windows, and by ``window = (seconds, what)``
    more when a window of that length read at the run's end must come after them: one line
    naming the option."""
    last = _last_start_s(case)
    after_s, what = window
    lo = last + after_s
    inside = duration_s >= lo if after_s > 0 else duration_s > lo
    if not inside:
        bracket = "[" if after_s > 0 else "("
        after = f", and the {after_s:g} s {what} must follow it" if after_s > 0 else ""
        raise ValueError(
            f"--duration = {duration_s:g} is outside the allowed range: {bracket}{lo:g}, "
            f"{MAX_DURATION_S:g}] s for {text} (case {case.name} has an event or the "
            f"start of its analysis window at t = {last:g} s{after})"
        )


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
            check_duration(c, duration_s, text)
        cases = [_with_duration(c, duration_s) for c in cases]
        parts.append(f"{duration_s:g}s")
    if isinstance(controller, ControllerFile):
        parts.append(controller.path.stem)
    elif isinstance(controller, ScheduleFile):
        cases = [dataclasses.replace(c, controller=str(controller.path)) for c in cases]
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
    args.controller = read_controller_option(args.controller)
    sset, original, changed = select_scenarios(args.scenario, args.duration, args.controller)
    p = say(args)
    out = Path(args.out)
    target = SCENARIO_ALIASES.get(args.scenario)
    if target:
        p(f"{args.scenario} = {target} (the campaign's name for this case)")
    regulator = args.controller.system if isinstance(args.controller, ControllerFile) else None
    controller = (
        f"from {args.controller.path}"
        if isinstance(args.controller, (ControllerFile, ScheduleFile))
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
