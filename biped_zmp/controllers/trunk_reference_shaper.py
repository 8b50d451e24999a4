"""An acceleration-limited trunk set point between the ZMP loop and the inner loop.

The ZMP moves with the trunk motor's acceleration through eq. 2's alpha_3 (Caballero et al.
2004, sec. 4, eq. 2), the term behind the right-half-plane zero: a set point that stops in
one sample (at a travel limit, or at the speed limit) is a ZMP spike.  This system follows
the outer loop's (position, speed) set point with the acceleration bounded, and brakes
toward the travel limits so that it can always stop inside them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_

from biped_zmp.paper.equations import SAMPLE_PERIOD_S
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.scalar import ops_for
from biped_zmp.util.validation import check_positive, fail

__all__ = [
    "TrunkReferenceShaperParams",
    "shaped_reference_step",
    "TrunkReferenceShaper_",
    "TrunkReferenceShaper",
]


@dataclass(frozen=True)
class TrunkReferenceShaperParams:
    """Limits of the shaped trunk set point (units in the names).

    ``tracking_time_constant_s`` is the time constant of the position correction inside the
    limits (well below the outer loop's crossover, so the shaper is transparent there).
    """

    acceleration_limit_motor_rad_s2: float
    speed_limit_motor_rad_per_s: float
    min_motor_rad: float
    max_motor_rad: float
    initial_motor_rad: float
    tracking_time_constant_s: float = 0.01
    sample_period_s: float = SAMPLE_PERIOD_S

    def __post_init__(self):
        n = "TrunkReferenceShaperParams."
        for name in (
            "acceleration_limit_motor_rad_s2",
            "speed_limit_motor_rad_per_s",
            "tracking_time_constant_s",
            "sample_period_s",
        ):
            check_positive(n + name, getattr(self, name))
        if not (np.isfinite(self.min_motor_rad) and np.isfinite(self.max_motor_rad)):
            fail(
                n + "min_motor_rad",
                "finite travel limits",
                (self.min_motor_rad, self.max_motor_rad),
            )
        if not self.min_motor_rad < self.max_motor_rad:
            fail(n + "max_motor_rad", f"> min_motor_rad = {self.min_motor_rad}", self.max_motor_rad)
        if not self.min_motor_rad <= self.initial_motor_rad <= self.max_motor_rad:
            fail(
                n + "initial_motor_rad",
                f"within [{self.min_motor_rad}, {self.max_motor_rad}]",
                self.initial_motor_rad,
            )


def _clip(ops, x, lo, hi):
    return ops.min(ops.max(x, lo), hi)


def shaped_reference_step(p: TrunkReferenceShaperParams, state, command_position, command_speed):
    """One sample of the shaper: ``state`` = (position, speed, acceleration) -> the next.

    The desired speed is the command's speed plus a correction toward the command's position
    that can stop at it, ``sign(e) min(|e| / tau, sqrt(2 a |e|))``, clipped to the speed limit
    and to the braking speed ``sqrt(2 a d)`` toward each travel limit at distance ``d``; the
    acceleration reaches it in one sample if it can, else is ``+-a``.  Any scalar type.
    """
    ops = ops_for(state[0], command_position, command_speed)
    pos, speed = state[0], state[1]
    a, T = p.acceleration_limit_motor_rad_s2, p.sample_period_s
    e = command_position - pos
    mag = ops.min(abs(e) / p.tracking_time_constant_s, ops.sqrt(2.0 * a * abs(e)))
    desired = command_speed + ops.where_greater(e, 0.0, mag, -mag)
    vmax = p.speed_limit_motor_rad_per_s
    desired = _clip(ops, desired, -vmax, vmax)
    to_hi = ops.sqrt(2.0 * a * ops.max(p.max_motor_rad - pos, 0.0))
    to_lo = ops.sqrt(2.0 * a * ops.max(pos - p.min_motor_rad, 0.0))
    desired = _clip(ops, desired, -to_lo, to_hi)
    acc = _clip(ops, (desired - speed) / T, -a, a)
    new_pos = _clip(ops, pos + speed * T + 0.5 * acc * T * T, p.min_motor_rad, p.max_motor_rad)
    return new_pos, speed + acc * T, acc


@template_system("TrunkReferenceShaper_", __name__)
def TrunkReferenceShaper_(T):

    class Impl(LeafSystem_[T]):
        """The trunk set point with bounded acceleration and braking before the travel limits.

        .. pydrake_system::

            name: TrunkReferenceShaper
            input_ports:
            - trunk_motor_command
            output_ports:
            - trunk_motor_reference

        ``trunk_motor_command`` (3): the outer loop's (position, speed, acceleration) set
        point [motor rad, /s, /s^2] (the acceleration is not read); ``trunk_motor_reference``
        (3): the shaped (position, speed, acceleration), the state, updated every sample.
        """

        def _construct(self, params: TrunkReferenceShaperParams = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if not isinstance(params, TrunkReferenceShaperParams):
                fail(
                    "TrunkReferenceShaper.params",
                    "a TrunkReferenceShaperParams",
                    type(params).__name__,
                )
            self.params = params
            self._command = self.DeclareVectorInputPort("trunk_motor_command", 3)
            index = self.DeclareDiscreteState(
                BasicVector_[T](np.array([params.initial_motor_rad, 0.0, 0.0]))
            )
            self.DeclareStateOutputPort("trunk_motor_reference", index)
            self.DeclarePeriodicDiscreteUpdateEvent(params.sample_period_s, 0.0, self._update)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, params=other.params, converter=converter)

        def _update(self, context, discrete_state):
            """Every sample: :func:`shaped_reference_step` on the command."""
            state = context.get_discrete_state_vector().CopyToVector()
            command = self._command.Eval(context)
            discrete_state.get_mutable_vector().SetFromVector(
                np.array(shaped_reference_step(self.params, state, command[0], command[1]))
            )

    return Impl


TrunkReferenceShaper = TrunkReferenceShaper_[None]
