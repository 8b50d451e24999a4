"""Measured frequency responses as CSV: one row per (operating point, amplitude, frequency).

The families of a sine-sweep identification (Caballero et al. 2004, sec. 7.1, Figs. 13-14)
in a plain text file a user can write from their own measurements::

    # comments start with '#'
    operating_point,amplitude,frequency_rad_s,magnitude,phase_deg,fundamental_fraction,left_out
    270,20,0.1,1.2158e-04,179.4,0.9998,
    270,20,30,3.31e-02,12.5,0.91,servo_saturated

``magnitude`` is linear output/input (normalised ZMP per trunk motor rad), ``phase_deg``
wrapped or unwrapped (within 360 deg of the neighbouring frequency's),
``operating_point`` a number (trunk motor angle [motor rad]) or a label.
The last two columns are optional: the point's weight in the nominal fit (its fundamental
fraction, 1 when absent) and why the fit leaves it out (empty: it is used).
:func:`read_frd_csv` returns ``{operating_point: {amplitude: FRD}}``, :func:`read_frd_table`
the points' weights and flags too; every malformed cell is one ``ValueError`` line naming the
file, the line, the column and the allowed range. The format in full:
``docs/measured_design.md``.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from biped_zmp.design.frd import MIN_FREQUENCIES, frd_response, make_frd, operating_point_label
from biped_zmp.paper.equations import MOTOR_CENTRE_RAD
from biped_zmp.sysid.sine_sweep import IdentificationResult
from biped_zmp.util.validation import fail, range_text
from biped_zmp.util.yaml_files import read_text

__all__ = [
    "CSV_COLUMNS",
    "MIN_FREQUENCIES",
    "OPTIONAL_COLUMNS",
    "LEFT_OUT_REASONS",
    "MeasuredPoint",
    "read_frd_csv",
    "read_frd_table",
    "write_frd_csv",
    "identification_to_csv",
    "identifications_to_csv",
    "saturated_points_note",
    "SERVO_TOLERANCE",
    "MAX_PHASE_STEP_DEG",
    "operating_point_label",
]

#: The header, in the order :func:`write_frd_csv` writes it (any order is read).
CSV_COLUMNS = ("operating_point", "amplitude", "frequency_rad_s", "magnitude", "phase_deg")
#: Columns a file may add: the point's weight in the nominal fit (the fundamental fraction of
#: the measured response, in [0, 1]; 1 when absent) and why the fit leaves the point out
#: (one of :data:`LEFT_OUT_REASONS`, or empty).
OPTIONAL_COLUMNS = ("fundamental_fraction", "left_out")
#: Why a point is left out of the nominal fit: the trunk servo missed its set point by more
#: than :data:`SERVO_TOLERANCE` (the amplifier saturated).
LEFT_OUT_REASONS = ("servo_saturated",)

#: A point where the trunk servo missed its set point by more than this (``|servo - 1|``)
#: carries no weight in the package's own fit (``fit_nominal_model``'s ``servo_tolerance``):
#: the amplifier saturated. The export marks them in the ``left_out`` column.
SERVO_TOLERANCE = 0.02

#: Largest phase step [deg] between neighbouring frequencies of a family, as written: a
#: wrapped phase steps by less than a turn, and so does any phase a sweep can unwrap.
MAX_PHASE_STEP_DEG = 360.0

#: What each numeric column allows, for the messages.
_ALLOWED = {
    "amplitude": range_text(0.0, lo_open=True, unit="(excitation amplitude, motor rad)"),
    "frequency_rad_s": range_text(0.0, lo_open=True, unit="rad/s"),
    "magnitude": range_text(0.0, lo_open=True, unit="(linear output/input)"),
    "phase_deg": range_text(unit="deg (wrapped or unwrapped)"),
    "fundamental_fraction": range_text(0.0, 1.0, unit="(weight in the nominal fit), or empty"),
}
_POSITIVE = ("amplitude", "frequency_rad_s", "magnitude")


def _where(path, line: int, column: str | None = None) -> str:
    return f"{path} line {line}" + (f", column {column}" if column else "")


def _parse_number(text: str, path, line: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        fail(_where(path, line, column), _ALLOWED[column], text)
    if (
        not math.isfinite(value)
        or (column in _POSITIVE and value <= 0.0)
        or (column == "fundamental_fraction" and not 0.0 <= value <= 1.0)
    ):
        fail(_where(path, line, column), _ALLOWED[column], text)
    return value


def _parse_operating_point(text: str, path, line: int):
    """A finite number (motor rad) becomes a float key, anything else a label."""
    if not text:
        fail(
            _where(path, line, "operating_point"),
            "a number (trunk motor angle, motor rad) or a non-empty label",
            text,
        )
    try:
        value = float(text)
    except ValueError:
        return text
    if not math.isfinite(value):
        fail(
            _where(path, line, "operating_point"),
            "a finite number (trunk motor angle, motor rad) or a label",
            text,
        )
    return value


def _data_lines(path: Path):
    """(line number, text) of the lines that are neither blank nor comments."""
    # Decoded whole first: bytes that are not UTF-8 are one error naming the file.
    for number, text in enumerate(read_text(path, "measured CSV file").splitlines(), start=1):
        stripped = text.strip()
        if stripped and not stripped.startswith("#"):
            yield number, stripped


def _header(cells, path, line: int) -> dict:
    names = [c.strip() for c in cells]
    missing = [c for c in CSV_COLUMNS if c not in names]
    extra = [c for c in names if c not in CSV_COLUMNS + OPTIONAL_COLUMNS]
    repeated = sorted({c for c in names if names.count(c) > 1})
    if missing or extra or repeated:
        problems = "; ".join(
            p
            for p in (
                f"missing {', '.join(missing)}" if missing else "",
                f"extra {', '.join(extra)}" if extra else "",
                f"repeated {', '.join(repeated)}" if repeated else "",
            )
            if p
        )
        fail(
            _where(path, line, "header"),
            f"the columns {','.join(CSV_COLUMNS)}, each once, in any order, optionally "
            f"{' and '.join(OPTIONAL_COLUMNS)} ({problems})",
            ",".join(names),
        )
    return {name: names.index(name) for name in CSV_COLUMNS + OPTIONAL_COLUMNS if name in names}


@dataclass(frozen=True)
class MeasuredPoint:
    """One operating point of a CSV file (:func:`read_frd_table`)."""

    families: dict
    """amplitude [motor rad], increasing -> SISO FRD (``trunk_motor_angle`` -> ``zmp``)."""
    fundamental_fraction: dict
    """amplitude -> each point's weight in the nominal fit, in [0, 1] (1 if not given)."""
    left_out: dict
    """amplitude -> bool per point: the fit leaves it out (the ``left_out`` column)."""

    def fit_quality(self, include_left_out: bool = False) -> np.ndarray:
        """The per-point weights of ``fit_nominal_model`` in its pooled order (amplitudes,
        then frequencies): the fundamental fraction, 0 where left out unless
        ``include_left_out`` (the weights identify's own fit gives its points)."""
        return np.concatenate(
            [
                self.fundamental_fraction[a] * (include_left_out | ~self.left_out[a])
                for a in self.families
            ]
        )


