"""Load-cell faults and the plausibility checks on the readings the estimator receives.

:class:`LoadCellFaultInjector` sits between the plant's ``load_cell_forces`` and the
estimator's input and applies :class:`LoadCellFault` items (dropout, stuck, saturate,
noise burst, non-finite); :class:`SensorPlausibilityMonitor` flags implausible readings
(range, jump, stuck, total); :class:`ZmpFallbackGate` feeds the outer loop the ZMP reference
instead of the measured ZMP while a fault is flagged.  None of this is in the paper: the
kinds, the checks, their thresholds and what they measure are in
``docs/faults_and_campaigns.md``.

No ``from __future__ import annotations`` here: :class:`LoadCellFault` is loadable with
``pydrake.common.yaml.yaml_load_typed``, which reads the dataclass field types.
"""

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector, LeafSystem

from biped_zmp.model.params import PrototypeParams
from biped_zmp.util.validation import check_choice, check_int, check_number, fail

__all__ = [
    "CELLS",
    "LOAD_CELL_FAULT_KINDS",
    "FAULT_RESPONSES",
    "MAX_BURST_S",
    "LoadCellFault",
    "LoadCellFaultInjector",
    "PlausibilityParams",
    "PlausibilityFlags",
    "PlausibilityChecks",
    "SensorPlausibilityMonitor",
    "ZmpFallbackGate",
    "nominal_weight_N",
]

CELLS = ("rear", "front")
LOAD_CELL_FAULT_KINDS = ("dropout", "stuck", "saturate", "noise_burst", "non_finite")
#: What the controller does on a flagged fault: keep regulating ("none", the paper's
#: controller) or regulate on the reference ("hold", :class:`ZmpFallbackGate`).
FAULT_RESPONSES = ("none", "hold")

#: Longest noise burst [s] (its samples are drawn when the injector is built).
MAX_BURST_S = 600.0

PlausibilityFlags = namedview(
    "PlausibilityFlags",
    ["rear_implausible", "front_implausible", "total_inconsistent", "sensor_fault"],
)

PlausibilityChecks = namedview(
    "PlausibilityChecks",
    ["rear_range", "front_range", "rear_jump", "front_jump", "rear_stuck", "front_stuck", "total"],
)


def _on_grid(t: float, period: float) -> float:
    """First sample instant k * period at or after t."""
    return math.ceil(t / period - 1e-9) * period


@dataclass
class LoadCellFault:
    """One fault of one load cell (kinds: ``docs/faults_and_campaigns.md``).

    Parameters
    ----------
    cell : str
        ``"rear"`` (heel) or ``"front"`` (toe).
    kind : str
        One of :data:`LOAD_CELL_FAULT_KINDS`.
    start_time_s : float
        When the fault starts [s], >= 0 (moved to the next 0.9 ms sample instant).
    end_time_s : float or None
        When it ends [s], > start; None: never (required finite for ``noise_burst``).
    saturation_N : float
        ``saturate``: rail of the reading [N], > 0.
    noise_std_N : float
        ``noise_burst``: standard deviation [N], > 0.
    seed : int
        ``noise_burst``: seed of the noise, in [0, 2^31).
    """

    cell: str = "rear"
    kind: str = "dropout"
    start_time_s: float = 1.0
    end_time_s: float | None = None
    saturation_N: float = 100.0
    noise_std_N: float = 20.0
    seed: int = 0

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "LoadCellFault") -> None:
        """Raise ValueError naming the first field (``path.field``) outside its range."""
        check_choice(f"{path}.cell", self.cell, CELLS)
        check_choice(f"{path}.kind", self.kind, LOAD_CELL_FAULT_KINDS)
        check_number(f"{path}.start_time_s", self.start_time_s, 0.0, 1e4)
        if self.end_time_s is not None:
            check_number(
                f"{path}.end_time_s",
                self.end_time_s,
                self.start_time_s,
                1e4,
                lo_open=True,
                allowed=f"> start_time_s = {self.start_time_s} s, or None (never ends)",
            )
        elif self.kind == "noise_burst":
            fail(
                f"{path}.end_time_s",
                "a finite time > start_time_s for a noise_burst",
                self.end_time_s,
            )
        if self.kind == "noise_burst" and self.end_time_s - self.start_time_s > MAX_BURST_S:
            fail(
                f"{path}.end_time_s", f"at most {MAX_BURST_S} s after start_time_s", self.end_time_s
            )
        check_number(f"{path}.saturation_N", self.saturation_N, 0.0, 1e5, lo_open=True)
        check_number(f"{path}.noise_std_N", self.noise_std_N, 0.0, 1e4, lo_open=True)
        check_int(f"{path}.seed", self.seed, 0, 2**31 - 1, allowed="an integer in [0, 2^31)")

    @property
    def cell_index(self) -> int:
        return CELLS.index(self.cell)


