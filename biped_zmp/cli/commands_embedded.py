"""``biped-zmp export-c``: the generated C99 controller module (``docs/embedded.md``)."""

from __future__ import annotations

import shutil
from pathlib import Path

from biped_zmp.cli.arguments import say
from biped_zmp.cli.commands_simulate import check_duration, is_schedule_yaml, load_name
from biped_zmp.controllers.schedule import load_regulator_schedule
from biped_zmp.embedded.build import check_compiles
from biped_zmp.embedded.codegen import generate_module, write_module
from biped_zmp.embedded.hil_report import compare_hil
from biped_zmp.embedded.numbers import controller_numbers, export_config
from biped_zmp.experiments.catalog import SCENARIO_ALIASES
from biped_zmp.pipeline.experiments import read_controller
from biped_zmp.util.jsonio import write_json

__all__ = ["cmd_export_c", "cmd_hil"]


def _controller(choice):
    """(what export_config takes, its description): a name as it is; a schedule.yaml
    (checked now); else a controller file (JSON/YAML)."""
    if not isinstance(choice, Path):
        return choice, choice
    if is_schedule_yaml(choice):
        load_regulator_schedule(choice)
        return choice, f"schedule {choice.name}"
    return read_controller(choice), f"controller file {choice.name}"


def cmd_export_c(args) -> int:
    """Generate, write and (with a compiler) strictly compile the module."""
    out = say(args)
    controller, description = _controller(args.controller)
    numbers = controller_numbers(export_config(controller), description)
    module = generate_module(numbers, float32=args.float32, sensor_filter=args.sensor_filter)
    paths = write_module(module, args.out)
    for p in paths:
        out(f"wrote {p}")
    for language, tool in (("c", "cc"), ("c++", "g++")):
        if shutil.which(tool) is None:
            out(f"{tool} not on PATH: the {language} compile check was skipped")
            continue
        check_compiles(args.out, language)
        for obj in Path(args.out).glob("*.o"):
            obj.unlink()
        out(f"compiles cleanly as {language} ({tool}, -Werror -pedantic)")
    out(
        f"{description}: {numbers.regulators} regulator(s) of order {list(numbers.orders)}, "
        f"{numbers.states} states, {'float' if args.float32 else 'double'}, "
        f"{args.sensor_filter} sensor filter"
    )
    return 0


def _claims_line(label: str, c) -> str:
    settle = ", ".join("none" if s is None else f"{s:.4f}" for s in c.settling_time_s)
    peaks = ", ".join(f"{p:.5f}" for p in c.peak_excursion)
    band = ", ".join(f"{100 * v:.2f} %" for v in c.inside_band_fraction.values())
    return f"{label}: settling [{settle}] s, peaks [{peaks}], inside band [{band}], rms {c.rms:.6f}"


def _hil_case(args) -> str:
    """``--case`` as ``SET:CASE`` (an alias resolved), with ``--duration``, ``--fault-time``
    and ``--plant`` checked against it before anything runs (one line naming the option)."""
    sset, case = load_name(args.case, "--case")
    if case is None:
        raise ValueError(
            f"--case = {args.case!r} is outside the allowed range: SET:CASE, one of "
            + ", ".join(f"{sset.name}:{c.name}" for c in sset.cases)
        )
    check_duration(next(c for c in sset.cases if c.name == case), args.duration, args.case)
    if args.fault and not args.fault_time < args.duration:
        raise ValueError(
            f"--fault-time = {args.fault_time:g} is outside the allowed range: (0, "
            f"{args.duration:g}) s (inside the run of --duration {args.duration:g} s)"
        )
    if args.plant == "drake" and (args.realtime or args.fault):
        raise ValueError(
            "--plant = 'drake' is outside the allowed range: 'kernel' with --realtime or "
            "--fault (the Drake plant runs in lock step)"
        )
    return SCENARIO_ALIASES.get(args.case, args.case)


def cmd_hil(args) -> int:
    """Run the case in process and over UDP; print and write ``hil.json``."""
    out = say(args)
    r = compare_hil(
        _hil_case(args),
        args.duration,
        realtime=args.realtime,
        fault=args.fault,
        fault_time_s=args.fault_time,
        plant=args.plant,
    )
    rt = r.round_trip
    mode = "real time" if r.realtime else "lock step"
    out(
        f"{r.case}, {r.duration_s:g} s, {r.plant} plant, {mode}"
        + (f", frame {r.fault_sample} {r.fault}" if r.fault else "")
    )
    out(
        f"round trip median {rt['median_us']:.0f} us, p99 {rt['p99_us']:.0f} us, max "
        f"{rt['max_us']:.0f} us over {rt['frames']} frames"
    )
    out(
        f"missed deadlines {r.missed_deadlines} of {r.frames}"
        + ("" if r.realtime else f" ({r.late_frames} answers after the period, applied)")
        + (f"; caught up {r.caught_up_frames}" if r.caught_up_frames else "")
    )
    if r.send_lag_us:
        out(f"plant frames sent late by median {r.send_lag_us['median_us']:.0f} us")
    out(_claims_line("in process", r.in_process))
    out(_claims_line("over UDP  ", r.hil))
    what = "the cascade diagram's run" if r.plant == "drake" else "the in-process run"
    out(f"commands equal to {what}: {'yes' if r.commands_equal else 'no'}")
    path = write_json(args.out / "hil.json", r)
    out(f"wrote {path}")
    return 0