def read_frd_csv(path) -> dict:
    """Measured families from a CSV file: ``{operating_point: {amplitude: FRD}}``.

    Parameters
    ----------
    path : str or Path
        The file (format above; ``docs/measured_design.md``).

    Returns
    -------
    dict
        Operating points in the order of first appearance: a float (motor rad) when the cell
        is a number, else the label; each maps amplitude [motor rad], increasing, -> SISO FRD
        (``trunk_motor_angle`` -> ``zmp``), frequencies increasing.

    Raises
    ------
    ValueError
        As :func:`read_frd_table`.
    """
    return {point: m.families for point, m in read_frd_table(path).items()}


def read_frd_table(path) -> dict:
    """Measured families with their per-point fit weights and flags:
    ``{operating_point: MeasuredPoint}``.

    Raises
    ------
    ValueError
        One line naming the file, the line, the column and the allowed range: a missing
        file, missing or extra columns, non-numeric cells, NaN/inf, magnitude <= 0, a
        fundamental fraction outside [0, 1], an unknown ``left_out`` reason, a repeated
        frequency within a family, a phase more than :data:`MAX_PHASE_STEP_DEG` from the
        neighbouring frequency's (:func:`_check_phases`), a family with fewer than :data:`MIN_FREQUENCIES`
        frequencies (or a single one), an operating point whose row holds no data, families
        of one operating point on different frequency grids, or a file without data rows.
    """
    path = Path(path)
    lines = _data_lines(path)
    first = next(lines, None)
    if first is None:
        fail(
            f"{path} line 1, header",
            f"a header {','.join(CSV_COLUMNS)} and data rows",
            "an empty file",
        )
    header_line, header_text = first
    column = _header(next(csv.reader([header_text])), path, header_line)
    rows: dict = {}  # point -> amplitude -> frequency -> (response, line, fraction, left out)
    for number, text in lines:
        cells = [c.strip() for c in next(csv.reader([text]))]
        if len(cells) != len(column):
            names = sorted(column, key=column.get)
            name = names[len(cells)] if len(cells) < len(names) else "(extra)"
            fail(
                _where(path, number, name),
                f"{len(names)} comma-separated cells ({','.join(names)})",
                f"{len(cells)} cells",
            )
        cell = {name: cells[i] for name, i in column.items()}
        point = _parse_operating_point(cell["operating_point"], path, number)
        data_columns = CSV_COLUMNS[1:]
        if not any(cell[c] for c in data_columns):
            fail(
                _where(path, number, "amplitude"),
                f"a row with data: operating point {operating_point_label(point)!r} has no "
                f"{', '.join(data_columns)}",
                "",
            )
        values = {c: _parse_number(cell[c], path, number, c) for c in data_columns}
        fraction = 1.0
        if cell.get("fundamental_fraction", ""):
            fraction = _parse_number(
                cell["fundamental_fraction"], path, number, "fundamental_fraction"
            )
        reason = cell.get("left_out", "")
        if reason and reason not in LEFT_OUT_REASONS:
            fail(
                _where(path, number, "left_out"),
                f"empty (the point is fitted) or one of {', '.join(LEFT_OUT_REASONS)}",
                reason,
            )
        family = rows.setdefault(point, {}).setdefault(values["amplitude"], {})
        w = values["frequency_rad_s"]
        if w in family:
            fail(
                _where(path, number, "frequency_rad_s"),
                f"a frequency not already given for operating point "
                f"{operating_point_label(point)!r}, amplitude {values['amplitude']:g} "
                f"(line {family[w][1]})",
                cell["frequency_rad_s"],
            )
        response = values["magnitude"] * np.exp(1j * math.radians(values["phase_deg"]))
        family[w] = (response, number, fraction, bool(reason), values["phase_deg"])
    if not rows:
        fail(f"{path} line {header_line + 1}", "at least one data row after the header", "no data")
    return {point: _point(point, amplitudes, path) for point, amplitudes in rows.items()}


