"""Linearization of the continuous part of the prototype and loop transfer functions
(Caballero et al. 2004, sec. 7, eqs. 9, 14).

Drake's ``Linearize`` of the *true* simulated prototype (plant + force-sensor ZMP estimator,
all continuous; a diagram with discrete state is refused before Drake is called, see
:func:`check_linearizable`), as python-control ``StateSpace`` objects with signal names. The
inner loop is an ideal position servo: the motor states are eliminated exactly
(:func:`eliminate_motor_states`), so the motor angles become the inputs. The discrete
controllers are combined afterwards in python-control
(:func:`biped_zmp.sysid.loop_functions.loop_transfer_functions`). The derivation and the
operating points: ``docs/identification.md``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import control as ct
import numpy as np
from pydrake.systems.framework import DiagramBuilder

from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import PlantState
from biped_zmp.model.prototype import add_prototype, fix_unused_inputs_to_zero
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.sysid.drake_linearization import (
    MixedStateError,
    NotLinearizableError,
    central_difference_linearization,
    check_linearizable,
    drake_linearize,
)
from biped_zmp.util.validation import check_number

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
    "SERVO_INPUTS",
    "CENTRE",
]

#: Inputs of the ideal-servo model: motor angle deviations [motor rad].
SERVO_INPUTS = ("ankle_motor_angle", "trunk_motor_angle")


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