class LoadCellFaultInjector(LeafSystem):
    """Applies :class:`LoadCellFault` items to the two load-cell readings.

    .. pydrake_system::

        name: LoadCellFaultInjector
        input_ports:
        - load_cell_forces
        output_ports:
        - faulty_load_cell_forces
        - fault_active

    * ``load_cell_forces`` (2): true rear, front normal loads [N] (the plant's output).
    * ``faulty_load_cell_forces`` (2): the readings with the faults applied [N].
    * ``fault_active`` (2): 1 where a fault is active on the rear / front cell (ground truth
      for tests and logs), else 0.

    Every fault acts on the sample grid of ``sample_period_s``: it starts at the first sample
    instant at or after ``start_time_s`` and ends at the first one at or after
    ``end_time_s``.  Faults on the same cell apply in list order.  A ``stuck`` fault latches
    its value with a one-shot discrete update at its start instant; nothing else has state.
    ``noise_burst`` samples are drawn here (``numpy.random.default_rng(seed)``), one per
    sample and interpolated linearly in between, so a run is reproducible and the
    integrator sees a continuous signal.
    """

    def __init__(self, faults, sample_period_s: float = 0.9e-3):
        super().__init__()
        faults = list(faults)
        for i, f in enumerate(faults):
            if not isinstance(f, LoadCellFault):
                fail(f"LoadCellFaultInjector.faults[{i}]", "a LoadCellFault", type(f).__name__)
            f.validate(f"LoadCellFaultInjector.faults[{i}]")
        check_number(
            "LoadCellFaultInjector.sample_period_s", sample_period_s, 0.0, 1.0, lo_open=True
        )
        self.faults = faults
        self.sample_period_s = T = float(sample_period_s)
        self._windows = []
        self._noise = []
        n_stuck = 0
        self._stuck_slot = []
        for f in faults:
            t0 = _on_grid(f.start_time_s, T)
            t1 = math.inf if f.end_time_s is None else _on_grid(f.end_time_s, T)
            self._windows.append((t0, t1))
            if f.kind == "noise_burst":
                n = int(round((t1 - t0) / T)) + 2
                self._noise.append(f.noise_std_N * np.random.default_rng(f.seed).standard_normal(n))
            else:
                self._noise.append(None)
            if f.kind == "stuck":
                self._stuck_slot.append(n_stuck)
                n_stuck += 1
            else:
                self._stuck_slot.append(None)
        self._in = self.DeclareVectorInputPort("load_cell_forces", 2)
        prereqs = {self._in.ticket(), self.time_ticket()}
        if n_stuck:
            # [value, latched] per stuck fault.
            self._xd = self.DeclareDiscreteState(2 * n_stuck)
            prereqs.add(self.xd_ticket())
            for f, slot, (t0, _) in zip(faults, self._stuck_slot, self._windows):
                if slot is not None:
                    self.DeclarePeriodicDiscreteUpdateEvent(
                        period_sec=1e9, offset_sec=t0, update=self._make_latch(slot, f.cell_index)
                    )
        self._n_stuck = n_stuck
        self.DeclareVectorOutputPort(
            "faulty_load_cell_forces", 2, self._calc_faulty_forces, prerequisites_of_calc=prereqs
        )
        self.DeclareVectorOutputPort(
            "fault_active", 2, self._calc_fault_active, prerequisites_of_calc={self.time_ticket()}
        )

    def _make_latch(self, slot: int, cell: int):
        def latch(context, discrete_state):
            """At the fault's start: hold the cell's reading."""
            x = discrete_state.get_mutable_vector(0)
            x.SetAtIndex(2 * slot, float(self._in.Eval(context)[cell]))
            x.SetAtIndex(2 * slot + 1, 1.0)

        return latch

    def _calc_fault_active(self, context, output):
        """1 per cell with an active fault at this instant, else 0."""
        t = context.get_time()
        active = np.zeros(2)
        for f, (t0, t1) in zip(self.faults, self._windows):
            if t0 <= t < t1:
                active[f.cell_index] = 1.0
        output.SetFromVector(active)

    def _calc_faulty_forces(self, context, output):
        """The readings with every active fault applied, in list order."""
        t = context.get_time()
        y = np.array(self._in.Eval(context), dtype=float)
        xd = context.get_discrete_state_vector().CopyToVector() if self._n_stuck else None
        for f, (t0, t1), noise, slot in zip(
            self.faults, self._windows, self._noise, self._stuck_slot
        ):
            if not (t0 <= t < t1):
                continue
            i = f.cell_index
            if f.kind == "dropout":
                y[i] = 0.0
            elif f.kind == "stuck":
                if xd[2 * slot + 1] > 0.5:  # latched (from the start instant's update on)
                    y[i] = xd[2 * slot]
            elif f.kind == "saturate":
                y[i] = min(max(y[i], -f.saturation_N), f.saturation_N)
            elif f.kind == "noise_burst":
                s = (t - t0) / self.sample_period_s
                k = int(s)
                w = s - k
                y[i] += (1.0 - w) * noise[k] + w * noise[min(k + 1, noise.size - 1)]
            elif f.kind == "non_finite":
                y[i] = math.nan
        output.SetFromVector(y)


