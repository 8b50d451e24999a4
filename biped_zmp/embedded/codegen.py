"""The generated C99 controller module: ``biped_zmp_controller.h``, ``.c`` and a README.

The law's functions (the ZMP estimate of :mod:`biped_zmp.model.core`, the sliding-mode law
of eqs. 4-8, the outer-loop law of eq. 17 with its regions and conditioning) are printed from
their Python source by :class:`~biped_zmp.embedded.c_printer.CPrinter`; the step function
around them is printed from the numbers (:class:`~biped_zmp.embedded.numbers.
ControllerNumbers`): the outer-loop law with the regulators' stacked matrices as tables, in the compiled
kernel's order of operations.  ``docs/embedded.md`` describes the module and its API.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from biped_zmp import __version__
from biped_zmp.controllers import inner_loop
from biped_zmp.controllers.outer_loop_law import TRANSFER_NONE, outer_loop_law_into
from biped_zmp.embedded.c_printer import INT, REAL, CPrinter, array_of
from biped_zmp.embedded.numbers import ControllerNumbers
from biped_zmp.model import core
from biped_zmp.util.validation import check_choice

__all__ = [
    "SENSOR_FILTERS",
    "INPUT_FIELDS",
    "OUTPUT_FIELDS",
    "GeneratedModule",
    "generate_module",
    "write_module",
]

#: Where the load-cell filter runs: in the amplifier before the ADC (the package's model of
#: the prototype, Fig. 12; the inputs are the filter's outputs), or in the module (the inputs
#: are the raw cells; the filter discretised with a zero-order hold at the sample period).
SENSOR_FILTERS = ("hardware", "software")

#: ``bzc_inputs``: (field, entries), every entry a real.
INPUT_FIELDS = (
    ("cell_force_N", 2),  # rear, front load cell [N] (filtered in hardware unless software)
    ("motor_rad", 2),  # ankle gamma_1, trunk gamma_2 [motor rad]
    ("motor_rad_per_s", 2),  # their speeds [motor rad/s]
    ("ankle_reference", 3),  # ankle motor set point: position, speed, acceleration
    ("zmp_reference", 1),  # normalised ZMP reference (+-1 = foot edges)
)
#: ``bzc_outputs``: real fields, then the int fields.
OUTPUT_FIELDS = (
    ("motor_voltage_V", 2),  # ankle, trunk amplifier voltages [V], within the limit
    ("sliding_variables", 2),  # phi_1, phi_2 [motor rad/s]
    ("trunk_reference", 3),  # the next sample's trunk set point: position, speed, accel.
    ("zmp", 1),  # the ZMP estimate this sample (held without contact)
    ("zmp_error", 1),  # error_sign * (reference - estimate)
    ("contact_valid", 1),  # 1 when the filtered load is above the contact threshold
)
OUTPUT_INT_FIELDS = (("active_region", 1),)  # the region of the next sample (0 = centre)


@dataclass
class GeneratedModule:
    """The module's files as text, and its struct layouts (for an FFI such as ctypes)."""

    header: str
    source: str
    readme: str
    float32: bool
    sensor_filter: str
    # (name, entries or None for a scalar, "real" | "int")
    state_fields: list = field(default_factory=list)
    numbers_json: dict = field(default_factory=dict)

    def files(self) -> dict:
        """File name -> text."""
        return {
            "biped_zmp_controller.h": self.header,
            "biped_zmp_controller.c": self.source,
            "README.md": self.readme,
            "numbers.json": json.dumps(self.numbers_json, indent=1) + "\n",
        }


def _dot(printer: CPrinter, row, names) -> str:
    """``sum_j row[j] * names[j]`` accumulated left to right as the kernel's loop does (an
    entry that is exactly zero adds nothing and is left out)."""
    terms = [f"{printer.literal(float(c))} * {n}" for c, n in zip(row, names) if c != 0.0]
    if not terms:
        return printer.literal(0.0)
    return " + ".join(terms)


class _Writer:
    def __init__(self):
        self.lines = []

    def __call__(self, text: str = "", depth: int = 1):
        self.lines.append(("    " * depth + text) if text else "")

    def text(self) -> str:
        return "\n".join(self.lines) + "\n"