def _point(point, amplitudes: dict, path) -> MeasuredPoint:
    families, fractions, flags = {}, {}, {}
    grid, grid_amplitude = None, None
    label = operating_point_label(point)
    for amplitude, family in sorted(amplitudes.items()):
        omega = np.array(sorted(family))
        last_line = max(row[1] for row in family.values())
        if omega.size < MIN_FREQUENCIES:
            what = "a single frequency" if omega.size == 1 else f"{omega.size} frequencies"
            fail(
                f"{_where(path, last_line, 'frequency_rad_s')}: number of distinct "
                f"frequencies of operating point {label!r}, amplitude {amplitude:g}",
                f"at least {MIN_FREQUENCIES} per family (this one has {what})",
                int(omega.size),
            )
        if grid is None:
            grid, grid_amplitude = omega, amplitude
        elif omega.shape != grid.shape or not np.allclose(omega, grid, rtol=1e-9, atol=0.0):
            odd = sorted(set(omega.tolist()) ^ set(grid.tolist()))
            line = family[odd[0]][1] if odd and odd[0] in family else last_line
            fail(
                _where(path, line, "frequency_rad_s"),
                f"the frequencies of amplitude {grid_amplitude:g} at operating point "
                f"{label!r} (every family of one operating point on one grid: "
                f"{grid.size} frequencies in [{grid[0]:g}, {grid[-1]:g}] rad/s)",
                float(odd[0]) if odd else float(omega[-1]),
            )
        _check_phases([family[w] for w in omega], omega, path, label, amplitude)
        response = np.array([family[w][0] for w in omega])
        families[amplitude] = make_frd(response, omega, name=f"G_{label}_A{amplitude:g}")
        fractions[amplitude] = np.array([family[w][2] for w in omega])
        flags[amplitude] = np.array([family[w][3] for w in omega], bool)
    return MeasuredPoint(families, fractions, flags)


