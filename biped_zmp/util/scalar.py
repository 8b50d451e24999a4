"""Scalar-type dispatch shared by the systems' math cores.

The same model functions run on floats (Python ``math``: fastest for the per-step callbacks),
Drake ``AutoDiffXd`` and ``symbolic.Expression`` (``pydrake.math``; Linearize, ToSymbolic and
Drake's feedthrough analysis), float numpy arrays (numpy; the batched simulation of many
independent copies, :mod:`biped_zmp.simulation.batch`) and numba (the compiled closed loop,
:mod:`biped_zmp.simulation.kernel`).  :func:`ops_for` picks the namespace; value-dependent
branches go through ``where_greater``, because a Python ``if`` on an Expression or an array
raises.

A *float core* is a plain module-level function whose math (``sin, cos, sqrt, atan2, fmin,
fmax, where_greater, all_zero``) are globals of its module bound to the float backend;
:func:`rebind` makes copies of a set of such functions whose globals bind another backend
(:data:`NUMPY_MATH`, :data:`DRAKE_MATH`, or numba's), so one source serves every scalar type
(``docs/kernel.md``).
"""

from __future__ import annotations

import math
import types

import numpy as np
import pydrake.math as drake_math
from pydrake.symbolic import Expression, Variable, if_then_else

__all__ = [
    "ops_for",
    "where_greater",
    "backend_name",
    "FLOAT_MATH",
    "NUMPY_MATH",
    "DRAKE_MATH",
    "rebind",
]


def _is_symbolic(*values) -> bool:
    return any(isinstance(v, (Expression, Variable)) for v in values)


def where_greater(a, b, then_value, else_value):
    """``then_value if a > b else else_value`` for any scalar type (elementwise on arrays)."""
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return np.where(a > b, then_value, else_value)
    if _is_symbolic(a, b, then_value, else_value):
        return if_then_else(
            a > b,
            Expression(then_value) if not isinstance(then_value, Expression) else then_value,
            Expression(else_value) if not isinstance(else_value, Expression) else else_value,
        )
    return then_value if a > b else else_value


def _where_greater_float(a, b, then_value, else_value):
    # The float path of where_greater without its type checks (per-step callbacks).
    return then_value if a > b else else_value


def _all_zero_float(x) -> bool:
    return x == 0.0


def _all_zero_array(x) -> bool:
    return bool(np.all(np.equal(x, 0.0)))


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


def backend_name(*values) -> str:
    """``"float"``, ``"numpy"`` or ``"drake"``: the backend :func:`ops_for` picks."""
    kind = ops_for(*values)
    return "float" if kind is _MathOps else "numpy" if kind is _NumpyOps else "drake"


def _math_of(ops, all_zero) -> dict:
    return {
        "sin": ops.sin,
        "cos": ops.cos,
        "sqrt": ops.sqrt,
        "atan2": ops.atan2,
        "asin": ops.asin,
        "fmin": ops.min,
        "fmax": ops.max,
        "where_greater": ops.where_greater,
        "all_zero": all_zero,
    }


#: The names a float core takes from its backend, bound to Python floats (``math``, the
#: builtins ``min``/``max``, plain ``if``).
FLOAT_MATH = _math_of(_MathOps, _all_zero_float)
#: The same names on float arrays, one entry per copy.
NUMPY_MATH = _math_of(_NumpyOps, _all_zero_array)
#: The same names on AutoDiffXd and symbolic.Expression (``pydrake.math``, ``if_then_else``).
DRAKE_MATH = _math_of(_DrakeOps, _all_zero_float)


def rebind(functions, math_names: dict, wrap=None) -> types.SimpleNamespace:
    """Copies of the core ``functions`` whose globals bind ``math_names`` instead of their
    module's float math, as a namespace by function name.

    A core function calling another of ``functions`` by its global name calls the other's
    copy.  ``wrap`` (e.g. ``numba.njit(cache=True)``) is applied to every copy; the copies are
    placed in their globals before any is called, as numba resolves globals at compile time.
    """
    functions = list(functions)
    spaces = {}
    for fn in functions:
        module = fn.__module__
        if module not in spaces:
            space = dict(fn.__globals__)
            space.update(math_names)
            spaces[module] = space
    copies = {}
    for fn in functions:
        copy = types.FunctionType(
            fn.__code__, spaces[fn.__module__], fn.__name__, fn.__defaults__, fn.__closure__
        )
        copy.__qualname__ = fn.__qualname__
        copy.__module__ = fn.__module__
        copy.__doc__ = fn.__doc__
        copies[fn.__name__] = copy if wrap is None else wrap(copy)
    for space in spaces.values():
        space.update(copies)
    return types.SimpleNamespace(**copies)