def _printed_law_constants(O):
    """``O`` as the law is printed: one regulator never switches region (``region_of`` of no
    boundaries keeps region 0), so its transfer is dead code, printed as none.  Left in, a
    first-order regulator's one-entry scratch makes gcc -O2 -Warray-bounds flag the dead
    transfer loop (it cannot bound the region index), and -Werror refuses the module."""
    if O.k > 1:
        return O
    return O._replace(transfer=TRANSFER_NONE)


def _law_functions(printer: CPrinter, k: ControllerNumbers):
    """Print the law's functions; their C names."""
    R = REAL
    names = {}
    names["calibrated"] = printer.function(
        core.sensor_calibrated, {"S": k.S}, {"rear": R, "front": R}
    ).name
    names["zmp"] = printer.function(
        core.sensor_zmp, {"S": k.S}, {"rear": R, "front": R, "fallback": R}
    ).name
    names["terms"] = printer.function(
        inner_loop.estimated_motor_terms, {"E": k.E}, {"gamma1": R, "gamma2": R}
    ).name
    smc_args = "gr1 gr2 gr1d gr2d gr1dd gr2dd g1 g2 g1d g2d".split()
    names["smc"] = printer.function(
        inner_loop.sliding_mode_law, {"G": k.G}, {"terms": array_of(14), **{a: R for a in smc_args}}
    ).name
    if k.closed_loop:
        params = {
            "g_prev": R,
            "s_prev": R,
            "prev_active": INT,
            "ff": R,
            "e": R,
            "x": array_of(max(k.states, 1)),
            "x_next": array_of(max(k.states, 1)),
            "work": array_of(int(k.O.m)),
        }
        # The module switches throughout (no counterfactual freeze): time bound to 0.
        constants = {"O": _printed_law_constants(k.O), "t": 0.0}
        names["law"] = printer.function(outer_loop_law_into, constants, params).name
    return names


def _header(k: ControllerNumbers, real: str, state_fields) -> str:
    w = _Writer()
    w("/* biped_zmp_controller.h: the discrete cascade of Caballero et al. 2004 (generated by", 0)
    w(f" * biped_zmp {__version__}; {k.description}).  See README.md. */", 0)
    w("#ifndef BIPED_ZMP_CONTROLLER_H", 0)
    w("#define BIPED_ZMP_CONTROLLER_H", 0)
    w("", 0)
    w("#ifdef __cplusplus", 0)
    w('extern "C" {', 0)
    w("#endif", 0)
    w("", 0)
    w(f"typedef {real} bzc_real;", 0)
    w("", 0)
    w(f"#define BZC_SAMPLE_PERIOD_S {k.sample_period_s!r}", 0)
    w("/* regulator_state: every regulator's states, then the previous ZMP error (read by the", 0)
    w(" * bumpless transfer's prediction) and 1 once it holds one (start at zeros). */", 0)
    w(f"#define BZC_REGULATOR_STATES {k.states}", 0)
    w(f"#define BZC_REGULATORS {k.regulators}", 0)
    w("", 0)
    w("typedef struct {", 0)
    for name, n in INPUT_FIELDS:
        w(f"bzc_real {name}{f'[{n}]' if n > 1 else ''};")
    w("} bzc_inputs;", 0)
    w("", 0)
    w("typedef struct {", 0)
    for name, n in OUTPUT_FIELDS:
        w(f"bzc_real {name}{f'[{n}]' if n > 1 else ''};")
    for name, _ in OUTPUT_INT_FIELDS:
        w(f"int {name};")
    w("} bzc_outputs;", 0)
    w("", 0)
    w("/* The controller's whole memory; the caller owns it (no heap, no globals). */", 0)
    w("typedef struct {", 0)
    for name, n, kind in state_fields:
        ctype = "bzc_real" if kind == "real" else "int"
        w(f"{ctype} {name}{'' if n is None else f'[{n}]'};")
    w("} bzc_state;", 0)
    w("", 0)
    w("/* The generated start: trunk set point at the configuration's rest posture. */", 0)
    w("void bzc_init(bzc_state *s);", 0)
    w("/* Start at trunk set point trunk_motor_rad [motor rad] with the cells reading", 0)
    w(" * cell_force_N (rear, front [N], as bzc_inputs.cell_force_N): speed 0, regulator", 0)
    w(" * states 0, region by position, the held ZMP (and a software filter) from the cells. */", 0)
    w("void bzc_reset(bzc_state *s, bzc_real trunk_motor_rad, const bzc_real cell_force_N[2]);", 0)
    w("/* One 0.9 ms sample: read in, write out, advance s. */", 0)
    w("void bzc_step(bzc_state *s, const bzc_inputs *in, bzc_outputs *out);", 0)
    w("", 0)
    w("#ifdef __cplusplus", 0)
    w("}", 0)
    w("#endif", 0)
    w("", 0)
    w("#endif /* BIPED_ZMP_CONTROLLER_H */", 0)
    return w.text()