def _check_phases(rows, omega, path, label, amplitude) -> None:
    """Refuse a phase more than :data:`MAX_PHASE_STEP_DEG` from its neighbouring frequency's,
    as written: a wrap moves it by less, and a measured sweep cannot resolve a full turn
    between two of its frequencies.  Of the pair, the point named is the one farther from
    the family's median phase (the outlier, such as 1e6 deg among values near 180 deg)."""
    phases = np.array([row[4] for row in rows])
    median = float(np.median(phases))
    for k in range(len(rows) - 1):
        if abs(phases[k + 1] - phases[k]) <= MAX_PHASE_STEP_DEG:
            continue
        far = abs(phases[k] - median) >= abs(phases[k + 1] - median)
        bad, other = (k, k + 1) if far else (k + 1, k)
        fail(
            _where(path, rows[bad][1], "phase_deg"),
            f"within {MAX_PHASE_STEP_DEG:g} deg of the phase at the neighbouring frequency "
            f"{omega[other]:g} rad/s ({phases[other]:g} deg, line {rows[other][1]}) of "
            f"operating point {label!r}, amplitude {amplitude:g}",
            float(phases[bad]),
        )


def _float_text(value) -> str:
    """Shortest text that reads back as the same double."""
    return repr(float(value))


def write_frd_csv(path, families_by_point: dict, *, comments=(), points=None) -> Path:
    """Write ``{operating_point: {amplitude: FRD}}`` in the format :func:`read_frd_csv` reads.

    Magnitudes and phases are written with full double precision (phase unwrapped per
    family, degrees), so reading back gives the same responses to rounding (~1e-15
    relative). The file is written to a temporary name and renamed, so a reader never
    sees half of it. ``comments``: lines written first, each prefixed with ``# ``.
    ``points``: ``{operating_point: {amplitude: (fundamental fractions, left-out reasons)}}``
    on each family's grid, written as the :data:`OPTIONAL_COLUMNS` (every point needs it).
    """
    path = Path(path)
    if not families_by_point:
        fail("families_by_point", "at least one operating point", families_by_point)
    rows = []
    for point, families in families_by_point.items():
        label = operating_point_label(point)
        if not label or "\n" in label:
            fail("operating_point", "a number or a non-empty one-line label", point)
        if not families:
            fail(f"operating point {label!r}", "at least one family", families)
        for amplitude, frd in families.items():
            omega, response = frd_response(frd)
            order = np.argsort(omega)
            omega, response = omega[order], response[order]
            phase = np.degrees(np.unwrap(np.angle(response)))
            extra = [()] * omega.size
            if points is not None:
                fractions, reasons = points[point][amplitude]
                extra = [
                    (_float_text(f), str(why))
                    for f, why in zip(np.asarray(fractions)[order], np.asarray(reasons)[order])
                ]
            for w, r, ph, more in zip(omega, response, phase, extra):
                rows.append(
                    (
                        label,
                        _float_text(amplitude),
                        _float_text(w),
                        _float_text(abs(r)),
                        _float_text(ph),
                        *more,
                    )
                )
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as handle:
        for line in comments:
            handle.write(f"# {line}\n")
        writer = csv.writer(handle, lineterminator="\n")
        writer.writerow(CSV_COLUMNS + (OPTIONAL_COLUMNS if points is not None else ()))
        writer.writerows(rows)
    os.replace(tmp, path)
    return path


