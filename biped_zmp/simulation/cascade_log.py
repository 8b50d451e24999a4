"""The logged signals of one cascade run (:class:`CascadeLog`) and the names of their rows
(:data:`SIGNAL_FIELDS`); :mod:`biped_zmp.simulation.cascade` builds and runs the diagram."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_zmp.controllers.zmp_controller import TRUNK_REFERENCE_LAYOUT
from biped_zmp.model.plant import PlantState, PlatformMotion

__all__ = ["SIGNAL_FIELDS", "CascadeLog", "LoggedSignal", "SignalLog"]


#: Names of the rows of each logged signal (:meth:`CascadeLog.signal`).
SIGNAL_FIELDS = {
    "state": tuple(PlantState.get_fields()),
    "true_zmp": ("zmp",),
    "zmp": ("zmp",),
    "contact_valid": ("contact_valid",),
    "load_cell_forces": ("rear_N", "front_N"),
    "motor_voltage_V": ("ankle_V", "trunk_V"),
    "sliding_variables": ("phi_ankle", "phi_trunk"),
    "trunk_motor_reference": TRUNK_REFERENCE_LAYOUT,
    "active_regulator": ("active_regulator",),
    "platform_motion": tuple(PlatformMotion.get_fields()),
    "foot_loads": ("mass1_kg", "position1_m", "mass2_kg", "position2_m"),
    "ankle_reference": ("gamma_a_rad", "gamma_a_dot_rad_per_s", "gamma_a_ddot_rad_per_s2"),
}


@dataclass(frozen=True)
class SignalLog:
    """One signal's samples in a context: the rows ``rows`` of the shared logger's log."""

    log: object  # pydrake VectorLog
    rows: slice

    def sample_times(self) -> np.ndarray:
        return self.log.sample_times()

    def data(self) -> np.ndarray:
        """The signal's (rows, samples) array."""
        return self.log.data()[self.rows]

    def num_samples(self) -> int:
        return self.log.num_samples()


@dataclass(frozen=True)
class LoggedSignal:
    """One logged signal of a cascade: its rows in the one ``VectorLogSink`` that logs every
    signal, stacked by a ``Multiplexer``.  One logger in place of one per signal saves a
    publish event, an input evaluation and a log append per signal at every log time
    (docs/speed.md, "Eighth round"); ``FindLog(context)`` reads like the sink's own."""

    sink: object  # pydrake VectorLogSink
    rows: slice

    def FindLog(self, context) -> SignalLog:
        return SignalLog(self.sink.FindLog(context), self.rows)


@dataclass
class CascadeLog:
    """Logged signals of one run, as numpy arrays on their own time grids.

    ``log[name]`` is the signal's (rows, samples) array; :meth:`signal` gives its rows by
    name (:data:`SIGNAL_FIELDS`), e.g. ``log.signal("state")["q2"]``.
    """

    t: np.ndarray
    signals: dict
    outcome: object = None  # biped_zmp.simulation.monitors.RunOutcome

    @classmethod
    def from_context(cls, cascade, context):
        """The logs of ``cascade``'s loggers (a :class:`~biped_zmp.simulation.cascade.CascadeDiagram`)
        in a context of its diagram."""
        signals = {}
        t = None
        sinks = {}  # the shared logger's samples, read once
        for name, logger in cascade.loggers.items():
            if isinstance(logger, LoggedSignal):
                key = id(logger.sink)
                if key not in sinks:
                    log = logger.sink.FindLog(context)
                    sinks[key] = (log.sample_times(), log.data())
                times, data = sinks[key]
                rows = data[logger.rows]
            else:
                log = logger.FindLog(context)
                times, rows = log.sample_times(), log.data()
            if t is None:
                t = times.copy()
            signals[name] = rows.copy()
        return cls(t=t, signals=signals)

    def __getitem__(self, name):
        if name not in self.signals:
            raise KeyError(
                f"{name!r} is not a logged signal; the signals are: "
                f"{', '.join(sorted(self.signals))}"
            )
        return self.signals[name]

    def names(self) -> list:
        """The logged signals' names, sorted."""
        return sorted(self.signals)

    def signal(self, name: str) -> dict:
        """``{row name: 1-D array}`` of one signal (rows without a known name are
        ``"<signal>[i]"``)."""
        data = np.asarray(self[name])
        fields = SIGNAL_FIELDS.get(name, ())
        if len(fields) != data.shape[0]:
            fields = tuple(f"{name}[{i}]" for i in range(data.shape[0]))
        return {field_name: data[i] for i, field_name in enumerate(fields)}
