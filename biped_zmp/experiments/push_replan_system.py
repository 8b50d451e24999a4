"""The re-planning outer loop as a Drake system (Caballero et al. 2004, sec. 4): the
estimator and the planner of :mod:`biped_zmp.experiments.push_replan` in one periodic update
at the inner loop's sample, and the builder that puts it in the single-support cascade in
place of the ZMP loop.  Float only: each re-plan is a linear program (HiGHS through highspy).  Its
twin is :func:`~biped_zmp.experiments.push_replan.run_replanning` on the compiled cascade;
their agreement: ``tests/test_push_replan.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import EventStatus, LeafSystem

from biped_zmp.experiments.push_replan import ReplanningLoop, ReplanParams
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.model.single_support import SingleSupportModel
from biped_zmp.simulation.single_support import (
    SingleSupportConfig,
    SingleSupportDiagram,
    build_single_support_diagram,
)
from biped_zmp.util.validation import fail

__all__ = ["ReplanningTrunkReference", "build_single_support_replanning_diagram"]


class ReplanningTrunkReference(LeafSystem):
    """Inputs ``zmp`` (1, the measured ZMP) and ``motor_state`` (6: angles, speeds); output
    ``trunk_motor_reference`` (3: angle, speed, acceleration), the plan's reference for the
    last sample taken.  The loop's state is abstract, so its update is an unrestricted one,
    which Drake applies before the instant's discrete updates: the inner loop's update at a
    sample reads the reference of that same sample (the compiled twin's order), and a
    logger (a publish at the end of a step) the one before.  Abstract state: the
    :class:`~biped_zmp.experiments.push_replan.ReplanningLoop` (estimator state, the plans,
    the re-plans' records); a context's clone deep-copies it, its solver included, so that
    contexts re-plan independently."""

    def __init__(self, config: SingleSupportConfig, replan: ReplanParams | None = None):
        super().__init__()
        replan = ReplanParams() if replan is None else replan
        T = float(config.inner_loop.sample_period_s)
        if abs(replan.sample_period_s - T) > 1e-15:
            fail("ReplanParams.sample_period_s", f"the inner loop's {T} s", replan.sample_period_s)
        p = config.params
        sensors = ForceSensorParams(foot=p.foot) if config.sensors is None else config.sensors
        rest = SingleSupportModel(p).rest_state()[[1, 2, 3, 5, 6, 7]]
        self.replan = replan
        self._zmp = self.DeclareVectorInputPort("zmp", 1)
        self._motors = self.DeclareVectorInputPort("motor_state", 6)
        self._state = self.DeclareAbstractState(
            AbstractValue.Make(ReplanningLoop(p, sensors, replan, rest))
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(T, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "trunk_motor_reference",
            3,
            self._calc_reference,
            prerequisites_of_calc={self.abstract_state_ticket(self._state)},
        )

    def loop(self, context) -> ReplanningLoop:
        """The loop's state in ``context`` (its records: the re-plans so far)."""
        return context.get_abstract_state(self._state).get_value()

    def _update(self, context, state):
        loop = state.get_mutable_abstract_state(self._state).get_mutable_value()
        loop.sample(
            context.get_time(),
            float(self._zmp.Eval(context)[0]),
            np.asarray(self._motors.Eval(context), dtype=float),
        )
        return EventStatus.Succeeded()

    def _calc_reference(self, context, output):
        output.SetFromVector(np.asarray(self.loop(context).last_reference, dtype=float))


def build_single_support_replanning_diagram(
    config: SingleSupportConfig | None = None, replan: ReplanParams | None = None
) -> tuple[SingleSupportDiagram, ReplanningTrunkReference]:
    """The single-support cascade with the ZMP loop open and the re-planning loop's
    reference as the inner loop's trunk reference; returns the diagram and the loop's system."""
    config = SingleSupportConfig(closed_loop=False) if config is None else config
    config = dataclasses.replace(config, closed_loop=False)
    system = ReplanningTrunkReference(config, replan)
    return build_single_support_diagram(config, trunk_reference=system), system
