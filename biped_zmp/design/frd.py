"""Sampled frequency responses (python-control ``FrequencyResponseData``) of SISO systems.

The identified families are FRDs; the design layer compares them with models and loops.
"""

from __future__ import annotations

import control as ct
import numpy as np

__all__ = ["make_frd", "frd_response"]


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