def nominal_weight_N() -> float:
    """Weight [N] of the *nominal* prototype on the load cells (what the estimator knows)."""
    p = PrototypeParams()
    return p.total_mass_kg * p.gravity_m_per_s2


@dataclass(frozen=True)
class PlausibilityParams:
    """Thresholds of :class:`SensorPlausibilityMonitor` (``docs/faults_and_campaigns.md``).

    Parameters
    ----------
    expected_total_N : float or None
        Expected total normal load [N], > 0; None: :func:`nominal_weight_N` (290.9 N).
    total_tolerance_fraction : float
        Allowed relative deviation of the total, in (0, 1].  Default 0.25.
    cell_min_N, cell_max_N : float
        Plausible range of one reading [N], min < max.  Default -5 (a cell only pushes; the
        margin covers offsets) and 400 (amplifier full scale).
    max_jump_N : float
        Largest plausible change of one reading over one sample [N], > 0.  Default 50.
    stuck_window_s : float
        Block length of the stuck check [s], >= 10 samples.  Default 0.1.
    stuck_ratio : float
        A cell is stuck when its block peak-to-peak is <= this times the other's, in [0, 1).
        Default 0.02.
    min_motion_N : float
        The other cell must move at least this much over the block [N], > 0.  Default 0.2.
    recovery_s : float
        A flag clears after the readings have been plausible this long [s], >= 0.
        Default 0.5.
    sample_period_s : float
        Check period [s], > 0.  Default 0.9e-3 (the inner loop's).
    """

    expected_total_N: float | None = None
    total_tolerance_fraction: float = 0.25
    cell_min_N: float = -5.0
    cell_max_N: float = 400.0
    max_jump_N: float = 50.0
    stuck_window_s: float = 0.1
    stuck_ratio: float = 0.02
    min_motion_N: float = 0.2
    recovery_s: float = 0.5
    sample_period_s: float = 0.9e-3

    def __post_init__(self):
        n = "PlausibilityParams."
        if self.expected_total_N is not None:
            check_number(n + "expected_total_N", self.expected_total_N, 0.0, 1e5, lo_open=True)
        check_number(
            n + "total_tolerance_fraction", self.total_tolerance_fraction, 0.0, 1.0, lo_open=True
        )
        check_number(n + "cell_min_N", self.cell_min_N, -1e5, 1e5)
        check_number(
            n + "cell_max_N",
            self.cell_max_N,
            self.cell_min_N,
            1e5,
            lo_open=True,
            allowed=f"> cell_min_N = {self.cell_min_N}",
        )
        check_number(n + "max_jump_N", self.max_jump_N, 0.0, 1e5, lo_open=True)
        check_number(n + "sample_period_s", self.sample_period_s, 0.0, 1.0, lo_open=True)
        check_number(
            n + "stuck_window_s",
            self.stuck_window_s,
            10 * self.sample_period_s,
            100.0,
            allowed=f"[10 samples = {10 * self.sample_period_s:g} s, 100] s",
        )
        check_number(n + "stuck_ratio", self.stuck_ratio, 0.0, 1.0, hi_open=True)
        check_number(n + "min_motion_N", self.min_motion_N, 0.0, 1e5, lo_open=True)
        check_number(n + "recovery_s", self.recovery_s, 0.0, 100.0)

    @property
    def expected_total(self) -> float:
        return nominal_weight_N() if self.expected_total_N is None else float(self.expected_total_N)


