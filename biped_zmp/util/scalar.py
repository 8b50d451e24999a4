"""Scalar-type dispatch shared by the systems' math cores.

The same model functions run on floats (Python ``math``: fastest for the per-step callbacks),
Drake ``AutoDiffXd`` and ``symbolic.Expression`` (``pydrake.math``; Linearize, ToSymbolic and
Drake's feedthrough analysis), and float numpy arrays (numpy; the batched simulation of many
independent copies, :mod:`biped_zmp.simulation.batch`).  :func:`ops_for` picks the namespace;
value-dependent branches go through ``where_greater``, because a Python ``if`` on an Expression
or an array raises.
"""

from __future__ import annotations

import math

import numpy as np
import pydrake.math as drake_math
from pydrake.symbolic import Expression, Variable, if_then_else

__all__ = ["ops_for", "where_greater"]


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


def _where_greater_float(a, b, then_value, else_value):
    # The float path of where_greater without its type checks (per-step callbacks).
    return then_value if a > b else else_value


class _MathOps:
    sin, cos, sqrt, atan2 = math.sin, math.cos, math.sqrt, math.atan2
    acos, asin = math.acos, math.asin
    min, max = min, max
    where_greater = _where_greater_float


class _NumpyOps:
    sin, cos, sqrt, atan2 = np.sin, np.cos, np.sqrt, np.arctan2
    acos, asin = np.arccos, np.arcsin
    min, max = np.minimum, np.maximum
    where_greater = where_greater


class _DrakeOps:
    sin, cos, sqrt, atan2 = drake_math.sin, drake_math.cos, drake_math.sqrt, drake_math.atan2
    acos, asin = drake_math.acos, drake_math.asin
    min, max = drake_math.min, drake_math.max
    where_greater = where_greater


def ops_for(*values):
    """The math namespace for values like ``values``.

    ``sin, cos, sqrt, atan2, acos, asin, min, max, where_greater``: Python ``math`` when every
    value is a float or int (numpy float64 included), numpy when they are floats and float
    arrays, ``pydrake.math`` otherwise (AutoDiffXd, Expression, object arrays).
    """
    kind = _MathOps
    for x in values:
        if isinstance(x, (float, int)):
            continue
        if isinstance(x, np.ndarray) and x.dtype.kind == "f":
            kind = _NumpyOps
            continue
        return _DrakeOps
    return kind
