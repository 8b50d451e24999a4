"""Run monitors: a tipping monitor (witness function) and a numerical guard stop the
:class:`~pydrake.systems.analysis.Simulator` at the instant something goes wrong, so that a
run ends with a :class:`RunOutcome` saying what happened, when and why.

:class:`TippingMonitor` watches the true centre of pressure of the two load cells (toe edge,
heel edge) and the total normal load (lift-off); :class:`NumericalGuard` watches the
cascade's signals for the first NaN or infinity and names the system that produced it.  Both
end the run with ``EventStatus.ReachedTermination``, so the Simulator returns normally with
the loggers holding the run up to the stop.  Margins, witness isolation and the measured
cost: ``docs/faults_and_campaigns.md``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from pydrake.systems.analysis import SimulatorStatus
from pydrake.systems.framework import (
    EventStatus,
    LeafSystem,
    PublishEvent,
    WitnessFunctionDirection,
)
from pydrake.systems.primitives import Multiplexer

from biped_zmp.model.params import FootParams
from biped_zmp.util.validation import check_int, check_number, fail

__all__ = [
    "RUN_STATUSES",
    "TIPPING_CAUSES",
    "RunOutcome",
    "TippingParams",
    "TippingMonitor",
    "GuardedSignal",
    "NumericalGuard",
    "MonitorHandles",
    "add_monitors",
    "cascade_guard_signals",
    "configure_witness_isolation",
    "outcome_from_status",
    "initialize_and_advance",
    "advance_with_monitors",
]

#: ``RunOutcome.status`` values.
RUN_STATUSES = ("completed", "tipped", "numerical_failure")

#: ``RunOutcome.cause`` values for a tipped run.
TIPPING_CAUSES = ("toe_edge", "heel_edge", "lift_off")

_TIPPED_PREFIX = "tipped: "
_NUMERICAL_PREFIX = "numerical failure: "


# ------------------------------------------------------------------------------------------
# The outcome of a run.
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RunOutcome:
    """How a run ended.

    Attributes
    ----------
    status : str
        ``"completed"`` (reached the requested end time), ``"tipped"`` (a
        :class:`TippingMonitor` witness fired) or ``"numerical_failure"`` (a
        :class:`NumericalGuard` saw a NaN/inf, or the integrator gave up).
    time_s : float
        Simulated time at which the run ended [s].
    reason : str
        One line, human readable (empty for a completed run).
    cause : str
        ``""`` (completed), one of :data:`TIPPING_CAUSES`, ``"non_finite"`` or
        ``"integrator"``.
    system : str
        Name of the system that stopped the run or produced the bad value (``""`` if none).
    signal : str
        For a numerical failure, the signal (``"<system>.<port>[<element>]"``).
    """

    status: str = "completed"
    time_s: float = 0.0
    reason: str = ""
    cause: str = ""
    system: str = ""
    signal: str = ""

    def __post_init__(self):
        if self.status not in RUN_STATUSES:
            fail("RunOutcome.status", f"one of {RUN_STATUSES}", self.status)
        check_number("RunOutcome.time_s", self.time_s, 0.0, allowed="a finite time >= 0 s")

    @property
    def tipped(self) -> bool:
        return self.status == "tipped"

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> RunOutcome:
        return cls(
            **{
                k: d[k]
                for k in ("status", "time_s", "reason", "cause", "system", "signal")
                if k in d
            }
        )


# ------------------------------------------------------------------------------------------
# Tipping.
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TippingParams:
    """Where the support ends.

    Parameters
    ----------
    zmp_limit : float
        |true ZMP| at which the foot starts to rotate about an edge [normalised ZMP, +-1 = foot
        edge], in (0, 1].  Default 1.0 (the edges themselves); a smaller value stops a run
        with a safety margin.
    min_normal_load_N : float
        Total normal load on the two cells below which the foot counts as lifted off [N],
        finite and >= 0.  Default 5.0 (the estimator's own ``min_normal_load_N``).
    """

    zmp_limit: float = 1.0
    min_normal_load_N: float = 5.0

    def __post_init__(self):
        check_number(
            "TippingParams.zmp_limit",
            self.zmp_limit,
            0.0,
            1.0,
            lo_open=True,
            allowed="(0, 1] (normalised ZMP, 1 = foot edge)",
        )
        check_number(
            "TippingParams.min_normal_load_N",
            self.min_normal_load_N,
            0.0,
            allowed="a finite number of newtons >= 0",
        )


class TippingMonitor(LeafSystem):
    """Stops the simulation when the foot starts to tip or lifts off.

    .. pydrake_system::

        name: TippingMonitor
        input_ports:
        - load_cell_forces

    * ``load_cell_forces`` (2): the plant's true rear and front normal loads [N] (before any
      sensor fault: tipping is about the mechanics, not the readings).

    The true ZMP is the centre of pressure of the two cell loads::

        zmp = ((F_rear s_rear + F_front s_front) / (F_rear + F_front) - s_centre) / (L / 2)

    which is exactly the plant's ``true_zmp`` output (the plant splits the normal load N and
    the moment M_O between the cells so that F_rear s_rear + F_front s_front = M_O); reading
    only the cells costs one plant force evaluation per context instead of two.  ``foot`` must
    be the *true* prototype's (the cell positions are geometry, not a controller estimate).

    The stop is reported through ``EventStatus.ReachedTermination(self, message)`` with a
    message ``"tipped: <cause>: ... at t = <time> s"``; :attr:`last_trigger` holds the same
    information as a dict (per system, overwritten by each run).
    """

    def __init__(self, params: TippingParams | None = None, foot=None):
        super().__init__()
        params = TippingParams() if params is None else params
        if not isinstance(params, TippingParams):
            fail("TippingMonitor.params", "a TippingParams", type(params).__name__)
        foot = FootParams() if foot is None else foot
        if not isinstance(foot, FootParams):
            fail("TippingMonitor.foot", "a FootParams", type(foot).__name__)
        self.params = params
        self.foot = foot
        self._s_rear, self._s_front = foot.rear_cell_position_m, foot.front_cell_position_m
        self._centre, self._half = foot.centre_position_m, 0.5 * foot.length_m
        self._cells_port = self.DeclareVectorInputPort("load_cell_forces", 2)
        self.last_trigger: dict | None = None
        self._load_scale = 1.0 / max(params.min_normal_load_N, 1.0)  # N -> comparable units
        # One witness for the three boundaries (their minimum: continuous, positive exactly
        # while the foot is supported); the event names the boundary that was crossed.
        self._witness = self.MakeWitnessFunction(
            "support: min(zmp_limit - zmp, zmp + zmp_limit, "
            "(load - min_normal_load_N) / max(min_normal_load_N, 1 N))",
            WitnessFunctionDirection.kPositiveThenNonPositive,
            self._support_margin,
            PublishEvent(lambda ctx, ev: self._terminate(ctx, self._cause(ctx))),
        )
        # A run that starts outside the support has no crossing: check once at the start.
        self.DeclareInitializationPublishEvent(self._initial_check)

    # Witness functions (Drake calls DoGetWitnessFunctions on every step).
    def DoGetWitnessFunctions(self, context):
        return [self._witness]

    def get_load_cell_forces_input_port(self):
        return self._cells_port

    def zmp_and_load(self, context) -> tuple[float, float]:
        """(true normalised ZMP, total normal load [N]) at ``context``; the ZMP is NaN when
        the load is zero (the centre of pressure is undefined)."""
        rear, front = self._cells_port.Eval(context).tolist()
        load = rear + front
        if load == 0.0 or not math.isfinite(load):
            return math.nan, load
        s = (rear * self._s_rear + front * self._s_front) / load
        return (s - self._centre) / self._half, load

    def margins(self, context) -> tuple[float, float, float]:
        """(toe, heel, load) margins, each positive while supported (load in units of
        ``max(min_normal_load_N, 1 N)``).  Without load the ZMP margins are +inf (only the
        load margin speaks)."""
        zmp, load = self.zmp_and_load(context)
        lim = self.params.zmp_limit
        m_load = (load - self.params.min_normal_load_N) * self._load_scale
        if load <= 0.0 or not math.isfinite(zmp):
            return math.inf, math.inf, m_load
        return lim - zmp, zmp + lim, m_load

    def _support_margin(self, context):
        """The witness: the smallest of the three margins (1 when the load is not finite)."""
        m = min(self.margins(context))
        # A non-finite load is the numerical guard's business, not a fall.
        return m if math.isfinite(m) else 1.0

    def _cause(self, context) -> str:
        """The boundary with the smallest margin."""
        m = self.margins(context)
        return ("toe_edge", "heel_edge", "lift_off")[min(range(3), key=lambda i: m[i])]

    def _terminate(self, context, cause: str):
        """Record the crossing and end the run (``EventStatus.ReachedTermination``)."""
        t = context.get_time()
        zmp, load = self.zmp_and_load(context)
        what = {
            "toe_edge": f"the true ZMP reached the toe edge (zmp = {zmp:.4f} >= "
            f"{self.params.zmp_limit:g})",
            "heel_edge": f"the true ZMP reached the heel edge (zmp = {zmp:.4f} <= "
            f"-{self.params.zmp_limit:g})",
            "lift_off": f"the normal load fell to {load:.2f} N (<= "
            f"{self.params.min_normal_load_N:g} N): the foot lifts off",
        }[cause]
        message = f"{_TIPPED_PREFIX}{cause}: {what} at t = {t:.6f} s"
        self.last_trigger = {
            "cause": cause,
            "time_s": t,
            "zmp": zmp,
            "normal_load_N": load,
            "message": message,
        }
        return EventStatus.ReachedTermination(self, message)

    def _initial_check(self, context):
        """At initialisation: end a run that starts outside the support."""
        if self._support_margin(context) <= 0.0:
            return self._terminate(context, self._cause(context))
        return EventStatus.DidNothing()


# ------------------------------------------------------------------------------------------
# Numerical guard.
# ------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class GuardedSignal:
    """One signal watched by :class:`NumericalGuard`.

    ``label`` is ``"<system>.<port>"``; ``depends_on`` lists the labels of the guarded
    signals it is computed from *at the same instant* (state outputs have none).
    """

    label: str
    size: int
    depends_on: tuple = ()

    def __post_init__(self):
        if not (isinstance(self.label, str) and self.label and "." in self.label):
            fail("GuardedSignal.label", "a non-empty '<system>.<port>' string", self.label)
        check_int("GuardedSignal.size", self.size, 1, allowed="an integer >= 1")
        if not all(isinstance(d, str) for d in self.depends_on):
            fail("GuardedSignal.depends_on", "a tuple of signal labels", self.depends_on)

    @property
    def system(self) -> str:
        return self.label.split(".", 1)[0]


class NumericalGuard(LeafSystem):
    """Stops the simulation at the first NaN or infinity in any watched signal.

    .. pydrake_system::

        name: NumericalGuard
        input_ports:
        - signals

    * ``signals`` (sum of the sizes): the watched signals stacked in the order given (wire them
      through a C++ ``Multiplexer``, as :func:`add_monitors` does: one Python ``Eval`` per
      step whatever their number).

    Checked at initialisation and after every integration step (per-step publish).  The stop
    message is ``"numerical failure: non-finite value (nan) in <system>.<port>[<i>], produced
    by <system>, at t = <time> s"``; :attr:`last_trigger` holds it as a dict.
    """

    def __init__(self, signals):
        super().__init__()
        signals = list(signals)
        if not signals:
            fail("NumericalGuard.signals", "at least one GuardedSignal", signals)
        labels = set()
        for s in signals:
            if not isinstance(s, GuardedSignal):
                fail("NumericalGuard.signals", "GuardedSignal items", type(s).__name__)
            if s.label in labels:
                fail("NumericalGuard.signals", "unique labels", s.label)
            labels.add(s.label)
        for s in signals:
            for d in s.depends_on:
                if d not in labels:
                    fail(
                        f"NumericalGuard.signals[{s.label}].depends_on",
                        f"labels of guarded signals {sorted(labels)}",
                        d,
                    )
        self.signals = signals
        self.sizes = [int(s.size) for s in signals]
        self._offsets = np.concatenate([[0], np.cumsum(self.sizes)]).astype(int)
        self._port = self.DeclareVectorInputPort("signals", int(self._offsets[-1]))
        self.last_trigger: dict | None = None
        self.DeclarePerStepPublishEvent(self._check)

    def get_signals_input_port(self):
        return self._port

    def _check(self, context):
        """Per step: end the run at the first non-finite element, naming its producer."""
        v = self._port.Eval(context)
        # A finite sum has finite terms (an overflowing one falls to the element test); the
        # builtin sum of Python floats costs a fraction of numpy's on this short vector.
        if math.isfinite(sum(v.tolist())) or np.all(np.isfinite(v)):
            return EventStatus.DidNothing()
        bad = [
            s
            for s, lo, hi in zip(self.signals, self._offsets[:-1], self._offsets[1:])
            if not np.all(np.isfinite(v[lo:hi]))
        ]
        bad_labels = {s.label for s in bad}
        # The producer: a bad signal whose same-instant inputs are all finite.
        source = next((s for s in bad if not bad_labels.intersection(s.depends_on)), bad[0])
        lo = int(self._offsets[self.signals.index(source)])
        part = v[lo : lo + source.size]
        i = int(np.flatnonzero(~np.isfinite(part))[0])
        t = context.get_time()
        message = (
            f"{_NUMERICAL_PREFIX}non-finite value ({part[i]}) in {source.label}[{i}], "
            f"produced by {source.system}, at t = {t:.6f} s"
        )
        self.last_trigger = {
            "cause": "non_finite",
            "time_s": t,
            "system": source.system,
            "signal": f"{source.label}[{i}]",
            "message": message,
            "all_bad": sorted(bad_labels),
        }
        return EventStatus.ReachedTermination(self, message)


# ------------------------------------------------------------------------------------------
# Wiring.
# ------------------------------------------------------------------------------------------
@dataclass
class MonitorHandles:
    """What :func:`add_monitors` added."""

    tipping: TippingMonitor | None = None
    guard: NumericalGuard | None = None
    monitors: list = field(default_factory=list)


def cascade_guard_signals(plant, estimator=None, inner_loop=None, outer_loop=None, extra=()):
    """(GuardedSignal, output port) pairs for the cascade's systems.

    Watched: the plant's ``state`` and ``load_cell_forces`` (``true_zmp`` comes from the
    same force evaluation); the estimator's ``zmp``; the inner loop's ``motor_voltage_V`` and
    ``sliding_variables``; the outer loop's ``trunk_motor_reference``.  ``extra`` adds
    ``(label, port, depends_on)`` triples (e.g. a fault injector's output).
    """
    pairs = []

    def add(system, port_name, depends_on=()):
        port = system.GetOutputPort(port_name)
        label = f"{system.get_name()}.{port_name}"
        pairs.append((GuardedSignal(label, port.size(), tuple(depends_on)), port))
        return label

    u_label = None
    if inner_loop is not None:
        u_label = add(inner_loop, "motor_voltage_V")
        add(inner_loop, "sliding_variables")
    x_label = add(plant, "state")
    deps = (x_label,) + ((u_label,) if u_label else ())
    # (true_zmp is computed from the same force evaluation as the cells: not re-evaluated.)
    add(plant, "load_cell_forces", deps)
    if estimator is not None:
        add(estimator, "zmp")  # (its other outputs come from the same filter state)
    if outer_loop is not None:
        add(outer_loop, "trunk_motor_reference")
    known = {s.label for s, _ in pairs}
    for label, port, depends_on in extra:
        depends_on = tuple(d for d in depends_on if d in known)
        pairs.append((GuardedSignal(label, port.size(), depends_on), port))
        known.add(label)
    return pairs


def add_monitors(
    builder,
    plant,
    estimator=None,
    inner_loop=None,
    outer_loop=None,
    *,
    tipping: TippingParams | None | bool = True,
    guard: bool = True,
    extra_guarded=(),
) -> MonitorHandles:
    """Add a :class:`TippingMonitor` and a :class:`NumericalGuard` to a cascade being built.

    Parameters
    ----------
    builder : DiagramBuilder
    plant : BipedPlant (its ``load_cell_forces`` and foot geometry feed the tipping monitor)
    estimator, inner_loop, outer_loop : systems in the builder, optional (guarded if given)
    tipping : TippingParams, True (defaults), or False/None (no tipping monitor)
    guard : bool
        Add the numerical guard.
    extra_guarded : iterable of ``(label, output_port, depends_on)``
        More signals for the guard.

    Returns
    -------
    MonitorHandles
    """
    handles = MonitorHandles()
    if tipping is True:
        tipping = TippingParams()
    if tipping:
        if not isinstance(tipping, TippingParams):
            fail("tipping", "a TippingParams, True or False", tipping)
        mon = builder.AddSystem(TippingMonitor(tipping, plant.params.foot))
        mon.set_name("tipping_monitor")
        builder.Connect(
            plant.GetOutputPort("load_cell_forces"), mon.get_load_cell_forces_input_port()
        )
        handles.tipping = mon
        handles.monitors.append(mon)
    if guard:
        pairs = cascade_guard_signals(plant, estimator, inner_loop, outer_loop, extra_guarded)
        g = builder.AddSystem(NumericalGuard([s for s, _ in pairs]))
        g.set_name("numerical_guard")
        mux = builder.AddSystem(Multiplexer(g.sizes))
        mux.set_name("numerical_guard_mux")
        for i, (_, port) in enumerate(pairs):
            builder.Connect(port, mux.get_input_port(i))
        builder.Connect(mux.get_output_port(0), g.get_signals_input_port())
        handles.guard = g
        handles.monitors.append(g)
    return handles


def configure_witness_isolation(simulator, accuracy: float | None = 1e-4) -> None:
    """Make the Simulator isolate witness crossings on a fixed-step integrator.

    In fixed-step mode Drake isolates a witness crossing only when the context has an
    accuracy (``Simulator::GetCurrentWitnessTimeIsolation``); the isolation interval is then
    ``max(minimum step, 0.01 * accuracy * step)``.  Without it the stop happens at the end of
    the step in which the witness changed sign (0.9 ms resolution on the default path).
    ``accuracy=None`` leaves the context alone.  The fixed step itself is unaffected.
    """
    if accuracy is None:
        return
    check_number("accuracy", accuracy, 0.0, 1.0, lo_open=True, hi_open=True)
    simulator.get_mutable_context().SetAccuracy(float(accuracy))


def outcome_from_status(status, end_time_s: float | None = None) -> RunOutcome:
    """A :class:`RunOutcome` from the ``SimulatorStatus`` that ``AdvanceTo`` returned."""
    t = float(status.return_time())
    if status.reason() != SimulatorStatus.ReturnReason.kReachedTerminationCondition:
        return RunOutcome("completed", t)
    message = status.message()
    system = status.system()
    name = system.get_name() if system is not None else ""
    trigger = getattr(system, "last_trigger", None) or {}
    if message.startswith(_TIPPED_PREFIX):
        return RunOutcome("tipped", t, message, trigger.get("cause", ""), name)
    if message.startswith(_NUMERICAL_PREFIX):
        return RunOutcome(
            "numerical_failure",
            t,
            message,
            "non_finite",
            trigger.get("system", name),
            trigger.get("signal", ""),
        )
    # Some other system's termination: report it as completed early, with its message.
    return RunOutcome("completed", t, message, "", name)


def initialize_and_advance(simulator, end_time_s: float) -> RunOutcome:
    """``simulator.Initialize()`` then ``AdvanceTo(end_time_s)``, as a :class:`RunOutcome`.

    A monitor that stops the run at initialisation (a state that starts outside the support,
    a NaN in the initial outputs) ends it there: ``AdvanceTo`` is not called.
    """
    outcome = outcome_from_status(simulator.Initialize())
    if outcome.completed and not outcome.reason:
        outcome = advance_with_monitors(simulator, end_time_s)
    return outcome


def advance_with_monitors(simulator, end_time_s: float) -> RunOutcome:
    """``simulator.AdvanceTo(end_time_s)`` returning a :class:`RunOutcome`.

    An integrator that gives up on non-finite derivatives (the error-controlled path raises
    ``RuntimeError`` about a step size below the minimum) becomes a ``numerical_failure``
    with cause ``"integrator"``.  Other exceptions propagate.
    """
    try:
        status = simulator.AdvanceTo(end_time_s)
    except RuntimeError as error:
        text = str(error).splitlines()[0] if str(error) else type(error).__name__
        lowered = text.lower()
        if any(k in lowered for k in ("step size", "nan", "finite", "integrat")):
            t = float(simulator.get_context().get_time())
            return RunOutcome(
                "numerical_failure", t, f"{_NUMERICAL_PREFIX}{text}", "integrator", "integrator"
            )
        raise
    return outcome_from_status(status, end_time_s)
