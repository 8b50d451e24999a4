"""Linearization of the continuous part of the prototype and loop transfer functions
(Caballero et al. 2004, sec. 7, eqs. 9, 14).

Drake's ``Linearize`` of the *true* simulated prototype (plant + force-sensor ZMP estimator,
all continuous; a diagram with discrete state is refused before Drake is called, see
:func:`check_linearizable`), as python-control ``StateSpace`` objects with signal names. The
inner loop is an ideal position servo: the motor states are eliminated exactly
(:func:`eliminate_motor_states`), so the motor angles become the inputs. The discrete
controllers are combined afterwards in python-control (:func:`loop_transfer_functions`, with
the error sign of :data:`biped_zmp.paper.equations.ERROR_SIGN`). The derivation and the
operating points: ``docs/identification.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import control as ct
import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import Linearize

from biped_zmp.controllers.zmp_controller import discretize_regulator
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import PlantState
from biped_zmp.model.prototype import add_prototype, fix_unused_inputs_to_zero
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.paper.equations import ERROR_SIGN
from biped_zmp.util.validation import check_number, require

__all__ = [
    "MixedStateError",
    "NotLinearizableError",
    "check_linearizable",
    "drake_linearize",
    "central_difference_linearization",
    "OperatingPoint",
    "OpenLoopDiagram",
    "build_open_loop_diagram",
    "PrototypeLinearization",
    "linearize_prototype",
    "eliminate_motor_states",
    "linearize_along_travel",
    "LoopTransferFunctions",
    "loop_transfer_functions",
    "discrete_outer_loop_controller",
    "frequency_response",
    "SERVO_INPUTS",
    "CENTRE",
]

#: Inputs of the ideal-servo model: motor angle deviations [motor rad].
SERVO_INPUTS = ("ankle_motor_angle", "trunk_motor_angle")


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


# ------------------------------------------------------------------ prototype diagram
@dataclass(frozen=True)
class OperatingPoint:
    """Motor angles [motor rad] of a static operating point (level platform, no loads)."""

    ankle_motor_rad: float = 50.0
    trunk_motor_rad: float = 270.0

    def __post_init__(self):
        for name in ("ankle_motor_rad", "trunk_motor_rad"):
            check_number(
                f"OperatingPoint.{name}",
                getattr(self, name),
                allowed="a finite number of motor rad",
            )


#: The SMART centres (the paper's model's operating point, Caballero et al. 2004, sec. 8).
CENTRE = OperatingPoint()


@dataclass
class OpenLoopDiagram:
    """Plant + estimator with the motor voltage exported (purely continuous)."""

    diagram: object
    context: object
    plant: object
    estimator: object
    operating_point: OperatingPoint
    x_plant: np.ndarray  # static equilibrium state of the plant
    u_hold: np.ndarray  # holding voltage [V]
    cell_forces_N: np.ndarray  # static (rear, front) load-cell forces [N]
    state_names: list
    #: Indices of gamma1, gamma2, gamma1_dot, gamma2_dot in the diagram's state vector.
    motor_state_indices: dict


def _estimator_state_names(n_filter: int) -> list[str]:
    names = [f"filter_rear[{k}]" for k in range(n_filter)]
    names += [f"filter_front[{k}]" for k in range(n_filter)]
    return names + ["zmp_hold"]


def build_open_loop_diagram(
    operating_point: OperatingPoint = CENTRE,
    *,
    params: PrototypeParams | None = None,
    sensor_params: ForceSensorParams | None = None,
) -> OpenLoopDiagram:
    """The continuous part of the cascade: BipedPlant + ForceSensorZmpEstimator.

    Exported ports: input ``motor_voltage_V`` (2) [V]; outputs ``zmp`` (estimated, normalised),
    ``true_zmp``, ``motor_state`` (4).  Platform motion, foot loads and force noise are fixed
    at zero.  The returned context is at the static equilibrium of ``operating_point``, the
    voltage input fixed at the holding voltage and the filter at steady state.
    """
    params = PrototypeParams() if params is None else params
    sensor_params = ForceSensorParams(foot=params.foot) if sensor_params is None else sensor_params
    op = operating_point

    b = DiagramBuilder()
    proto = add_prototype(
        b,
        params,
        sensor_params,
        ankle_motor_rad=op.ankle_motor_rad,
        trunk_motor_rad=op.trunk_motor_rad,
    )
    fix_unused_inputs_to_zero(b, proto)
    plant, est, rest = proto.plant, proto.estimator, proto.rest
    x0, u0, cells = rest.plant_state, rest.holding_voltage_V, rest.cell_forces_N
    b.ExportInput(plant.get_motor_voltage_input_port(), "motor_voltage_V")
    b.ExportOutput(est.GetOutputPort("zmp"), "zmp")
    b.ExportOutput(plant.GetOutputPort("true_zmp"), "true_zmp")
    b.ExportOutput(plant.GetOutputPort("motor_state"), "motor_state")
    diagram = b.Build()
    diagram.set_name("prototype_open_loop")
    ctx = diagram.CreateDefaultContext()
    proto.set_rest_state(ctx)
    diagram.GetInputPort("motor_voltage_V").FixValue(ctx, u0)

    # Locate the plant's states in the diagram vector (marker test, layout-independent).
    n_plant = plant.num_continuous_states()
    n_total = diagram.num_continuous_states()
    probe = ctx.Clone()
    plant.GetMyMutableContextFromRoot(probe).SetContinuousState(np.arange(1.0, n_plant + 1.0) * 1e7)
    full = probe.get_continuous_state_vector().CopyToVector()
    plant_idx = [int(np.flatnonzero(full == (k + 1) * 1e7)[0]) for k in range(n_plant)]
    names = [""] * n_total
    for k, idx in enumerate(plant_idx):
        names[idx] = PlantState.get_fields()[k]
    est_names = _estimator_state_names(sensor_params.filter_state_space()[0].shape[0])
    rest = [i for i in range(n_total) if i not in plant_idx]
    for i, nm in zip(rest, est_names):
        names[i] = nm
    return OpenLoopDiagram(
        diagram=diagram,
        context=ctx,
        plant=plant,
        estimator=est,
        operating_point=op,
        x_plant=x0,
        u_hold=u0,
        cell_forces_N=cells,
        state_names=names,
        motor_state_indices={
            "gamma1": plant_idx[0],
            "gamma2": plant_idx[1],
            "gamma1_dot": plant_idx[4],
            "gamma2_dot": plant_idx[5],
        },
    )


@dataclass
class PrototypeLinearization:
    """Linear models of the true prototype at one operating point.

    Attributes
    ----------
    voltage_model : control.StateSpace
        Drake's linearization of plant + estimator: inputs ``motor_voltage_V[0..1]`` [V],
        outputs ``zmp``, ``true_zmp``, ``motor_state[0..3]``, 17 states.
    servo_model : control.StateSpace
        Inner loop as an ideal position servo (exact elimination): inputs
        ``ankle_motor_angle``, ``trunk_motor_angle`` [motor rad], output ``zmp``.
    trunk_to_zmp : control.StateSpace
        SISO ``trunk_motor_angle`` -> ``zmp``, the model comparable with eq. 9 (G_P).
    operating_point : OperatingPoint
    open_loop : OpenLoopDiagram
    """

    voltage_model: ct.StateSpace
    servo_model: ct.StateSpace
    trunk_to_zmp: ct.StateSpace
    operating_point: OperatingPoint
    open_loop: OpenLoopDiagram = field(repr=False)

    def minimal_trunk_to_zmp(self, tol: float = 1e-9) -> ct.StateSpace:
        """``trunk_to_zmp`` without unobservable/uncontrollable states (``ct.minreal``).

        Order 8 at every operating point: the sensor filter (4; the rear and front cells'
        identical filters combine), the trunk structural mode and the ankle mode.  The
        default tolerance of ``ct.minreal`` misses the filter cancellation away from the
        centre; 1e-9 finds it (response unchanged to 1e-10).
        """
        return ct.minreal(self.trunk_to_zmp, tol=tol, verbose=False)


def eliminate_motor_states(
    sys: ct.StateSpace,
    angle_idx,
    rate_idx,
    *,
    outputs=None,
    input_names=SERVO_INPUTS,
    tolerance: float = 1e-9,
) -> ct.StateSpace:
    """Treat motor angles (and their rates, s gamma) as inputs: the ideal-servo model.

    Parameters
    ----------
    sys : control.StateSpace
        Voltage-input linearization (states include the motor angles and rates).
    angle_idx, rate_idx : sequence of int
        State indices of gamma_i and gamma_i_dot (same order).
    outputs : list of str, optional
        Output labels to keep (default: all that have no gamma_dot feedthrough).
    input_names : sequence of str
        Labels of the new inputs (motor angle deviations).
    tolerance : float
        Relative size below which B of the remaining states, and the gamma_dot feedthrough of
        a kept output, count as zero.

    Returns
    -------
    control.StateSpace
        States: the remaining (non-motor) states, shifted by ``A_rv gamma`` (``docs/identification.md``).

    Raises
    ------
    ValueError
        If the voltage reaches a non-motor state directly, or a requested output has a
        gamma_dot feedthrough (its servo model would be improper).
    """
    A, B, C, D = (np.asarray(m, float) for m in (sys.A, sys.B, sys.C, sys.D))
    angle_idx, rate_idx = list(angle_idx), list(rate_idx)
    if len(angle_idx) != len(rate_idx) or len(input_names) != len(angle_idx):
        raise ValueError("angle_idx, rate_idx and input_names must have the same length")
    motor = angle_idx + rate_idx
    rest = [i for i in range(A.shape[0]) if i not in motor]
    Arr = A[np.ix_(rest, rest)]
    Arg = A[np.ix_(rest, angle_idx)]
    Arv = A[np.ix_(rest, rate_idx)]
    Br = B[rest, :]
    scale_b = max(np.abs(B).max(), 1e-300)
    if np.abs(Br).max() > tolerance * scale_b:
        raise ValueError(
            "eliminate_motor_states: the input reaches non-motor states directly "
            f"(max |B_r| = {np.abs(Br).max():.3g}); the ideal-servo elimination "
            "assumes the voltage acts on the motors only"
        )
    labels = list(sys.output_labels)
    keep = list(range(len(labels))) if outputs is None else [labels.index(o) for o in outputs]
    Cr = C[np.ix_(keep, rest)]
    Cg = C[np.ix_(keep, angle_idx)]
    Cv = C[np.ix_(keep, rate_idx)]
    scale_c = max(np.abs(C[keep]).max(), 1e-300)
    ok = np.abs(Cv).max(axis=1) <= tolerance * scale_c if Cv.size else np.ones(len(keep), bool)
    if outputs is not None and not np.all(ok):
        bad = [labels[keep[i]] for i in np.flatnonzero(~ok)]
        raise ValueError(
            f"eliminate_motor_states: output(s) {bad} depend on the motor rate "
            "directly (gamma_dot feedthrough): their ideal-servo model is improper"
        )
    keep = [k for k, good in zip(keep, ok) if good]
    Cr = C[np.ix_(keep, rest)]
    Cg = C[np.ix_(keep, angle_idx)]
    An = Arr
    Bn = Arr @ Arv + Arg
    Cn = Cr
    Dn = Cr @ Arv + Cg
    states = [sys.state_labels[i] for i in rest]
    return ct.ss(
        An,
        Bn,
        Cn,
        Dn,
        inputs=list(input_names),
        outputs=[labels[k] for k in keep],
        states=states,
        name=f"{sys.name}_servo",
    )


def linearize_prototype(
    operating_point: OperatingPoint = CENTRE,
    *,
    params: PrototypeParams | None = None,
    sensor_params: ForceSensorParams | None = None,
) -> PrototypeLinearization:
    """Linearize the true prototype (plant + estimator) at ``operating_point``.

    Drake's ``Linearize`` on :func:`build_open_loop_diagram`'s diagram (voltage input), then
    the exact ideal-servo elimination of the motor states (:func:`eliminate_motor_states`).

    Examples
    --------
    >>> lin = linearize_prototype()
    >>> g = lin.trunk_to_zmp            # compare with paper_models.plant_gp() (eq. 9)
    """
    ol = build_open_loop_diagram(operating_point, params=params, sensor_params=sensor_params)
    vm = drake_linearize(
        ol.diagram,
        ol.context,
        "motor_voltage_V",
        ["zmp", "true_zmp", "motor_state"],
        state_names=ol.state_names,
        name="prototype_voltage_model",
    )
    idx = ol.motor_state_indices
    servo = eliminate_motor_states(
        vm, [idx["gamma1"], idx["gamma2"]], [idx["gamma1_dot"], idx["gamma2_dot"]], outputs=["zmp"]
    )
    servo = ct.ss(
        servo.A,
        servo.B,
        servo.C,
        servo.D,
        inputs=list(SERVO_INPUTS),
        outputs=["zmp"],
        states=list(servo.state_labels),
        name="prototype_servo_model",
    )
    trunk = ct.ss(
        servo.A,
        servo.B[:, 1:2],
        servo.C,
        servo.D[:, 1:2],
        inputs=["trunk_motor_angle"],
        outputs=["zmp"],
        states=list(servo.state_labels),
        name="G_lin",
    )
    return PrototypeLinearization(
        voltage_model=vm,
        servo_model=servo,
        trunk_to_zmp=trunk,
        operating_point=operating_point,
        open_loop=ol,
    )


def linearize_along_travel(
    trunk_motor_rad=(70.0, 170.0, 270.0, 370.0, 470.0),
    *,
    ankle_motor_rad: float = 50.0,
    params: PrototypeParams | None = None,
    sensor_params: ForceSensorParams | None = None,
) -> list[PrototypeLinearization]:
    """:func:`linearize_prototype` at several trunk motor angles (the SMART travel)."""
    return [
        linearize_prototype(
            OperatingPoint(ankle_motor_rad, float(g)), params=params, sensor_params=sensor_params
        )
        for g in trunk_motor_rad
    ]


# ------------------------------------------------------------------ loop functions
def frequency_response(sys, omega) -> np.ndarray:
    """Complex SISO response at ``omega`` [rad/s] (continuous or discrete, or FRD)."""
    omega = np.atleast_1d(np.asarray(omega, float))
    if isinstance(sys, ct.FrequencyResponseData):
        resp = sys.eval(omega) if hasattr(sys, "eval") else sys(omega)
        return np.asarray(resp).reshape(-1)
    resp = ct.frequency_response(sys, omega)
    return np.asarray(resp.complex).reshape(-1)


@dataclass
class LoopTransferFunctions:
    """L, S, T and the control sensitivity K S of one loop (standard negative feedback).

    With u = C e and e = ``error_sign`` (r - y): K = error_sign C, L = G K, S = 1/(1 + L),
    T = L/(1 + L), CS = K S (reference -> trunk motor set point; |K S| = |C S|).
    """

    L: ct.StateSpace
    S: ct.StateSpace
    T: ct.StateSpace
    CS: ct.StateSpace
    error_sign: int
    sample_period_s: float | None
    closed_loop_poles: np.ndarray

    @property
    def stable(self) -> bool:
        p = self.closed_loop_poles
        if self.sample_period_s:
            return bool(np.all(np.abs(p) < 1.0))
        return bool(np.all(p.real < 0.0))

    def margins(self, omega=None) -> dict:
        """Gain margin, phase margin [deg] and their crossover frequencies [rad/s].

        Computed on a dense frequency grid (``ct.margin``'s polynomial method is badly
        conditioned on the discrete loop): gain crossover = lowest frequency with |L| = 1,
        phase margin there; gain margin = 1/|L| at the phase crossover (Re L < 0,
        Im L = 0) with the largest |L| < 1.
        """
        if omega is None:
            top = 1e4 if not self.sample_period_s else 0.999 * math.pi / self.sample_period_s
            omega = np.logspace(-3, math.log10(top), 20000)
        L = frequency_response(self.L, omega)
        mag = np.abs(L)
        out = {
            "gain_margin": math.inf,
            "phase_margin_deg": math.inf,
            "phase_crossover_rad_s": math.nan,
            "gain_crossover_rad_s": math.nan,
        }
        cross = np.flatnonzero((mag[:-1] - 1) * (mag[1:] - 1) < 0)
        if cross.size:
            k = cross[0]
            f = (0 - math.log(mag[k])) / (math.log(mag[k + 1]) - math.log(mag[k]))
            wc = math.exp(math.log(omega[k]) + f * (math.log(omega[k + 1]) - math.log(omega[k])))
            lc = frequency_response(self.L, [wc])[0]
            out["gain_crossover_rad_s"] = wc
            out["phase_margin_deg"] = float(
                180.0 + math.degrees(math.atan2(lc.imag, lc.real))
                if lc.imag <= 0
                else math.degrees(math.atan2(lc.imag, lc.real)) - 180.0
            )
        im = L.imag
        pc = np.flatnonzero((im[:-1] * im[1:] < 0) & (L.real[:-1] < 0))
        best = None
        for k in pc:
            f = im[k] / (im[k] - im[k + 1])
            wp = math.exp(math.log(omega[k]) + f * (math.log(omega[k + 1]) - math.log(omega[k])))
            lp = abs(frequency_response(self.L, [wp])[0])
            if lp < 1 and (best is None or lp > best[1]):
                best = (wp, lp)
        if best is not None:
            out["phase_crossover_rad_s"] = best[0]
            out["gain_margin"] = 1.0 / best[1]
        return out


def discrete_outer_loop_controller(
    controller, sample_period_s: float = 0.9e-3, *, delay_samples: int = 1
) -> ct.StateSpace:
    """The outer loop as :class:`~biped_zmp.controllers.zmp_controller.ZmpHinfController` runs it.

    Speed regulator R(s) = s C(s) discretised by Tustin
    (:func:`~biped_zmp.controllers.zmp_controller.discretize_regulator`), the position set point the
    forward-Euler integral ``T / (z - 1)`` of the held speed, and ``delay_samples`` samples of
    pipeline delay (the inner loop reads the set point computed at the previous sample).
    Input ``zmp_error``, output ``trunk_motor_angle``; linear part only (no limits).
    """
    T = float(sample_period_s)
    reg = discretize_regulator(controller, T, "tustin").as_statespace()
    # State-space products only: transfer-function arithmetic with poles this close to
    # z = 1 loses most of its digits.
    sys = reg * ct.ss([[1.0]], [[T]], [[1.0]], [[0.0]], T)  # x+ = x + T v, y = x
    for _ in range(int(delay_samples)):
        sys = ct.ss([[0.0]], [[1.0]], [[1.0]], [[0.0]], T) * sys
    return ct.ss(
        sys.A,
        sys.B,
        sys.C,
        sys.D,
        T,
        inputs=["zmp_error"],
        outputs=["trunk_motor_angle"],
        name="C_discrete",
    )


def loop_transfer_functions(
    plant,
    controller,
    *,
    error_sign: int = ERROR_SIGN,
    sample_period_s: float | None = None,
    plant_discretization: str = "zoh",
) -> LoopTransferFunctions:
    """L, S, T, K S of the ZMP loop from a (linearized) plant and a controller.

    Parameters
    ----------
    plant : LTI
        SISO ``trunk_motor_angle`` -> ``zmp`` (e.g. ``linearize_prototype().trunk_to_zmp`` or
        eq. 9), continuous.
    controller : LTI
        SISO u = C e, continuous or discrete (e.g. :func:`discrete_outer_loop_controller`).
        For the printed eqs. 15/16 use the unscaled form (Du/De) C
        (:func:`biped_zmp.design.hinf.unscaled_controller`).
    error_sign : {-1, +1}
        e = error_sign (zmp_ref - zmp); default the printed controllers' -1
        (:data:`biped_zmp.paper.equations.ERROR_SIGN`, e = zmp - zmp_ref).
    sample_period_s : float, optional
        If the controller is discrete, its sample period is used and the plant is
        discretised (``plant_discretization``, default zero-order hold).  If given with a
        continuous controller, the controller is discretised by Tustin.

    Returns
    -------
    LoopTransferFunctions
    """
    require(error_sign in (-1, 1), "error_sign", "-1 or +1", error_sign)
    g = ct.ss(plant)
    c = ct.ss(controller)
    if g.ninputs != 1 or g.noutputs != 1 or c.ninputs != 1 or c.noutputs != 1:
        raise ValueError("loop_transfer_functions: plant and controller must be SISO")
    if g.isdtime(strict=True):
        raise ValueError("loop_transfer_functions: the plant must be continuous-time")
    ts = None
    if c.isdtime(strict=True):
        ts = float(c.dt)
        if sample_period_s is not None and not math.isclose(ts, sample_period_s):
            raise ValueError(f"controller sample period {ts} != sample_period_s {sample_period_s}")
    elif sample_period_s is not None:
        ts = float(sample_period_s)
        c = ct.sample_system(c, ts, method="tustin")
    if ts is not None:
        g = ct.sample_system(g, ts, method=plant_discretization)
    k = error_sign * c
    L = g * k
    one = ct.ss([], [], [], [[1.0]], ts if ts is not None else 0)
    S = ct.feedback(one, L)
    T = ct.feedback(L, one)
    KS = ct.feedback(k, g)

    def named(sys, inp, out, name):
        return ct.ss(sys.A, sys.B, sys.C, sys.D, sys.dt, inputs=[inp], outputs=[out], name=name)

    L = named(L, "zmp_error_neg", "zmp", "L")
    S = named(S, "zmp_output_disturbance", "zmp", "S")
    T = named(T, "zmp_reference", "zmp", "T")
    KS = named(KS, "zmp_reference", "trunk_motor_angle", "CS")
    poles = np.linalg.eigvals(T.A) if T.nstates else np.zeros(0)
    return LoopTransferFunctions(
        L=L,
        S=S,
        T=T,
        CS=KS,
        error_sign=error_sign,
        sample_period_s=ts,
        closed_loop_poles=np.sort_complex(poles),
    )
