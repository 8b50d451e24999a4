"""Drake's ``Linearize`` with the checks a user needs first: a diagram with discrete state
or a system that cannot be scalar-converted is refused before Drake is called
(:func:`check_linearizable`), the result as a python-control ``StateSpace`` with signal names
(:func:`drake_linearize`), and a central-difference linearization to check it against.
"""

from __future__ import annotations

import control as ct
import numpy as np
from pydrake.systems.framework import Diagram
from pydrake.systems.primitives import Linearize

__all__ = [
    "MixedStateError",
    "NotLinearizableError",
    "check_linearizable",
    "drake_linearize",
    "central_difference_linearization",
]


class NotLinearizableError(ValueError):
    """The system cannot be handed to Drake's ``Linearize``; the message says why."""


class MixedStateError(NotLinearizableError):
    """The system holds both continuous and discrete (or abstract) state.

    Drake's ``Linearize`` would abort the process on it.  Linearize the continuous
    sub-diagram instead (e.g. :func:`build_open_loop_diagram`) and combine it with the
    discrete controllers in python-control (:func:`loop_transfer_functions`).
    """


# ------------------------------------------------------------------------------ checks
def _subsystems_with(system, predicate, prefix=""):
    """Names (path) of leaf systems under ``system`` for which ``predicate(leaf)`` holds."""
    name = prefix + system.get_name()
    if isinstance(system, Diagram):
        found = []
        for sub in system.GetSystems():
            found += _subsystems_with(sub, predicate, name + "/")
        return found
    return [name] if predicate(system) else []


def check_linearizable(system, context=None) -> None:
    """Raise before Drake's ``Linearize`` could abort the process.

    Parameters
    ----------
    system : pydrake System
        The system (usually a Diagram) to be linearized.
    context : pydrake Context, optional
        Its context; if given, its state layout is checked too.

    Raises
    ------
    MixedStateError
        Continuous and discrete (or abstract) state together; the message names the leaf
        systems that hold discrete or abstract state.
    NotLinearizableError
        Abstract state only, or a system that cannot be converted to AutoDiffXd.
    """
    n_cont = system.num_continuous_states()
    n_disc_groups = system.num_discrete_state_groups()
    n_abstract = system.num_abstract_states()
    if context is not None:
        n_cont = context.num_continuous_states()
        n_disc_groups = context.num_discrete_state_groups()
        n_abstract = context.num_abstract_states()
    if n_abstract > 0 or (n_cont > 0 and n_disc_groups > 0):
        holders = _subsystems_with(
            system, lambda s: s.num_discrete_state_groups() > 0 or s.num_abstract_states() > 0
        )
        kind = "abstract" if n_abstract > 0 else "discrete"
        raise MixedStateError(
            f"cannot linearize {system.get_name()!r}: it has {n_cont} continuous states and "
            f"{n_disc_groups} discrete state group(s), {n_abstract} abstract state(s) "
            f"({kind} state in: {', '.join(holders) or '?'}). Drake's Linearize aborts the "
            "process on mixed continuous/discrete diagrams: linearize the continuous "
            "sub-diagram (biped_zmp.sysid.linearize.build_open_loop_diagram) and combine it with "
            "the discrete controllers in python-control (loop_transfer_functions)."
        )
    if system.ToAutoDiffXdMaybe() is None:
        bad = _subsystems_with(system, lambda s: s.ToAutoDiffXdMaybe() is None)
        raise NotLinearizableError(
            f"cannot linearize {system.get_name()!r}: not convertible to AutoDiffXd "
            f"(non-convertible systems: {', '.join(bad) or '?'}); build an analysis "
            "sub-diagram without loggers, visualizers or Python VectorSystems"
        )


def _port_labels(port) -> list[str]:
    n = port.size()
    name = port.get_name()
    return [name] if n == 1 else [f"{name}[{i}]" for i in range(n)]


