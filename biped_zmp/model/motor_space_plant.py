"""Eq. 3 as a simulatable plant: the model the controller believes, with an amplifier limit.

:class:`MotorSpacePlant` integrates

    Psi(gamma) gamma_ddot + Phi gamma_dot + Upsilon(gamma) gamma_dot^2 + Delta(gamma)
        = sat(U, U_max)

(Caballero et al. 2004, sec. 8, eq. 3) for any object with the
:meth:`~biped_zmp.paper.estimated_model.EstimatedMotorModel.motor_terms` method (by default the
printed estimate), so the sliding-mode inner loop can be studied without the full prototype
(:func:`biped_zmp.controllers.inner_loop.build_inner_loop_study`).  ``sat`` is the amplifier's
voltage saturation ``|U_i| <= U_max``.  The armature inductance is neglected: an electrical
time constant L/R of about 0.1 ms is well below the 0.9 ms sample time, so the current follows
``(U - k_e gamma_dot)/R`` within a sample and eq. 3 (first order in the voltage) holds.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector_, LeafSystem_

from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.scalar import ops_for
from biped_zmp.util.validation import is_number, require

__all__ = ["MotorState", "MotorSpacePlant", "MotorSpacePlant_"]

#: Layout of the ``motor_state`` port: motor-shaft angles [motor rad] and speeds [motor rad/s],
#: positive in the sense that increases the SMART crank angle ``(gamma - gamma_c)/236``.
MotorState = namedview(
    "MotorState", ["gamma1_rad", "gamma2_rad", "gamma1_dot_rad_per_s", "gamma2_dot_rad_per_s"]
)


def _check_voltage_limit(value, name: str) -> float:
    require(
        is_number(value) and not math.isnan(value) and value > 0,
        name,
        "a number > 0 (math.inf for no saturation)",
        value,
    )
    return float(value)


@template_system("MotorSpacePlant_", __name__)
def MotorSpacePlant_(T):
    """Scalar-type template of :class:`MotorSpacePlant`."""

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

        def _construct(
            self,
            model: EstimatedMotorModel | None = None,
            voltage_limit_V: float = math.inf,
            initial_state=None,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            self._model = EstimatedMotorModel() if model is None else model
            require(
                hasattr(self._model, "motor_terms"),
                "MotorSpacePlant.model",
                "an object with motor_terms(gamma1, gamma2, sin, cos)",
                self._model,
            )
            self._voltage_limit_V = _check_voltage_limit(
                voltage_limit_V, "MotorSpacePlant.voltage_limit_V"
            )
            if initial_state is None:
                c = self._model.motor_centre_rad
                initial_state = (c[0], c[1], 0.0, 0.0)
            x0 = np.asarray(initial_state, dtype=float)
            require(
                x0.shape == (4,) and np.all(np.isfinite(x0)),
                "MotorSpacePlant.initial_state",
                "4 finite numbers",
                initial_state,
            )
            self._initial_state = tuple(float(v) for v in x0)
            self._u_port = self.DeclareVectorInputPort("motor_voltage_V", 2)
            index = self.DeclareContinuousState(BasicVector_[T](list(x0)), 2, 2, 0)
            self._x_port = self.DeclareStateOutputPort("motor_state", index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                model=other._model,
                voltage_limit_V=other._voltage_limit_V,
                initial_state=other._initial_state,
                converter=converter,
            )

        # ---------------------------------------------------------------- accessors
        def get_motor_voltage_input_port(self):
            """Input port ``motor_voltage_V`` (2) [V]."""
            return self._u_port

        def get_motor_state_output_port(self):
            """Output port ``motor_state`` (4), layout :data:`MotorState`."""
            return self._x_port

        @property
        def model(self):
            """The EstimatedMotorModel-like object integrated."""
            return self._model

        @property
        def voltage_limit_V(self) -> float:
            """The amplifier saturation U_max [V]."""
            return self._voltage_limit_V

        # ------------------------------------------------------------------ physics
        def saturate(self, u, ops=None):
            """``u`` clipped to ``+-voltage_limit_V`` (``ops``: :func:`ops_for` namespace)."""
            lim = self._voltage_limit_V
            if lim == math.inf:
                return u
            ops = ops_for(u) if ops is None else ops
            return ops.max(-lim, ops.min(lim, u))

        def accelerations(self, g1, g2, g1d, g2d, u1, u2):
            """gamma_ddot from eq. 3 (explicit 2x2 solve), voltages saturated first."""
            ops = ops_for(g1)
            t = self._model.motor_terms(g1, g2, ops.sin, ops.cos)
            u1 = self.saturate(u1, ops)
            u2 = self.saturate(u2, ops)
            r1 = (
                u1
                - t.phi11 * g1d
                - t.phi12 * g2d
                - t.ups11 * g1d * g1d
                - t.ups12 * g2d * g2d
                - t.delta1
            )
            r2 = (
                u2
                - t.phi21 * g1d
                - t.phi22 * g2d
                - t.ups21 * g1d * g1d
                - t.ups22 * g2d * g2d
                - t.delta2
            )
            det = t.psi11 * t.psi22 - t.psi12 * t.psi21
            a1 = (t.psi22 * r1 - t.psi12 * r2) / det
            a2 = (t.psi11 * r2 - t.psi21 * r1) / det
            return a1, a2

        def DoCalcTimeDerivatives(self, context, derivatives):
            """[gamma_dot, gamma_ddot] from eq. 3 at the held voltage."""
            x = MotorState(context.get_continuous_state_vector().CopyToVector())
            u = self._u_port.Eval(context)
            g1d, g2d = x.gamma1_dot_rad_per_s, x.gamma2_dot_rad_per_s
            a1, a2 = self.accelerations(x.gamma1_rad, x.gamma2_rad, g1d, g2d, u[0], u[1])
            derivatives.get_mutable_vector().SetFromVector(np.array([g1d, g2d, a1, a2]))

    return Impl


MotorSpacePlant = MotorSpacePlant_[None]  # the float instantiation
