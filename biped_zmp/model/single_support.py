"""The single-support robot with a passive foot joint (Caballero et al. 2004, sec. 4, Figs. 3-4).

Stance foot, stance leg, trunk and swing leg in the sagittal plane; the stance ankle, the
trunk joint and the swing hip are driven by DC motors through rigid SMART linkages
(:mod:`biped_zmp.model.smart`).  The foot has a passive joint with the ground at its toe and
at its heel edge (Fig. 3): while the centre of pressure is strictly inside the foot the foot is
flat (no foot degree of freedom); when it reaches an edge the foot rotates about that edge
with zero torque there.  :class:`SingleSupportPlant` is the hybrid Drake system (mode in
discrete state, witness functions, a plastic impact when the foot lands flat again); with a
fixed ``mode`` it is purely continuous (for ``Linearize``).  Equations, frames and the choice
of every parameter: ``docs/single_support.md``.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import (
    BasicVector_,
    EventStatus,
    LeafSystem_,
    PublishEvent_,
    UnrestrictedUpdateEvent_,
    ValueProducer,
    WitnessFunctionDirection,
)

from biped_zmp.model.single_support_dynamics import (
    FLAT,
    HEEL,
    MODE_NAMES,
    MODES,
    TOE,
    SingleSupportModel,
    SingleSupportState,
)
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.scalar import ops_for
from biped_zmp.util.validation import check_choice, require

__all__ = [
    "FLAT",
    "TOE",
    "HEEL",
    "MODES",
    "MODE_NAMES",
    "SingleSupportState",
    "SingleSupportModel",
    "SingleSupportPlant",
    "SingleSupportPlant_",
]


def _allocate_object():
    return AbstractValue.Make(None)


_MOTOR_ROWS = [1, 2, 3, 5, 6, 7]


@template_system("SingleSupportPlant_", __name__)
def SingleSupportPlant_(T):

    class Impl(LeafSystem_[T]):
        """The single-support robot on its passive foot joint (hybrid, or in a fixed mode).

        .. pydrake_system::

            name: SingleSupportPlant
            input_ports:
            - motor_voltage_V
            - trunk_external_force_N
            output_ports:
            - state
            - motor_state
            - link_angles
            - load_cell_forces
            - true_zmp
            - ground_reaction
            - foot_angle
            - mode

        * ``motor_voltage_V`` (3): ankle, trunk, swing-hip amplifier commands [V].
        * ``trunk_external_force_N`` (2): (forward, upward) force on the trunk's push point.
        * ``state`` (8): :data:`SingleSupportState`.
        * ``motor_state`` (6): gamma1..3 [motor rad], gamma1..3_dot [motor rad/s].
        * ``link_angles`` (4): foot, stance leg, trunk, swing leg against the vertical [rad].
        * ``load_cell_forces`` (2): rear (heel) and front (toe) normal loads [N].
        * ``true_zmp`` (1): centre of pressure normalised to half the foot (+-1 = edges,
          positive toward the toes); exactly +-1 while the foot rotates about an edge.
        * ``ground_reaction`` (2): forward tangential and normal force of the ground [N].
        * ``foot_angle`` (1) [rad]; ``mode`` (1): FLAT 0, TOE 1, HEEL -1.

        With ``mode=None`` (default) the contact mode is discrete state (see
        :meth:`mode_state_index`) changed by witness functions: the flat foot starts to rotate
        when the centre of pressure reaches an edge, a rotating foot lands (plastic impact)
        when its angle returns to zero; the run ends (``ReachedTermination``) when the normal
        load falls below ``min_normal_load_N`` or ``|foot angle|`` reaches
        ``fall_foot_angle_rad``.  A per-step check restores the contact conditions after jumps
        of the inputs.  The termination message starts with ``"tipped: "`` and
        :attr:`last_trigger` holds its cause (``"fallen"`` or ``"lift_off"``), as
        :mod:`biped_zmp.simulation.monitors` expects.  With a fixed ``mode`` there is no
        discrete state and no event: the system is purely continuous.
        """

        def _construct(self, params: SingleSupportParams | None = None, mode=None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            params = SingleSupportParams() if params is None else params
            require(
                isinstance(params, SingleSupportParams),
                "SingleSupportPlant.params",
                "a SingleSupportParams",
                type(params).__name__,
            )
            if mode is not None:
                check_choice("SingleSupportPlant.mode", mode, MODES)
            self.params = params
            self.fixed_mode = mode
            self.model = SingleSupportModel(params)
            self._x0 = self.model.rest_state()
            self.DeclareContinuousState(BasicVector_[T](self._x0.tolist()), 4, 4, 0)
            self._u_port = self.DeclareVectorInputPort("motor_voltage_V", 3)
            self._f_port = self.DeclareVectorInputPort("trunk_external_force_N", 2)
            self.last_trigger = None
            hybrid = mode is None
            if hybrid:
                self._mode_index = self.DeclareDiscreteState(
                    BasicVector_[T]([float(FLAT), 0.0, 0.0, -1.0])
                )
            xc = {self.xc_ticket()}
            state_deps = {self.all_state_ticket()}
            self.DeclareVectorOutputPort("state", 8, self._calc_state, prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort(
                "motor_state", 6, self._calc_motor_state, prerequisites_of_calc=xc
            )
            self.DeclareVectorOutputPort(
                "link_angles", 4, self._calc_link_angles, prerequisites_of_calc=state_deps
            )
            self._dynamics = self.DeclareCacheEntry(
                description="single-support dynamics (xdot, reaction, ZMP)",
                value_producer=ValueProducer(allocate=_allocate_object, calc=self._calc_dynamics),
                prerequisites_of_calc={self.all_sources_ticket()},
            )
            dyn = {self._dynamics.ticket()}
            self.DeclareVectorOutputPort(
                "load_cell_forces", 2, self._calc_cells, prerequisites_of_calc=dyn
            )
            self.DeclareVectorOutputPort(
                "true_zmp", 1, self._calc_true_zmp, prerequisites_of_calc=dyn
            )
            self.DeclareVectorOutputPort(
                "ground_reaction", 2, self._calc_reaction, prerequisites_of_calc=dyn
            )
            self.DeclareVectorOutputPort(
                "foot_angle", 1, self._calc_foot_angle, prerequisites_of_calc=xc
            )
            self.DeclareVectorOutputPort(
                "mode", 1, self._calc_mode, prerequisites_of_calc=state_deps
            )
            self._witnesses = {}
            if hybrid:
                D = WitnessFunctionDirection.kPositiveThenNonPositive
                U = UnrestrictedUpdateEvent_[T]
                P = PublishEvent_[T]
                self._witnesses[FLAT] = [
                    self.MakeWitnessFunction(
                        "toe edge reached", D, self._toe_margin, U(self._do_start_rotation)
                    ),
                    self.MakeWitnessFunction(
                        "heel edge reached", D, self._heel_margin, U(self._do_start_rotation)
                    ),
                    self.MakeWitnessFunction(
                        "lift off", D, self._load_margin, P(self._do_terminate)
                    ),
                ]
                for m in (TOE, HEEL):
                    self._witnesses[m] = [
                        self.MakeWitnessFunction(
                            f"{MODE_NAMES[m]} rotation lands",
                            D,
                            self._rotation_angle,
                            U(self._do_land),
                        ),
                        self.MakeWitnessFunction(
                            "fallen", D, self._fall_margin, P(self._do_terminate)
                        ),
                        self.MakeWitnessFunction(
                            "lift off", D, self._load_margin, P(self._do_terminate)
                        ),
                    ]
                self.DeclarePerStepUnrestrictedUpdateEvent(self._do_contact_check)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, params=other.params, mode=other.fixed_mode, converter=converter)

        # Accessors -------------------------------------------------------------------------
        def get_motor_voltage_input_port(self):
            return self._u_port

        def get_trunk_external_force_input_port(self):
            return self._f_port

        def default_state(self) -> np.ndarray:
            """Flat foot at rest, motors at the SMART centres (all links upright)."""
            return self._x0.copy()

        def mode_state_index(self):
            """Index of the discrete state group ``[mode, time_of_last_switch_s,
            switch_count, time_of_first_switch_s]`` (hybrid plant only; ``[0, 0, 0, -1]``
            before the first switch)."""
            return self._mode_index

        def current_mode(self, context) -> int:
            """The contact mode in ``context``."""
            if self.fixed_mode is not None:
                return self.fixed_mode
            value = context.get_discrete_state(self._mode_index).GetAtIndex(0)
            return int(round(float(value.value() if hasattr(value, "value") else value)))

        # Calculations ----------------------------------------------------------------------
        def _inputs(self, context):
            u = self._u_port.Eval(context)
            f = self._f_port.Eval(context)
            if T is float:
                return u.tolist(), f.tolist()
            return u, f

        def _x(self, context):
            x = context.get_continuous_state_vector().CopyToVector()
            return x.tolist() if T is float else x

        def _calc_dynamics(self, context, abstract_value):
            """The cache entry: xdot, cells, true ZMP, reaction and the edge margins."""
            mode = self.current_mode(context)
            u, f = self._inputs(context)
            out = self.model.evaluate(mode, self._x(context), u, f)
            abstract_value.set_value(
                (
                    np.array(out["xdot"]),
                    np.array(out["cells"]),
                    np.array([self.model.zmp(out)]),
                    np.array([out["tangential_N"], out["normal_N"]]),
                    self.model.edge_margins(out),
                )
            )

        def DoCalcTimeDerivatives(self, context, derivatives):
            """xdot from the dynamics cache entry."""
            derivatives.get_mutable_vector().SetFromVector(self._dynamics.Eval(context)[0])

        def DoGetWitnessFunctions(self, context):
            """The witnesses of the current contact mode (none in a fixed mode)."""
            if self.fixed_mode is not None:
                return []
            return self._witnesses[self.current_mode(context)]

        def _calc_state(self, context, output):
            """state: the continuous state."""
            output.SetFromVector(context.get_continuous_state_vector().CopyToVector())

        def _calc_motor_state(self, context, output):
            """motor_state: gamma1..3 and their rates."""
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(x[_MOTOR_ROWS])

        def _calc_link_angles(self, context, output):
            """link_angles: foot, leg, trunk, swing leg against the vertical."""
            x = self._x(context)
            alpha, _, _, _ = self.model._kinematics(self.current_mode(context), x, ops_for(x[1]))
            output.SetFromVector(np.array(alpha))

        def _calc_cells(self, context, output):
            """load_cell_forces from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[1])

        def _calc_true_zmp(self, context, output):
            """true_zmp from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[2])

        def _calc_reaction(self, context, output):
            """ground_reaction from the dynamics cache entry."""
            output.SetFromVector(self._dynamics.Eval(context)[3])

        def _calc_foot_angle(self, context, output):
            """foot_angle: the passive joint's angle."""
            x = SingleSupportState(context.get_continuous_state_vector().CopyToVector())
            output.SetFromVector(np.array([x.foot_angle]))

        def _calc_mode(self, context, output):
            """mode: the contact mode as a number."""
            output.SetFromVector(np.array([float(self.current_mode(context))]))

        # Witnesses -------------------------------------------------------------------------
        def _toe_margin(self, context):
            """Flat: the toe-edge moment margin (zero when the ZMP reaches +1)."""
            return self._dynamics.Eval(context)[4][0]

        def _heel_margin(self, context):
            """Flat: the heel-edge moment margin (zero when the ZMP reaches -1)."""
            return self._dynamics.Eval(context)[4][1]

        def _load_margin(self, context):
            """Normal load above ``min_normal_load_N``, in units of the weight."""
            normal = self._dynamics.Eval(context)[3][1]
            return (normal - self.params.min_normal_load_N) / self.model.weight_N

        def _rotation_angle(self, context):
            """Rotating: the foot angle on the rotating side (zero when the foot lands)."""
            x = SingleSupportState(context.get_continuous_state_vector().CopyToVector())
            return -x.foot_angle if self.current_mode(context) == TOE else x.foot_angle

        def _fall_margin(self, context):
            """Rotating: ``fall_foot_angle_rad - |foot angle|``."""
            return self.params.fall_foot_angle_rad - self._rotation_angle(context)

        # Events ----------------------------------------------------------------------------
        def _set_mode(self, context, state, mode):
            value = context.get_discrete_state(self._mode_index).CopyToVector()
            t = context.get_time()
            first = value[3] if value[2] > 0 else t
            state.get_mutable_discrete_state(self._mode_index).SetFromVector(
                np.array([float(mode), t, value[2] + 1.0, first])
            )

        def _do_start_rotation(self, context, event, state):
            """Witness: the ZMP reached an edge, the foot starts to rotate about it."""
            margins = self._dynamics.Eval(context)[4]
            mode = TOE if margins[0] <= margins[1] else HEEL
            self._set_mode(context, state, mode)
            x = self._x(context)
            x[0] = 0.0 * x[0]
            x[4] = 0.0 * x[4]
            state.get_mutable_continuous_state().SetFromVector(np.array(x))
            return EventStatus.Succeeded()

        def _land(self, context, state, mode, x):
            x = self.model.landing_impact(mode, x)
            u, f = self._inputs(context)
            new_mode = self.model.contact_mode(x, u, f) if T is float else FLAT
            self._set_mode(context, state, new_mode)
            state.get_mutable_continuous_state().SetFromVector(np.array(x))

        def _do_land(self, context, event, state):
            """Witness: the rotating foot is flat again (plastic impact of the other edge)."""
            self._land(context, state, self.current_mode(context), self._x(context))
            return EventStatus.Succeeded()

        def _do_contact_check(self, context, state):
            """Per step: restore the contact conditions after a jump of the inputs."""
            if T is not float:
                return EventStatus.DidNothing()
            mode = self.current_mode(context)
            x = self._x(context)
            if mode == FLAT:
                margins = self._dynamics.Eval(context)[4]
                if margins[0] >= 0.0 and margins[1] >= 0.0:
                    return EventStatus.DidNothing()
                new = TOE if margins[0] < margins[1] else HEEL
                self._set_mode(context, state, new)
                return EventStatus.Succeeded()
            if (x[0] > 0.0 and mode == TOE) or (x[0] < 0.0 and mode == HEEL):
                self._land(context, state, mode, x)
                return EventStatus.Succeeded()
            return EventStatus.DidNothing()

        def _do_terminate(self, context, event):
            """Witness: the robot fell or lifted off; end the simulation."""
            t = context.get_time()
            mode = self.current_mode(context)
            normal = float(self._dynamics.Eval(context)[3][1])
            phi = float(context.get_continuous_state_vector().GetAtIndex(0))
            cause = "lift_off" if normal <= self.params.min_normal_load_N + 1e-9 else "fallen"
            # The "tipped: " prefix is what biped_zmp.simulation.monitors reads as a fall.
            message = (
                f"tipped: {cause}: single support ended (mode {MODE_NAMES[mode]}, foot "
                f"angle {phi:.4f} rad, normal load {normal:.1f} N) at t = {t:.6f} s"
            )
            self.last_trigger = {
                "cause": cause,
                "time_s": t,
                "foot_angle_rad": phi,
                "normal_load_N": normal,
                "message": message,
            }
            return EventStatus.ReachedTermination(self, message)

    return Impl


SingleSupportPlant = SingleSupportPlant_[None]
