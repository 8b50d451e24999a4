"""The regulator schedule of a measured design (Caballero et al. 2004, sec. 10, with N regions):
one sampled regulator per operating point, the regions ordered by distance from the trunk
centre, as plain data for ``schedule.yaml`` (format: ``docs/measured_design.md``).
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from biped_zmp.design.frd import operating_point_label
from biped_zmp.paper import equations as pm
from biped_zmp.util.validation import is_number

__all__ = [
    "SCHEDULE_HEADER",
    "SCHEDULE_HYSTERESIS_MOTOR_RAD",
    "regulator_schedule",
    "schedule_switching",
]

#: Widest hysteresis band a schedule puts on a region boundary [motor rad]: the centre/end
#: default of :class:`~biped_zmp.controllers.zmp_controller.ZmpControllerParams`.
SCHEDULE_HYSTERESIS_MOTOR_RAD = 20.0


def _num_den(sys) -> dict:
    tf = ct.tf(sys)
    return {
        "num": np.atleast_1d(np.asarray(tf.num[0][0], float)).tolist(),
        "den": np.atleast_1d(np.asarray(tf.den[0][0], float)).tolist(),
    }


def schedule_switching(points, centre_motor_rad: float = pm.MOTOR_CENTRE_RAD[1]):
    """How the outer loop switches among the regulators of numeric operating points, or None.

    :class:`~biped_zmp.controllers.zmp_controller.ZmpHinfController` switches on the distance
    of the trunk set point from the SMART centre (sec. 10), so the regions are ordered by
    ``|point - centre|``; the boundaries are the midpoints between neighbouring distances
    and each band is at most :data:`SCHEDULE_HYSTERESIS_MOTOR_RAD` wide, narrowed to half
    the distance to either neighbouring boundary (bands never overlap, the first stays
    above 0). None when a point is a label or two points lie at one distance.
    """
    if not points or not all(is_number(p) for p in points):
        return None
    distance = {float(p): abs(float(p) - centre_motor_rad) for p in points}
    order = sorted(distance, key=distance.get)
    d = [distance[p] for p in order]
    if any(b - a <= 1e-9 for a, b in zip(d, d[1:])):
        return None
    thresholds = [0.5 * (a + b) for a, b in zip(d, d[1:])]
    widths = []
    for i, t in enumerate(thresholds):
        below = t - (thresholds[i - 1] if i else 0.0)
        above = thresholds[i + 1] - t if i + 1 < len(thresholds) else math.inf
        widths.append(min(SCHEDULE_HYSTERESIS_MOTOR_RAD, 0.5 * below, 0.5 * above))
    return {
        "on": "|trunk motor set point - trunk_centre_motor_rad| [motor rad]",
        "trunk_centre_motor_rad": float(centre_motor_rad),
        "region_order": [operating_point_label(p) for p in order],
        "thresholds_motor_rad": thresholds,
        "hysteresis_motor_rad": widths,
    }


def regulator_schedule(designs: dict) -> dict:
    """The regulator per operating region (Caballero et al. 2004, sec. 10), plain data.

    Numeric operating points [trunk motor rad] are sorted and the region bounds are the
    midpoints between neighbours (the outer regions extend to -inf and +inf). Labels cannot
    be ordered: their bounds are None unless there is a single region. ``switching``
    (:func:`schedule_switching`) is what the outer loop runs: regions by distance from the
    trunk centre.
    """
    points = list(designs)
    numeric = all(is_number(p) for p in points)
    if numeric:
        points = sorted(points, key=float)
    regions = []
    for i, point in enumerate(points):
        d = designs[point]
        if numeric or len(points) == 1:
            lower = -math.inf if i == 0 else 0.5 * (float(points[i - 1]) + float(point))
            upper = (
                math.inf if i == len(points) - 1 else 0.5 * (float(point) + float(points[i + 1]))
            )
        else:
            lower = upper = None
        r = d.discrete
        regions.append(
            {
                "name": d.label,
                "operating_point_motor_rad": float(point) if is_number(point) else None,
                "lower_motor_rad": lower,
                "upper_motor_rad": upper,
                "sample_period_s": float(r.sample_period_s),
                "discretization": r.method,
                "regulator_output": "speed",
                "error_sign": int(pm.ERROR_SIGN),
                "A": r.A.tolist(),
                "B": r.B.tolist(),
                "C": r.C.tolist(),
                "D": float(r.D),
                "K": r.K.tolist(),
                "integrator_gain": float(r.integrator_gain),
                "continuous_position_controller": _num_den(d.controller),
            }
        )
    return {"switching": schedule_switching(points), "regions": regions}


SCHEDULE_HEADER = """\
# Regulator schedule designed from measured frequency responses
# (Caballero et al. 2004, secs. 7.1-7.2 and 10; docs/measured_design.md).
# One region per operating point [trunk motor angle, motor rad]; bounds are midpoints.
# switching: what the outer loop runs (ZmpHinfController, N regions): regions ordered by the
# distance of the trunk set point from the SMART centre, a hysteresis band on each boundary
# (null when the points are labels or two lie at one distance from the centre).
# Per region, sampled speed regulator (eq. 17), e = zmp - zmp_ref [normalised ZMP]:
#   x[k+1] = A x[k] + B e[k],  v[k] = C x[k] + D e[k]  [trunk motor speed set point, motor rad/s]
# continuous_position_controller: C(s) num/den, e -> trunk motor angle set point [motor rad].
"""
