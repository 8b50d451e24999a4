"""A regulator schedule file (``schedule.yaml`` of ``biped-zmp design``) as the outer loop's
regulators and region boundaries (Caballero et al. 2004, sec. 10, with N regions).

:func:`load_regulator_schedule` reads and checks the file and returns a
:class:`RegulatorSchedule`: the sampled speed regulators, innermost region first, and the
:class:`~biped_zmp.controllers.zmp_controller.ZmpControllerParams` that switch among them. The
format: ``docs/measured_design.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import control as ct
import numpy as np

from biped_zmp.controllers.discrete_regulator import (
    DISCRETIZATIONS,
    DiscreteRegulator,
    speed_regulator_tf,
)
from biped_zmp.controllers.zmp_controller import MAX_REGULATORS, ZmpControllerParams
from biped_zmp.util.validation import check_choice, fail, is_number
from biped_zmp.util.yaml_files import load_yaml

__all__ = [
    "RegulatorSchedule",
    "load_regulator_schedule",
    "CONSISTENCY_FREQUENCIES_RAD_S",
    "CONSISTENCY_TOLERANCE",
]

#: Where a region's sampled speed regulator is compared with s C(s) of its continuous
#: position controller [rad/s]: the loop band (eq. 16 on eq. 9 crosses over at 1 rad/s).
CONSISTENCY_FREQUENCIES_RAD_S = (0.1, 0.3, 1.0, 3.0)
#: Largest relative difference allowed there. Tustin's warping is (w T / 2)^2 / 3 = 2.4e-6
#: at 3 rad/s and 0.9 ms, ZOH's half-sample delay w T / 2 = 1.4e-3: 1 % flags a file whose
#: matrices and controller do not belong together, not the discretisation.
CONSISTENCY_TOLERANCE = 0.01

_REGION_KEYS = (
    "name",
    "operating_point_motor_rad",
    "sample_period_s",
    "discretization",
    "regulator_output",
    "error_sign",
    "A",
    "B",
    "C",
    "D",
    "K",
    "integrator_gain",
    "continuous_position_controller",
)


@dataclass(frozen=True)
class RegulatorSchedule:
    """The outer loop a ``schedule.yaml`` describes (:func:`load_regulator_schedule`).

    Pass ``outer_loop=schedule.params, regulators=schedule.regulators`` to
    :class:`~biped_zmp.simulation.cascade.CascadeConfig` (:meth:`cascade_fields`).
    """

    source: str
    """The file read."""
    names: tuple
    """Region names (the operating points' labels), innermost first."""
    operating_points_motor_rad: tuple
    """Trunk motor angle of each region's design [motor rad]."""
    distances_motor_rad: tuple
    """|operating point - trunk centre| of each region [motor rad], increasing."""
    regulators: tuple
    """One :class:`DiscreteRegulator` (e -> trunk speed set point) per region."""
    continuous_controllers: tuple
    """Each region's continuous position controller C(s) (e -> trunk motor angle)."""
    params: ZmpControllerParams
    """``base_params`` with the schedule's period, error sign and region boundaries."""

    def cascade_fields(self) -> dict:
        """``{"outer_loop": params, "regulators": regulators}`` for ``CascadeConfig(**...)``."""
        return {"outer_loop": self.params, "regulators": self.regulators}


def _number(where: str, value, *, positive: bool = False) -> float:
    if not (is_number(value) and math.isfinite(value)) or (positive and value <= 0):
        fail(where, "a finite number" + (" > 0" if positive else ""), value)
    return float(value)


def _array(where: str, value, shape) -> np.ndarray:
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        fail(where, f"a numeric array of shape {shape}", value)
    if a.size == 0 and 0 in shape:
        a = a.reshape(shape)
    if a.shape != shape or not np.all(np.isfinite(a)):
        fail(where, f"finite numbers in an array of shape {shape}", f"shape {a.shape}")
    return a


def _region(source: str, i: int, raw) -> tuple:
    """(name, point, DiscreteRegulator, C(s), error sign) of one region, checked."""
    where = f"{source}: regions[{i}]"
    if not isinstance(raw, dict):
        fail(where, "a mapping of the region's fields", raw)
    missing = [k for k in _REGION_KEYS if k not in raw]
    if missing:
        fail(
            f"{where} fields",
            f"all of {', '.join(_REGION_KEYS)} (missing {', '.join(missing)})",
            list(raw),
        )
    name = str(raw["name"])
    where = f"{source}: region {name!r}"
    point = _number(f"{where}.operating_point_motor_rad", raw["operating_point_motor_rad"])
    period = _number(f"{where}.sample_period_s", raw["sample_period_s"], positive=True)
    check_choice(f"{where}.discretization", raw["discretization"], DISCRETIZATIONS)
    if raw["regulator_output"] != "speed":
        fail(
            f"{where}.regulator_output",
            "'speed' (the sampled speed regulator of eq. 17)",
            raw["regulator_output"],
        )
    sign = raw["error_sign"]
    if sign not in (1, -1) or isinstance(sign, bool):
        fail(f"{where}.error_sign", "+1 or -1", sign)
    n = len(raw["A"]) if isinstance(raw["A"], list) else -1
    if n < 0:
        fail(f"{where}.A", "a square list of rows (or [] for a static gain)", raw["A"])
    A = _array(f"{where}.A", raw["A"], (n, n))
    B = _array(f"{where}.B", raw["B"], (n,))
    C = _array(f"{where}.C", raw["C"], (n,))
    K = _array(f"{where}.K", raw["K"], (n,))
    D = _number(f"{where}.D", raw["D"])
    k0 = _number(f"{where}.integrator_gain", raw["integrator_gain"])
    cpc = raw["continuous_position_controller"]
    if not isinstance(cpc, dict) or set(cpc) != {"num", "den"}:
        fail(f"{where}.continuous_position_controller", "a mapping with num and den", cpc)
    num = _array(f"{where}.continuous_position_controller.num", cpc["num"], (len(cpc["num"]),))
    den = _array(f"{where}.continuous_position_controller.den", cpc["den"], (len(cpc["den"]),))
    if den.size == 0 or den[0] == 0:
        fail(
            f"{where}.continuous_position_controller.den",
            "a leading coefficient != 0",
            den.tolist(),
        )
    try:
        controller = ct.tf(num, den)
        speed = speed_regulator_tf(
            controller, "position", f"{where}.continuous_position_controller"
        )
    except ValueError as error:
        raise ValueError(" ".join(str(error).split())) from None
    reg = DiscreteRegulator(
        A=A,
        B=B,
        C=C,
        D=D,
        K=K,
        integrator_gain=k0,
        continuous=speed,
        sample_period_s=period,
        method=str(raw["discretization"]),
    )
    if n:
        # ZmpHinfController's transfer relies on x + K dv moving the output by dv exactly.
        if abs(float(C @ K) - 1.0) > 1e-6:
            fail(f"{where}.K", "a conditioning gain with C K = 1", float(C @ K))
        rho = reg.conditioned_spectral_radius()
        if not rho < 1.0 + 1e-9:
            fail(
                f"{where}.K",
                "a conditioning gain with A (I - K C) stable (spectral radius < 1)",
                rho,
            )
    omega = np.asarray(CONSISTENCY_FREQUENCIES_RAD_S)
    z = np.exp(1j * omega * period)
    sampled = np.array([D + (C @ np.linalg.solve(zk * np.eye(n) - A, B) if n else 0.0) for zk in z])
    target = np.asarray(ct.frequency_response(speed, omega).complex).reshape(-1)
    error = float(np.max(np.abs(sampled / target - 1.0)))
    if not error <= CONSISTENCY_TOLERANCE:
        fail(
            f"{where}: the sampled regulator (A, B, C, D)",
            f"the speed regulator s C(s) of continuous_position_controller within "
            f"{100 * CONSISTENCY_TOLERANCE:g} % over {omega[0]:g}-{omega[-1]:g} rad/s "
            f"(relative difference {error:.3g})",
            "these matrices",
        )
    return name, point, reg, controller, int(sign)


def load_regulator_schedule(
    path, base_params: ZmpControllerParams | None = None
) -> RegulatorSchedule:
    """The outer loop of a ``schedule.yaml``: regulators innermost first and their params.

    Parameters
    ----------
    path : str or Path
        A file written by ``biped-zmp design`` (or by hand in its format).
    base_params : ZmpControllerParams, optional
        Travel limits, speed limit, feedforward, ... of the outer loop (default
        ``ZmpControllerParams()``; a cascade passes
        :func:`~biped_zmp.simulation.cascade.default_outer_loop_params`). Its
        ``sample_period_s`` and ``trunk_centre_motor_rad`` must be the schedule's; its error
        sign and region boundaries are replaced by the schedule's.

    Returns
    -------
    RegulatorSchedule

    Raises
    ------
    ValueError
        One line naming the file and the field: not a file or not YAML, a region with a
        missing or malformed field, regions at different periods or error signs, a period or
        centre other than ``base_params``', no ``switching`` (labels, or two points at one
        distance from the centre), boundaries that are not one fewer than the regions, not
        increasing, not between the regions' distances or with overlapping bands, matrices
        that do not realise their continuous controller, or more than
        :data:`~biped_zmp.controllers.zmp_controller.MAX_REGULATORS` regions.
    """
    source = str(path)
    path = Path(path)
    doc = load_yaml(path, "schedule file")
    if not isinstance(doc, dict) or not isinstance(doc.get("regions"), list) or not doc["regions"]:
        fail(f"{source}: regions", "a non-empty list of regions (one per operating point)", doc)
    base = ZmpControllerParams() if base_params is None else base_params
    if not isinstance(base, ZmpControllerParams):
        fail("base_params", "a ZmpControllerParams or None", type(base).__name__)
    raw_regions = doc["regions"]
    if len(raw_regions) > MAX_REGULATORS:
        fail(f"{source}: regions", f"at most {MAX_REGULATORS} regions", len(raw_regions))
    regions = [_region(source, i, r) for i, r in enumerate(raw_regions)]
    for field, k in (("sample_period_s", 2), ("error_sign", 4)):
        values = {r[k].sample_period_s if k == 2 else r[k] for r in regions}
        if len(values) > 1:
            fail(f"{source}: regions' {field}", "one value for every region", sorted(values))
    period, sign = regions[0][2].sample_period_s, regions[0][4]
    if abs(period - base.sample_period_s) > 1e-12 * base.sample_period_s:
        fail(
            f"{source}: sample_period_s",
            f"the outer loop's {base.sample_period_s} s (base_params.sample_period_s)",
            period,
        )
    by_name = {r[0]: r for r in regions}
    if len(by_name) != len(regions):
        fail(f"{source}: regions' names", "distinct names", [r[0] for r in regions])
    changes = dict(error_sign=sign, discretization=regions[0][2].method)
    centre = base.trunk_centre_motor_rad
    if len(regions) == 1:
        ordered = regions
        changes.update(switch_thresholds_motor_rad=None, switch_hysteresis_bands_motor_rad=None)
    else:
        ordered, thresholds, widths = _switching(source, doc.get("switching"), by_name, centre)
        changes.update(
            switch_thresholds_motor_rad=tuple(thresholds),
            switch_hysteresis_bands_motor_rad=tuple(widths),
        )
    try:
        params = dataclasses.replace(base, **changes)
    except ValueError as error:
        raise ValueError(f"{source}: switching: {error}") from None
    return RegulatorSchedule(
        source=source,
        names=tuple(r[0] for r in ordered),
        operating_points_motor_rad=tuple(r[1] for r in ordered),
        distances_motor_rad=tuple(abs(r[1] - centre) for r in ordered),
        regulators=tuple(r[2] for r in ordered),
        continuous_controllers=tuple(r[3] for r in ordered),
        params=params,
    )


def _switching(source: str, raw, by_name: dict, centre: float):
    """(regions innermost first, thresholds, hysteresis widths) of the ``switching`` block."""
    where = f"{source}: switching"
    if not isinstance(raw, dict):
        fail(
            where,
            "a mapping with region_order, thresholds_motor_rad and hysteresis_motor_rad "
            "(the design writes it when every operating point is a number at its own "
            "distance from the trunk centre)",
            raw,
        )
    for key in (
        "trunk_centre_motor_rad",
        "region_order",
        "thresholds_motor_rad",
        "hysteresis_motor_rad",
    ):
        if key not in raw:
            fail(
                f"{where} fields",
                "trunk_centre_motor_rad, region_order, thresholds_motor_rad, hysteresis_motor_rad",
                list(raw),
            )
    file_centre = _number(f"{where}.trunk_centre_motor_rad", raw["trunk_centre_motor_rad"])
    if abs(file_centre - centre) > 1e-9:
        fail(
            f"{where}.trunk_centre_motor_rad",
            f"the outer loop's trunk centre {centre:g} motor rad",
            file_centre,
        )
    order = [str(n) for n in raw["region_order"]] if isinstance(raw["region_order"], list) else None
    if order is None or sorted(order) != sorted(by_name):
        fail(
            f"{where}.region_order",
            f"each region name once: {', '.join(by_name)}",
            raw["region_order"],
        )
    ordered = [by_name[n] for n in order]
    distances = [abs(r[1] - centre) for r in ordered]
    n = len(ordered)
    for key in ("thresholds_motor_rad", "hysteresis_motor_rad"):
        values = raw[key]
        if not isinstance(values, list) or len(values) != n - 1:
            fail(
                f"{where}.{key}", f"{n - 1} numbers (one per boundary between {n} regions)", values
            )
    thresholds = [
        _number(f"{where}.thresholds_motor_rad[{i}]", v)
        for i, v in enumerate(raw["thresholds_motor_rad"])
    ]
    widths = [
        _number(f"{where}.hysteresis_motor_rad[{i}]", v)
        for i, v in enumerate(raw["hysteresis_motor_rad"])
    ]
    for i, t in enumerate(thresholds):
        if not distances[i] < t < distances[i + 1]:
            fail(
                f"{where}.thresholds_motor_rad[{i}]",
                f"a distance between regions {order[i]!r} and {order[i + 1]!r} "
                f"({distances[i]:g} < value < {distances[i + 1]:g} motor rad from the centre)",
                t,
            )
    return ordered, thresholds, widths
