"""Sampled frequency responses (python-control ``FrequencyResponseData``) of SISO systems.

The identified families are FRDs; the design layer compares them with models and loops.
"""

from __future__ import annotations

import control as ct
import numpy as np

__all__ = ["make_frd", "frd_response", "operating_point_label", "MIN_FREQUENCIES"]

#: Fewest distinct frequencies per measured family: two rigid-fit coefficients and a
#: fourth-order cover (eq. 10) need at least five points.
MIN_FREQUENCIES = 5


def operating_point_label(point) -> str:
    """The text of an operating point as the CSV and file names show it (``270``, ``centre``)."""
    if isinstance(point, (int, float, np.integer, np.floating)) and not isinstance(point, bool):
        return f"{float(point):g}"
    return str(point)


def make_frd(
    response, omega, *, inputs="trunk_motor_angle", outputs="zmp", name: str | None = None
) -> ct.FrequencyResponseData:
    """SISO FRD from complex samples ``response`` at ``omega`` [rad/s]."""
    response = np.asarray(response, dtype=complex).reshape(-1)
    omega = np.asarray(omega, dtype=float).reshape(-1)
    return ct.frd(response, omega, inputs=[inputs], outputs=[outputs], name=name)


def frd_response(frd: ct.FrequencyResponseData) -> tuple[np.ndarray, np.ndarray]:
    """(omega, complex response) of a SISO FRD, omega increasing."""
    omega = np.asarray(frd.omega, float)
    resp = np.asarray(frd.frdata if hasattr(frd, "frdata") else frd.fresp, complex).reshape(-1)
    return omega, resp