def _filter_lines(w, p: CPrinter, k: ControllerNumbers, sensor_filter: str):
    """The cells' filter outputs into rear_f, front_f (and the software filter's update)."""
    n = k.S.n
    if sensor_filter == "hardware":
        w("rear_f = in->cell_force_N[0];")
        w("front_f = in->cell_force_N[1];")
        return
    # The filter's output is state 0 of each cell (SensorConstants.c0); advance after reading.
    w(f"rear_f = {p.literal(k.S.c0)} * s->filter_state[0];")
    w(f"front_f = {p.literal(k.S.c0)} * s->filter_state[{n}];")
    for cell in range(2):
        base = cell * n
        xs = [f"s->filter_state[{base + j}]" for j in range(n)] + [f"in->cell_force_N[{cell}]"]
        for i in range(n):
            row = list(k.filter_Ad[i]) + [k.filter_Bd[i]]
            w(f"xf[{base + i}] = {_dot(p, row, xs)};")
    w(f"for (i = 0; i < {2 * n}; ++i) s->filter_state[i] = xf[i];")


def _source(k: ControllerNumbers, p: CPrinter, sensor_filter: str) -> str:
    names = _law_functions(p, k)
    lit = p.literal
    n = k.states
    nf = k.S.n
    w = _Writer()
    w("/* biped_zmp_controller.c: generated; every number printed with repr precision. */", 0)
    w('#include "biped_zmp_controller.h"', 0)
    w("", 0)
    w("#include <math.h>", 0)
    w("", 0)
    w("/* Python's min / max as the package's compiled kernel binds them (no libm). */", 0)
    w("static bzc_real bzc_fmin(bzc_real a, bzc_real b) { return b < a ? b : a; }", 0)
    w("static bzc_real bzc_fmax(bzc_real a, bzc_real b) { return b > a ? b : a; }", 0)
    w("", 0)
    body = "\n".join(p.sources)
    w(body, 0)
    # ---- reset
    w("void bzc_reset(bzc_state *s, bzc_real trunk_motor_rad, const bzc_real cell_force_N[2])", 0)
    w("{", 0)
    w("bzc_real rear, front, zmp, valid;")
    if k.region_thresholds_motor_rad:
        w("bzc_real d;")
    w("int i;")
    w("s->trunk_reference[0] = trunk_motor_rad;")
    w(f"s->trunk_reference[1] = {lit(0.0)};")
    w(f"s->trunk_reference[2] = {lit(0.0)};")
    w("s->active = 0;")
    if k.region_thresholds_motor_rad:
        w(f"d = {p._math('fabs')}(trunk_motor_rad - {lit(k.trunk_centre_motor_rad)});")
        for t in k.region_thresholds_motor_rad:
            w(f"if (d > {lit(t)}) s->active += 1;")
    w(f"for (i = 0; i < {max(n, 1)}; ++i) s->regulator_state[i] = {lit(0.0)};")
    if sensor_filter == "software":
        for cell in range(2):
            for j in range(nf):
                w(
                    f"s->filter_state[{cell * nf + j}] = "
                    f"{lit(float(k.filter_steady[j]))} * cell_force_N[{cell}];"
                )
        w(
            f"{names['calibrated']}({lit(k.S.c0)} * s->filter_state[0], "
            f"{lit(k.S.c0)} * s->filter_state[{nf}], &rear, &front);"
        )
    else:
        w(f"{names['calibrated']}(cell_force_N[0], cell_force_N[1], &rear, &front);")
    w(f"{names['zmp']}(rear, front, {lit(0.0)}, &zmp, &valid);")
    w("(void)valid;")
    w("s->zmp_held = zmp;")
    w("}", 0)
    w("", 0)
    w("void bzc_init(bzc_state *s)", 0)
    w("{", 0)
    w("/* The rest posture's cells are not known here: the held ZMP starts at 0. */")
    w(f"const bzc_real cells[2] = {{{lit(0.0)}, {lit(0.0)}}};")
    w(f"bzc_reset(s, {lit(k.initial_trunk_motor_rad)}, cells);")
    w(f"s->zmp_held = {lit(0.0)};")
    w("}", 0)
    w("", 0)
    # ---- step
    w("void bzc_step(bzc_state *s, const bzc_inputs *in, bzc_outputs *out)", 0)
    w("{", 0)
    w("bzc_real rear_f, front_f, rear, front, zmp, valid, terms[14];")
    w("bzc_real u1, u2, p1, p2, tg, ts, ta, ng, ns, na, error;")
    w("int active, nactive;")
    if sensor_filter == "software":
        w(f"bzc_real xf[{2 * nf}];")
    if k.closed_loop:
        w("bzc_real ff;")
        w(f"bzc_real xr[{max(n, 1)}];")
        w(f"bzc_real law_work[{int(k.O.m)}];")
    need_i = sensor_filter == "software" or (k.closed_loop and n)
    if need_i:
        w("int i;")
    w("tg = s->trunk_reference[0];")
    w("ts = s->trunk_reference[1];")
    w("ta = s->trunk_reference[2];")
    w("active = s->active;")
    w("/* The ZMP estimate of the filtered cells (held without contact). */")
    _filter_lines(w, p, k, sensor_filter)
    w(f"{names['calibrated']}(rear_f, front_f, &rear, &front);")
    w(f"{names['zmp']}(rear, front, s->zmp_held, &zmp, &valid);")
    w("/* Inner loop (eqs. 4-8) on the set point of the last sample. */")
    targs = ", ".join(f"&terms[{i}]" for i in range(14))
    w(f"{names['terms']}(in->ankle_reference[0], tg, {targs});")
    w(
        f"{names['smc']}(terms, in->ankle_reference[0], tg, in->ankle_reference[1], ts, "
        "in->ankle_reference[2], ta, in->motor_rad[0], in->motor_rad[1], "
        "in->motor_rad_per_s[0], in->motor_rad_per_s[1], &u1, &u2, &p1, &p2);"
    )
    w(f"error = {lit(k.error_sign)} * (in->zmp_reference - zmp);")
    w("ng = tg;")
    w("ns = ts;")
    w("na = ta;")
    w("nactive = active;")
    if k.closed_loop:
        w("/* Outer loop (eq. 17 at the sample period): regulators, law, state update. */")
        w(f"ff = {lit(k.k_ff)} * in->ankle_reference[1];")
        w(
            f"{names['law']}(tg, ts, active, ff, error, s->regulator_state, xr, law_work, &ng, "
            "&ns, &nactive);"
        )
        if n:
            w(f"for (i = 0; i < {n}; ++i) s->regulator_state[i] = xr[i];")
        if k.backward_difference:
            w(f"na = (ns - ts) / {lit(k.sample_period_s)};")
        else:
            w(f"na = {lit(0.0)};")
    w("/* The held ZMP follows the live one (time constant of the sensor model). */")
    w(f"s->zmp_held = s->zmp_held + {lit(k.hold_gain)} * (zmp - s->zmp_held);")
    w("s->trunk_reference[0] = ng;")
    w("s->trunk_reference[1] = ns;")
    w("s->trunk_reference[2] = na;")
    w("s->active = nactive;")
    w("out->motor_voltage_V[0] = u1;")
    w("out->motor_voltage_V[1] = u2;")
    w("out->sliding_variables[0] = p1;")
    w("out->sliding_variables[1] = p2;")
    w("out->trunk_reference[0] = ng;")
    w("out->trunk_reference[1] = ns;")
    w("out->trunk_reference[2] = na;")
    w("out->zmp = zmp;")
    w("out->zmp_error = error;")
    w("out->contact_valid = valid;")
    w("out->active_region = nactive;")
    w("}", 0)
    return w.text()


