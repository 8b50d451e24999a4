"""Branching that works for every Drake scalar type (float, AutoDiffXd, symbolic.Expression).

Drake analyses direct feedthrough by converting a system to ``symbolic.Expression``; a Python
``if`` on an Expression raises, so value-dependent branches go through :func:`where_greater`.
"""

from __future__ import annotations

from pydrake.symbolic import Expression, Variable, if_then_else


def _is_symbolic(*values) -> bool:
    return any(isinstance(v, (Expression, Variable)) for v in values)


def where_greater(a, b, then_value, else_value):
    """``then_value if a > b else else_value`` for any scalar type."""
    if _is_symbolic(a, b, then_value, else_value):
        return if_then_else(a > b, Expression(then_value) if not isinstance(then_value, Expression)
                            else then_value,
                            Expression(else_value) if not isinstance(else_value, Expression)
                            else else_value)
    return then_value if a > b else else_value
