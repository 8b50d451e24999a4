"""Eq. 3 as a simulatable plant: the model the controller believes, with an amplifier limit.

:class:`MotorSpacePlant` integrates

    Psi(gamma) gamma_ddot + Phi gamma_dot + Upsilon(gamma) gamma_dot^2 + Delta(gamma)
        = sat(U, U_max)

for any object with the :meth:`~biped_zmp.paper.estimated_model.EstimatedMotorModel.motor_terms`
method (by default the paper's printed estimate), so the sliding-mode inner loop can be
studied without the full prototype.  ``sat`` is the amplifier's voltage saturation
``|U_i| <= U_max``.  The armature inductance is neglected: the lead's motor (R = 4 ohm) has an
electrical time constant L/R of the order of 0.1 ms, well below the 0.9 ms sample time, so
the current follows ``(U - k_e gamma_dot)/R`` within a sample and eq. 3 (first order in the
voltage) holds.

:func:`build_inner_loop_study` wires this plant to a
:class:`~biped_zmp.control.inner_loop.SlidingModeController` and a sinusoidal motor reference, with
loggers, for the sampling analysis (``analysis/inner_loop_sampling.py``) and the tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import BasicVector_, DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import LogVectorOutput
from pydrake.systems.scalar_conversion import TemplateSystem
import pydrake.math as drake_math

from biped_zmp.paper.estimated_model import EstimatedMotorModel, _require

#: Layout of the ``motor_state`` port: motor-shaft angles [motor rad] and speeds [motor rad/s],
#: positive in the sense that increases the SMART crank angle ``(gamma - gamma_c)/236``.
MotorState = namedview(
    "MotorState", ["gamma1_rad", "gamma2_rad", "gamma1_dot_rad_per_s", "gamma2_dot_rad_per_s"])

#: Layout of the ``motor_voltage_V`` vectors [V] (1 = ankle, 2 = trunk).
MotorVoltage = namedview("MotorVoltage", ["u1_V", "u2_V"])


def _check_voltage_limit(value, name: str) -> float:
    _require(isinstance(value, (int, float)) and not isinstance(value, bool)
             and not math.isnan(value) and value > 0, name,
             "a number > 0 (math.inf for no saturation)", value)
    return float(value)


@TemplateSystem.define("MotorSpacePlant_")
def MotorSpacePlant_(T):

    class Impl(LeafSystem_[T]):
        """Eq. 3 with an amplifier voltage saturation, as a continuous Drake system.

        .. pydrake_system::

            name: MotorSpacePlant
            input_ports:
            - motor_voltage_V
            output_ports:
            - motor_state

        Parameters
        ----------
        model : EstimatedMotorModel-like, optional
            Supplies Psi, Phi, Upsilon, Delta through ``motor_terms(gamma1, gamma2, sin,
            cos)``; default the printed estimate :class:`EstimatedMotorModel`.
        voltage_limit_V : float
            Amplifier saturation U_max [V], applied element-wise to the input;
            ``math.inf`` for none.
        initial_state : sequence of 4, optional
            Default ``(gamma1, gamma2, gamma1_dot, gamma2_dot)`` [motor rad, motor rad/s];
            defaults to the crank centres at rest.

        Notes
        -----
        Input ``motor_voltage_V`` (2) [V].  Output ``motor_state`` (4), layout
        :data:`MotorState`; it is the continuous state (no direct feedthrough).
        """

        def _construct(self, model: Optional[EstimatedMotorModel] = None,
                       voltage_limit_V: float = math.inf, initial_state=None,
                       converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._model = EstimatedMotorModel() if model is None else model
            _require(hasattr(self._model, "motor_terms"), "MotorSpacePlant.model",
                     "an object with motor_terms(gamma1, gamma2, sin, cos)", self._model)
            self._voltage_limit_V = _check_voltage_limit(
                voltage_limit_V, "MotorSpacePlant.voltage_limit_V")
            if initial_state is None:
                c = self._model.motor_centre_rad
                initial_state = (c[0], c[1], 0.0, 0.0)
            x0 = np.asarray(initial_state, dtype=float)
            _require(x0.shape == (4,) and np.all(np.isfinite(x0)),
                     "MotorSpacePlant.initial_state", "4 finite numbers", initial_state)
            self._initial_state = tuple(float(v) for v in x0)
            if T == float:
                self._sin, self._cos = math.sin, math.cos
                self._min, self._max = min, max
            else:
                self._sin, self._cos = drake_math.sin, drake_math.cos
                self._min, self._max = drake_math.min, drake_math.max
            self._u_port = self.DeclareVectorInputPort("motor_voltage_V", 2)
            index = self.DeclareContinuousState(BasicVector_[T](list(x0)), 2, 2, 0)
            self._x_port = self.DeclareStateOutputPort("motor_state", index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, model=other._model, voltage_limit_V=other._voltage_limit_V,
                            initial_state=other._initial_state, converter=converter)

        # ---------------------------------------------------------------- accessors
        def get_motor_voltage_input_port(self):
            return self._u_port

        def get_motor_state_output_port(self):
            return self._x_port

        @property
        def model(self):
            return self._model

        @property
        def voltage_limit_V(self) -> float:
            return self._voltage_limit_V

        # ------------------------------------------------------------------ physics
        def saturate(self, u):
            lim = self._voltage_limit_V
            if lim == math.inf:
                return u
            return self._max(-lim, self._min(lim, u))

        def accelerations(self, g1, g2, g1d, g2d, u1, u2):
            """gamma_ddot from eq. 3 (explicit 2x2 solve), voltages saturated first."""
            t = self._model.motor_terms(g1, g2, self._sin, self._cos)
            u1 = self.saturate(u1)
            u2 = self.saturate(u2)
            r1 = (u1 - t.phi11 * g1d - t.phi12 * g2d
                  - t.ups11 * g1d * g1d - t.ups12 * g2d * g2d - t.delta1)
            r2 = (u2 - t.phi21 * g1d - t.phi22 * g2d
                  - t.ups21 * g1d * g1d - t.ups22 * g2d * g2d - t.delta2)
            det = t.psi11 * t.psi22 - t.psi12 * t.psi21
            a1 = (t.psi22 * r1 - t.psi12 * r2) / det
            a2 = (t.psi11 * r2 - t.psi21 * r1) / det
            return a1, a2

        def DoCalcTimeDerivatives(self, context, derivatives):
            x = context.get_continuous_state_vector().CopyToVector()
            u = self._u_port.Eval(context)
            a1, a2 = self.accelerations(x[0], x[1], x[2], x[3], u[0], u[1])
            derivatives.get_mutable_vector().SetFromVector(np.array([x[2], x[3], a1, a2]))

    return Impl


MotorSpacePlant = MotorSpacePlant_[None]  # the float instantiation


# ------------------------------------------------------------------------ study diagram
@dataclass
class InnerLoopStudy:
    """Handles returned by :func:`build_inner_loop_study`."""

    diagram: object
    plant: object
    controller: object
    state_log: object  # motor_state, sampled every controller period
    reference_log: object  # motor_reference (6)
    command_log: object  # motor_voltage_V (2), as held
    sliding_log: object  # sliding_variables (2), as sampled

    def simulate(self, duration_s: float, step_s: Optional[float] = None) -> Simulator:
        """Run from the default context for ``duration_s`` and return the simulator.

        Integration is fixed-step third-order Runge-Kutta with one step per controller
        sample by default (``step_s``): the voltage is constant between samples and the
        continuous dynamics are slow (Psi/Phi is about 20 ms), so this matches an
        error-controlled RK5 at 1e-9 on every statistic the analysis reports (RMS error to
        1 %, band amplitudes to a few %) at a tenth of the cost.
        """
        simulator = Simulator(self.diagram)
        step = self.controller.gains.sample_period_s if step_s is None else step_s
        integrator = ResetIntegratorFromFlags(simulator, "runge_kutta3", step)
        integrator.set_fixed_step_mode(True)
        simulator.set_target_realtime_rate(0.0)
        simulator.Initialize()
        simulator.AdvanceTo(duration_s)
        return simulator

    def logs(self, simulator) -> dict:
        """The four logs as numpy arrays: ``t`` [s], ``x`` (4, n), ``r`` (6, n), ``u`` (2, n),
        ``phi`` (2, n).

        All are sampled at ``t_k = k Ts``.  Drake publishes before the discrete update due at
        the same instant, so ``x[:, k]`` and ``r[:, k]`` are the values at ``t_k`` while
        ``u[:, k]`` and ``phi[:, k]`` were computed at ``t_(k-1)`` from ``x[:, k-1]`` and
        ``r[:, k-1]`` (``u[:, k]`` is the voltage held over ``[t_(k-1), t_k)``).
        """
        ctx = simulator.get_context()
        out = {}
        for key, log in (("x", self.state_log), ("r", self.reference_log),
                         ("u", self.command_log), ("phi", self.sliding_log)):
            data = log.FindLog(ctx)
            out["t"] = data.sample_times()
            out[key] = data.data()
        return out


def build_inner_loop_study(*, gains=None, controller_model=None, plant_model=None,
                           plant_voltage_limit_V: Optional[float] = None,
                           amplitude_rad=(0.0, 50.0), frequency_rad_per_s=(1.0, 1.0),
                           centre_rad=None, initial_state=None) -> InnerLoopStudy:
    """Sliding-mode inner loop on a :class:`MotorSpacePlant`, tracking a motor sinusoid.

    Reference ``gamma_r,i(t) = centre_i + amplitude_i sin(frequency_i t)`` with its exact
    derivatives (pydrake ``Sine`` primitive).

    Parameters
    ----------
    gains : SlidingModeGains, optional
        Controller gains (default: the paper's, with the chosen voltage limit).
    controller_model, plant_model : EstimatedMotorModel-like, optional
        What the controller believes, and what the plant integrates (both default to the
        printed estimate).
    plant_voltage_limit_V : float, optional
        Amplifier saturation in the plant; defaults to ``gains.voltage_limit_V``.
    amplitude_rad, frequency_rad_per_s, centre_rad : pairs
        The reference [motor rad], [rad/s] and its centre (default the crank centres).
    initial_state : 4, optional
        Plant initial state (default: on the reference at t = 0).
    """
    # Imported here: inner_loop does not depend on this module.
    from biped_zmp.control.inner_loop import (SlidingModeController, SlidingModeGains,
                                      add_sinusoidal_motor_reference)

    gains = SlidingModeGains() if gains is None else gains
    controller_model = EstimatedMotorModel() if controller_model is None else controller_model
    plant_model = controller_model if plant_model is None else plant_model
    if plant_voltage_limit_V is None:
        plant_voltage_limit_V = gains.voltage_limit_V
    if centre_rad is None:
        centre_rad = tuple(controller_model.motor_centre_rad)
    if initial_state is None:
        initial_state = (centre_rad[0], centre_rad[1],
                         amplitude_rad[0] * frequency_rad_per_s[0],
                         amplitude_rad[1] * frequency_rad_per_s[1])

    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("motor_space_plant", MotorSpacePlant(
        model=plant_model, voltage_limit_V=plant_voltage_limit_V, initial_state=initial_state))
    controller = builder.AddNamedSystem(
        "sliding_mode_controller", SlidingModeController(gains=gains, model=controller_model))
    reference = add_sinusoidal_motor_reference(
        builder, centre_rad=centre_rad, amplitude_rad=amplitude_rad,
        frequency_rad_per_s=frequency_rad_per_s)
    builder.Connect(reference, controller.get_motor_reference_input_port())
    builder.Connect(plant.get_motor_state_output_port(),
                    controller.get_motor_state_input_port())
    builder.Connect(controller.get_motor_voltage_output_port(),
                    plant.get_motor_voltage_input_port())
    ts = gains.sample_period_s
    state_log = LogVectorOutput(plant.get_motor_state_output_port(), builder, ts)
    reference_log = LogVectorOutput(reference, builder, ts)
    command_log = LogVectorOutput(controller.get_motor_voltage_output_port(), builder, ts)
    sliding_log = LogVectorOutput(controller.get_sliding_variables_output_port(), builder, ts)
    diagram = builder.Build()
    diagram.set_name("inner_loop_study")
    return InnerLoopStudy(diagram, plant, controller, state_log, reference_log, command_log,
                          sliding_log)


def tracking_metrics(logs: dict, *, t_start_s: float, boundary_layer_rad_per_s,
                     voltage_limit_V: float) -> dict:
    """Summary of an inner-loop run after ``t_start_s`` (logs from :meth:`InnerLoopStudy.logs`).

    Returns per-joint numpy pairs: ``rms_e`` [motor rad], ``max_abs_e`` [motor rad],
    ``max_abs_e_dot`` [motor rad/s], ``max_abs_phi`` [motor rad/s], ``frac_phi_outside``
    (fraction of samples with ``|phi_i| > s_a,i``), ``frac_saturated`` (fraction of samples
    with ``|U_i|`` at the limit), and ``mean_e`` [motor rad].
    """
    t, x, r, u, phi = logs["t"], logs["x"], logs["r"], logs["u"], logs["phi"]
    m = t > t_start_s
    e = x[:2, m] - r[:2, m]
    ed = x[2:, m] - r[2:4, m]
    p = phi[:, m]
    sa = np.asarray(boundary_layer_rad_per_s, dtype=float)[:, None]
    if math.isinf(voltage_limit_V):
        sat = np.zeros(2)
    else:
        sat = np.mean(np.abs(u[:, m]) >= voltage_limit_V * (1 - 1e-12), axis=1)
    return {
        "rms_e": np.sqrt(np.mean(e ** 2, axis=1)),
        "mean_e": np.mean(e, axis=1),
        "max_abs_e": np.max(np.abs(e), axis=1),
        "max_abs_e_dot": np.max(np.abs(ed), axis=1),
        "max_abs_phi": np.max(np.abs(p), axis=1),
        "frac_phi_outside": np.mean(np.abs(p) > sa, axis=1),
        "frac_saturated": sat,
    }