def _numbers_json(k: ControllerNumbers) -> dict:
    return {
        "description": k.description,
        "package_version": __version__,
        "sample_period_s": k.sample_period_s,
        "sliding_mode": {
            "gains": {
                f: list(getattr(k.inner_gains, f)) for f in ("e_rk", "k_l", "k_s", "s_a", "lam")
            },
            "voltage_limit_V": k.inner_gains.voltage_limit_V,
        },
        "outer_loop": {
            "law": k.law,
            "error_sign": k.error_sign,
            "k_ff": k.k_ff,
            "trunk_min_motor_rad": k.params.trunk_min_motor_rad,
            "trunk_max_motor_rad": k.params.trunk_max_motor_rad,
            "trunk_centre_motor_rad": k.trunk_centre_motor_rad,
            "speed_limit_motor_rad_per_s": k.params.speed_limit_motor_rad_per_s,
            "region_thresholds_motor_rad": list(k.region_thresholds_motor_rad),
            "region_switch_up_motor_rad": list(k.params.region_switch_up_motor_rad),
            "region_switch_down_motor_rad": list(k.params.region_switch_down_motor_rad),
            "regulator_orders": list(k.orders),
            "bumpless_transfer": k.params.bumpless_transfer,
            "A_minus_I": k.O.A_minus_I.tolist(),
            "B": k.O.B.tolist(),
            "C": k.O.C.tolist(),
            "D": k.O.D.tolist(),
            "K": k.O.K.tolist(),
            "transfer_P": k.O.P.tolist(),
            "transfer_q": k.O.q.tolist(),
            "transfer_R": k.O.R.tolist(),
            "transfer_p": k.O.p.tolist(),
            "discretization": k.params.discretization,
            "acceleration_output": k.params.acceleration_output,
        },
        "sensor": k.S._asdict(),
        "hold_gain": k.hold_gain,
        "initial_trunk_motor_rad": k.initial_trunk_motor_rad,
    }


