"""Scalar-type dispatch shared by the systems' math cores.

The same model functions run on floats (Python ``math``: fastest for the per-step callbacks),
Drake ``AutoDiffXd`` and ``symbolic.Expression`` (``pydrake.math``; Linearize, ToSymbolic and
Drake's feedthrough analysis), and float numpy arrays (numpy; the batched simulation of many
independent copies, :mod:`biped_zmp.simulation.batch`).  Value-dependent branches go through
:func:`where_greater`, because a Python ``if`` on an Expression or an array raises.
"""

from __future__ import annotations

import math

import numpy as np
import pydrake.math as drake_math
from pydrake.symbolic import Expression, Variable, if_then_else


class _MathOps:
    sin, cos, sqrt, atan2 = math.sin, math.cos, math.sqrt, math.atan2
    min, max = min, max


class _NumpyOps:
    sin, cos, sqrt, atan2 = np.sin, np.cos, np.sqrt, np.arctan2
    min, max = np.minimum, np.maximum


class _DrakeOps:
    sin, cos, sqrt, atan2 = drake_math.sin, drake_math.cos, drake_math.sqrt, drake_math.atan2
    min, max = drake_math.min, drake_math.max


def ops_for(x):
    """The math namespace (sin, cos, sqrt, atan2, min, max) for values like ``x``."""
    if isinstance(x, (float, int)):
        return _MathOps
    if isinstance(x, np.ndarray) and x.dtype.kind == "f":
        return _NumpyOps
    return _DrakeOps


def _is_symbolic(*values) -> bool:
    return any(isinstance(v, (Expression, Variable)) for v in values)


def where_greater(a, b, then_value, else_value):
    """``then_value if a > b else else_value`` for any scalar type (elementwise on arrays)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.where(a > b, then_value, else_value)
    if _is_symbolic(a, b, then_value, else_value):
        return if_then_else(a > b, Expression(then_value) if not isinstance(then_value, Expression)
                            else then_value,
                            Expression(else_value) if not isinstance(else_value, Expression)
                            else else_value)
    return then_value if a > b else else_value