# Discrete state layout of SensorPlausibilityMonitor.
_PREV = slice(0, 2)  # previous finite readings
_HAVE_PREV = 2
_BLOCK = slice(3, 7)  # min_r, max_r, min_f, max_f
_COUNT = 7
_STUCK = slice(8, 10)  # stuck result of the last complete block
_FLAGS = slice(10, 13)  # latched rear, front, total
_TIMERS = slice(13, 16)  # time since each raw check was last raised
_CHECKS = slice(16, 23)  # raw checks of the last sample (PlausibilityChecks)
_DISTURBED = 23  # a range/jump check fired in the current block
_NX = 24


class SensorPlausibilityMonitor(LeafSystem):
    """Flags implausible load-cell readings (checks: ``docs/faults_and_campaigns.md``).

    .. pydrake_system::

        name: SensorPlausibilityMonitor
        input_ports:
        - load_cell_forces
        output_ports:
        - flags
        - checks

    * ``load_cell_forces`` (2): the rear, front readings the estimator receives [N].
    * ``flags`` (4), :data:`PlausibilityFlags`: latched rear implausible, front implausible,
      total inconsistent, and ``sensor_fault`` (their OR); 1 = raised.
    * ``checks`` (7), :data:`PlausibilityChecks`: the raw (unlatched) checks of the last sample.

    Discrete, period ``params.sample_period_s``; outputs come from the state only (no direct
    feedthrough), so a flag raised at sample k is seen by others from sample k on (after k's
    update).  Non-finite readings raise the range check and are kept out of the state, so the
    monitor itself never turns NaN.
    """

    def __init__(self, params: PlausibilityParams | None = None):
        super().__init__()
        params = PlausibilityParams() if params is None else params
        if not isinstance(params, PlausibilityParams):
            fail("SensorPlausibilityMonitor.params", "a PlausibilityParams", type(params).__name__)
        self.params = params
        self._expected = params.expected_total
        self._block_n = int(round(params.stuck_window_s / params.sample_period_s))
        self._in = self.DeclareVectorInputPort("load_cell_forces", 2)
        x0 = np.zeros(_NX)
        x0[_TIMERS] = 1e9
        self._xd = self.DeclareDiscreteState(BasicVector(x0))
        self.DeclarePeriodicDiscreteUpdateEvent(
            period_sec=params.sample_period_s, offset_sec=0.0, update=self._do_update
        )
        xd = {self.xd_ticket()}
        self.DeclareVectorOutputPort("flags", 4, self._calc_flags, prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("checks", 7, self._calc_checks, prerequisites_of_calc=xd)

    def get_cell_readings_input_port(self):
        return self._in

    def _do_update(self, context, discrete_state):
        """One sample of the checks, the stuck blocks and the latched flags."""
        # Scalar float code: about 8 times cheaper than numpy on vectors this small.
        p = self.params
        x = context.get_discrete_state_vector().CopyToVector().tolist()
        f = self._in.Eval(context)
        r = (float(f[0]), float(f[1]))
        fin = (math.isfinite(r[0]), math.isfinite(r[1]))
        prev = (x[0], x[1])
        r_use = tuple(r[i] if fin[i] else prev[i] for i in range(2))
        rng = [float(not fin[i] or r[i] < p.cell_min_N or r[i] > p.cell_max_N) for i in range(2)]
        have_prev = x[_HAVE_PREV] > 0.5
        jump = [
            float(have_prev and fin[i] and abs(r[i] - prev[i]) > p.max_jump_N) for i in range(2)
        ]
        if x[_COUNT] < 0.5:
            blk = [r_use[0], r_use[0], r_use[1], r_use[1]]
        else:
            blk = [
                min(x[3], r_use[0]),
                max(x[4], r_use[0]),
                min(x[5], r_use[1]),
                max(x[6], r_use[1]),
            ]
        count = x[_COUNT] + 1.0
        stuck = [x[8], x[9]]
        disturbed = (
            max(x[_DISTURBED], rng[0], rng[1], jump[0], jump[1])
            if x[_COUNT] >= 0.5
            else max(rng[0], rng[1], jump[0], jump[1])
        )
        if count >= self._block_n:
            # A block holding a jump or an out-of-range reading says nothing about "stuck"
            # (the other cell's jump would make a good cell look frozen): keep the last result.
            if disturbed < 0.5:
                ptp = (blk[1] - blk[0], blk[3] - blk[2])
                for i, j in ((0, 1), (1, 0)):
                    stuck[i] = float(ptp[j] >= p.min_motion_N and ptp[i] <= p.stuck_ratio * ptp[j])
            count = 0.0
        total = r[0] + r[1]
        tot = float(
            not math.isfinite(total)
            or abs(total - self._expected) > p.total_tolerance_fraction * self._expected
        )
        raw = (max(rng[0], jump[0], stuck[0]), max(rng[1], jump[1], stuck[1]), tot)
        T = p.sample_period_s
        timers, flags = [], []
        for k in range(3):
            if raw[k] > 0.5:
                timers.append(0.0)
                flags.append(1.0)
            else:
                tk = min(x[13 + k] + T, 1e9)
                timers.append(tk)
                flags.append(0.0 if tk >= p.recovery_s - 1e-12 else x[10 + k])
        discrete_state.get_mutable_vector(0).SetFromVector(
            [
                r_use[0],
                r_use[1],
                1.0,
                *blk,
                count,
                *stuck,
                *flags,
                *timers,
                rng[0],
                rng[1],
                jump[0],
                jump[1],
                stuck[0],
                stuck[1],
                tot,
                0.0 if count == 0.0 else disturbed,
            ]
        )

    def _calc_flags(self, context, output):
        """The latched flags and their OR (:data:`PlausibilityFlags`)."""
        latched = context.get_discrete_state_vector().CopyToVector()[_FLAGS]
        flags = PlausibilityFlags(np.append(latched, 0.0))
        flags.sensor_fault = float(np.any(latched > 0.5))
        output.SetFromVector(flags[:])

    def _calc_checks(self, context, output):
        """The raw checks of the last sample (:data:`PlausibilityChecks`)."""
        checks = PlausibilityChecks(context.get_discrete_state_vector().CopyToVector()[_CHECKS])
        output.SetFromVector(checks[:])


class ZmpFallbackGate(LeafSystem):
    """Passes the measured ZMP, or the fallback (the ZMP reference) while a fault is flagged.

    .. pydrake_system::

        name: ZmpFallbackGate
        input_ports:
        - zmp
        - zmp_fallback
        - sensor_fault
        output_ports:
        - zmp

    ``sensor_fault`` > 0.5 selects ``zmp_fallback``.  Used by ``fault_response="hold"``.
    """

    def __init__(self):
        super().__init__()
        self._meas = self.DeclareVectorInputPort("zmp", 1)
        self._fallback = self.DeclareVectorInputPort("zmp_fallback", 1)
        self._fault = self.DeclareVectorInputPort("sensor_fault", 1)
        self.DeclareVectorOutputPort(
            "zmp",
            1,
            self._calc_zmp,
            prerequisites_of_calc={
                self._meas.ticket(),
                self._fallback.ticket(),
                self._fault.ticket(),
            },
        )

    def _calc_zmp(self, context, output):
        """The fallback while ``sensor_fault`` is raised, else the measured ZMP."""
        if self._fault.Eval(context)[0] > 0.5:
            output.SetFromVector(self._fallback.Eval(context))
        else:
            output.SetFromVector(self._meas.Eval(context))