def _readme(k: ControllerNumbers, float32: bool, sensor_filter: str, data: dict) -> str:
    o = data["outer_loop"]
    g = data["sliding_mode"]["gains"]
    lines = [
        "# biped_zmp_controller: the generated discrete cascade",
        "",
        f"Generated by biped_zmp {__version__} for **{k.description}**; real type "
        f"`{'float' if float32 else 'double'}`; load-cell filter: {sensor_filter}.  Caballero "
        "et al. 2004: the ZMP estimate of the load cells (sec. 8, Fig. 12), the sliding-mode "
        "inner loop (sec. 8, eqs. 4-8), the outer loop (sec. 7, eq. 17, discretised at the "
        "sample period) with feedforward (sec. 9) and region scheduling (sec. 10).",
        "",
        "## API",
        "",
        "```c",
        '#include "biped_zmp_controller.h"',
        "bzc_state s;            /* the caller owns all memory: no heap, no globals */",
        "bzc_inputs in; bzc_outputs out;",
        "bzc_reset(&s, trunk_motor_rad, in.cell_force_N);   /* or bzc_init(&s) */",
        "for (;;) {              /* every BZC_SAMPLE_PERIOD_S */",
        "    /* fill in: cell forces, motor angles and speeds, ankle reference, ZMP reference */",
        "    bzc_step(&s, &in, &out);",
        "    /* apply out.motor_voltage_V now; out.trunk_reference is the next set point */",
        "}",
        "```",
        "",
        "| input | entries | unit |",
        "|---|---|---|",
        "| `cell_force_N` | rear, front | N ("
        + ("the amplifier filter's outputs" if sensor_filter == "hardware" else "raw cells")
        + ") |",
        "| `motor_rad` | ankle gamma_1, trunk gamma_2 | motor rad |",
        "| `motor_rad_per_s` | their speeds | motor rad/s |",
        "| `ankle_reference` | position, speed, acceleration | motor rad, /s, /s^2 |",
        "| `zmp_reference` | 1 | normalised (+-1 = foot edges) |",
        "",
        "Outputs: `motor_voltage_V` (2, within the limit), `sliding_variables` (phi, 2), "
        "`trunk_reference` (the set point the next sample's inner loop tracks: position, "
        "speed, acceleration), `zmp`, `zmp_error`, `contact_valid`, `active_region`.",
        "",
        "## The numbers",
        "",
        f"* Sample period {k.sample_period_s!r} s.",
        f"* Sliding mode (eqs. 4-8): E_RK {g['e_rk']}, k_l {g['k_l']}, k_s {g['k_s']}, "
        f"s_a {g['s_a']}, Lambda {g['lam']}; voltage limit "
        f"{data['sliding_mode']['voltage_limit_V']!r} V.",
        f"* Outer loop: {o['law']}, error sign {o['error_sign']!r}, K_FF {o['k_ff']!r}, "
        f"set point in [{o['trunk_min_motor_rad']!r}, {o['trunk_max_motor_rad']!r}] motor rad "
        f"(centre {o['trunk_centre_motor_rad']!r}), speed limit "
        f"{o['speed_limit_motor_rad_per_s']!r} motor rad/s, {o['discretization']} "
        f"discretisation, acceleration output {o['acceleration_output']}.",
        f"* Regulators: orders {o['regulator_orders']}; region boundaries "
        f"{o['region_thresholds_motor_rad']} motor rad, hand-over outward beyond "
        f"{o['region_switch_up_motor_rad']}, inward below {o['region_switch_down_motor_rad']}.",
        f"* ZMP: cells at {k.S.s_rear!r} / {k.S.s_front!r} m, foot centre {k.S.centre!r} m, "
        f"half length {k.S.half!r} m, contact above {k.S.min_load!r} N, held ZMP gain "
        f"{k.hold_gain!r} per sample.",
        "",
        "Every number, the regulators' matrices (stacked, `A - I` row-major: the update in delta "
        "form) and the bumpless-transfer maps included, is in `numbers.json`.",
        "",
        "## Build",
        "",
        "```sh",
        "cc -std=c99 -O2 -Wall -Wextra -Werror -pedantic -c biped_zmp_controller.c",
        "```",
        "",
        "It calls `sin`/`cos` (the estimated model of the inner loop) and `fabs` from libm: "
        "link with `-lm`.",
    ]
    return "\n".join(lines) + "\n"