def drake_linearize(
    system,
    context,
    input_port: str | None,
    output_ports: list[str],
    *,
    state_names: list[str] | None = None,
    name: str | None = None,
    equilibrium_check_tolerance: float = 1e-6,
) -> ct.StateSpace:
    """Drake ``Linearize`` of ``system`` at ``context``, as a named python-control StateSpace.

    Parameters
    ----------
    system : pydrake System
        Purely continuous (or purely discrete) and AutoDiffXd-convertible; checked by
        :func:`check_linearizable` before Drake is called.
    context : pydrake Context
        Operating point (must be an equilibrium; inputs not linearized must be fixed or
        connected).
    input_port : str or None
        Name of the (exported) input port to linearize about; None for no input.
    output_ports : list of str
        Names of the output ports; their linearizations are stacked in this order.
    state_names : list of str, optional
        Labels of the states (default ``x[i]``).
    name : str, optional
        Name of the returned system.
    equilibrium_check_tolerance : float
        Passed to ``Linearize``.

    Returns
    -------
    control.StateSpace
        Inputs labelled ``port`` or ``port[i]``, outputs likewise.
    """
    check_linearizable(system, context)
    if not output_ports:
        raise ValueError("drake_linearize: output_ports must name at least one output port")
    in_port = system.GetInputPort(input_port) if input_port is not None else None
    blocks = []
    for out_name in output_ports:
        out_port = system.GetOutputPort(out_name)
        kwargs = dict(
            equilibrium_check_tolerance=equilibrium_check_tolerance,
            output_port_index=out_port.get_index(),
        )
        if in_port is not None:
            kwargs["input_port_index"] = in_port.get_index()
        lin = Linearize(system, context, **kwargs)
        blocks.append(lin)
    A, B = np.array(blocks[0].A()), np.array(blocks[0].B())
    C = np.vstack([np.array(b.C()) for b in blocks])
    D = np.vstack([np.array(b.D()) for b in blocks])
    n = A.shape[0]
    if in_port is None:
        B = np.zeros((n, 0))
        D = np.zeros((C.shape[0], 0))
    inputs = _port_labels(in_port) if in_port is not None else []
    outputs = sum((_port_labels(system.GetOutputPort(o)) for o in output_ports), [])
    states = state_names if state_names is not None else [f"x[{i}]" for i in range(n)]
    if len(states) != n:
        raise ValueError(f"state_names has {len(states)} labels for {n} states")
    return ct.ss(
        A, B, C, D, inputs=inputs, outputs=outputs, states=states, name=name or system.get_name()
    )


def central_difference_linearization(
    system,
    context,
    input_port: str | None,
    output_ports: list[str],
    *,
    relative_step: float = 1e-5,
    state_scale=None,
    input_scale=None,
):
    """(A, B, C, D) of a continuous system by central finite differences.

    Each state / input is perturbed by ``h_j = relative_step * scale_j`` (default scale
    ``max(1, |x_j|)``), the time derivatives (``EvalTimeDerivatives``) and the outputs are
    evaluated at ``x +- h_j e_j`` and differenced: truncation error O(h^2), rounding
    O(eps / h).  Used to check Drake's ``Linearize`` (``tests/test_linearize.py``).
    """
    ctx = context.Clone()
    x0 = ctx.get_continuous_state_vector().CopyToVector()
    in_port = system.GetInputPort(input_port) if input_port is not None else None
    u0 = in_port.Eval(ctx).copy() if in_port is not None else np.zeros(0)
    outs = [system.GetOutputPort(o) for o in output_ports]

    def evaluate(x, u):
        ctx.SetContinuousState(x)
        if in_port is not None:
            in_port.FixValue(ctx, u)
        xdot = system.EvalTimeDerivatives(ctx).CopyToVector()
        y = np.concatenate([p.Eval(ctx) for p in outs])
        return xdot, y

    sx = np.maximum(1.0, np.abs(x0)) if state_scale is None else np.asarray(state_scale)
    su = np.maximum(1.0, np.abs(u0)) if input_scale is None else np.asarray(input_scale)
    n, m = x0.size, u0.size
    _, y0 = evaluate(x0, u0)
    A, C = np.zeros((n, n)), np.zeros((y0.size, n))
    B, D = np.zeros((n, m)), np.zeros((y0.size, m))
    for j in range(n):
        h = relative_step * sx[j]
        e = np.zeros(n)
        e[j] = h
        fp, yp = evaluate(x0 + e, u0)
        fm, ym = evaluate(x0 - e, u0)
        A[:, j] = (fp - fm) / (2 * h)
        C[:, j] = (yp - ym) / (2 * h)
    for j in range(m):
        h = relative_step * su[j]
        e = np.zeros(m)
        e[j] = h
        fp, yp = evaluate(x0, u0 + e)
        fm, ym = evaluate(x0, u0 - e)
        B[:, j] = (fp - fm) / (2 * h)
        D[:, j] = (yp - ym) / (2 * h)
    evaluate(x0, u0)
    return A, B, C, D