def identification_to_csv(
    result: IdentificationResult, path, operating_point=MOTOR_CENTRE_RAD[1], *, comments=()
) -> Path:
    """Write an :class:`IdentificationResult`'s families (set point -> ZMP) as one operating
    point of the CSV format; default operating point: the trunk motor centre, 270 motor rad."""
    return identifications_to_csv({operating_point: result}, path, comments=comments)


def identifications_to_csv(results: dict, path, *, comments=()) -> Path:
    """Write several :class:`IdentificationResult` (``{operating point: result}``, e.g. one
    per trunk motor angle [motor rad]) into one CSV, one operating point each."""
    if not results:
        fail("results", "at least one operating point's identification", results)
    families = {point: {a: r.families[a] for a in r.amplitudes} for point, r in results.items()}
    notes = [saturated_points_note(r, point) for point, r in results.items()]
    header = (
        "simulated sine-sweep identification (Caballero et al. 2004, sec. 7.1)",
        "magnitude: normalised ZMP per trunk motor set point [motor rad]",
        "operating_point: trunk motor angle at the centre of the sweep [motor rad]",
        "fundamental_fraction: the point's weight in the nominal fit; left_out: why the fit "
        "leaves it out (biped-zmp design applies the same selection)",
        *comments,
        *(n for n in notes if n),
    )
    return write_frd_csv(
        path,
        families,
        comments=header,
        points={point: _point_quality(r) for point, r in results.items()},
    )


def _point_quality(result: IdentificationResult) -> dict:
    """amplitude -> (fundamental fractions, left-out reasons): identify's fit weights are the
    fractions where the servo followed (:func:`biped_zmp.sysid.nominal_fit.fit_nominal_model`)."""
    saturated = np.abs(result.response_array("servo") - 1.0) > SERVO_TOLERANCE
    return {
        a: (
            np.asarray(result.fundamental_fraction[i], float),
            np.where(saturated[i], LEFT_OUT_REASONS[0], ""),
        )
        for i, a in enumerate(result.amplitudes)
    }


def saturated_points_note(result: IdentificationResult, operating_point) -> str:
    """One comment line naming the points whose trunk servo missed its set point by more than
    :data:`SERVO_TOLERANCE` (weight 0 in the package's own fit), or "" if there are none."""
    servo = np.abs(result.response_array("servo") - 1.0)
    bad = servo > SERVO_TOLERANCE
    if not bad.any():
        return ""
    parts = [
        f"A = {a:g} at " + ", ".join(f"{w:.4g}" for w in result.omega[bad[i]]) + " rad/s"
        for i, a in enumerate(result.amplitudes)
        if bad[i].any()
    ]
    good = ~bad.any(axis=0)
    below = result.omega[: int(np.argmin(good))] if not good.all() else result.omega
    usable = f"; every amplitude follows up to {below[-1]:.4g} rad/s" if below.size else ""
    return (
        f"operating point {operating_point_label(operating_point)}: the trunk servo missed its "
        f"set point by more than {100 * SERVO_TOLERANCE:g} % (amplifier saturated) at "
        f"{int(bad.sum())} of {bad.size} points, which biped-zmp identify's own fit leaves out: "
        + "; ".join(parts)
        + usable
    )