def generate_module(
    numbers: ControllerNumbers, *, float32: bool = False, sensor_filter: str = "hardware"
) -> GeneratedModule:
    """The module of ``numbers`` in double (default) or single precision."""
    check_choice("sensor_filter", sensor_filter, SENSOR_FILTERS)
    printer = CPrinter("bzc_real", float32=float32)
    source = _source(numbers, printer, sensor_filter)
    state = [
        ("trunk_reference", 3, "real"),
        ("regulator_state", max(numbers.states, 1), "real"),
        ("zmp_held", None, "real"),
    ]
    if sensor_filter == "software":
        state.append(("filter_state", 2 * numbers.S.n, "real"))
    state.append(("active", None, "int"))
    header = _header(numbers, "float" if float32 else "double", state)
    data = _numbers_json(numbers)
    data["float32"] = bool(float32)
    data["sensor_filter"] = sensor_filter
    return GeneratedModule(
        header=header,
        source=source,
        readme=_readme(numbers, float32, sensor_filter, data),
        float32=float32,
        sensor_filter=sensor_filter,
        state_fields=state,
        numbers_json=data,
    )


def write_module(module: GeneratedModule, out_dir) -> list:
    """Write the module's files into ``out_dir`` (created); their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, text in module.files().items():
        path = out / name
        path.write_text(text)
        paths.append(path)
    return paths
