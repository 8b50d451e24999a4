"""Injectable faults and the estimator's plausibility checks (issue 7, item 2).

Faults a scenario can inject
----------------------------
Load-cell faults (:class:`LoadCellFault`, injected by :class:`LoadCellFaultInjector`, a system
between the plant's ``load_cell_forces`` and the estimator's input):

==============  =================================================================================
kind            the reading of the faulty cell while the fault is active
==============  =================================================================================
``dropout``     0 N (broken wire, amplifier off)
``stuck``       the value it had when the fault started, held (frozen ADC, seized cell)
``saturate``    clipped to ``[-saturation_N, saturation_N]`` (amplifier at its rail)
``noise_burst`` the true force plus seeded Gaussian noise of ``noise_std_N`` (EMI burst); the
                noise is drawn once per 0.9 ms sample and interpolated linearly in between,
                so the integrator sees a continuous signal
``non_finite``  NaN (a broken digital link); used to test the numerical guard
==============  =================================================================================

Every fault acts on the DSP's sample grid: it starts at the first sample instant at or after
``start_time_s`` and ends at the first one at or after ``end_time_s`` (``None``: never), so its
edges fall on integration-step boundaries of the fixed-step path.  The estimator's own
amplifier noise (``CascadeConfig.force_noise_std_N``) is added after the fault, inside the
estimator: a stuck or dropped-out cell still carries amplifier noise.

Configuration-level faults (no extra system; they also run on the batched path):

* :func:`with_motor_voltage_limit`: a motor amplifier that saturates below its 12 V (a sagging
  supply), from t = 0.  The sliding-mode controller still believes 12 V; the true prototype
  clips the command at the lower limit.
* :func:`with_joint_on_end_stop`: a joint that starts on its mechanical end stop (ankle), or a
  trunk whose set-point travel limits were mis-calibrated onto the end stop so that the
  controller holds the motor pressed into it (trunk).

Plausibility checks (:class:`SensorPlausibilityMonitor`)
---------------------------------------------------------
Sampled with the inner loop (0.9 ms), on the cell readings the estimator receives.  Per cell:

* **range**: reading outside ``[cell_min_N, cell_max_N]`` or not finite;
* **jump**: change over one sample above ``max_jump_N`` (the 556 Hz inner-loop chatter moves a
  cell by about 0.5 N per sample, a 1 kg load placed on the foot by 9 N; a 50 N default);
* **stuck**: over a block of ``stuck_window_s`` the cell's peak-to-peak change is below
  ``stuck_ratio`` times the other cell's while the other moves by at least ``min_motion_N``
  (at perfect rest nothing moves and nothing is flagged; a block in which a range or jump
  check fired is not judged);

and for the pair:

* **total**: ``|rear + front - expected_total_N| > total_tolerance_fraction * expected_total_N``
  (default expected: the *nominal* robot weight, 29.65 kg x g; the estimator does not know the
  true prototype; 25 % leaves room for the paper's 2 kg loads and platform accelerations).

A raised check latches the corresponding flag until the readings have been plausible for
``recovery_s``.  Output ``flags`` (:data:`PlausibilityFlags`): rear implausible, front
implausible, total inconsistent, and their OR ``sensor_fault``.

What the controller then does (``fault_response``)
--------------------------------------------------
``"none"`` (the paper's controller; the default)
    The outer loop keeps regulating on the faulty ZMP.  A dropped-out rear cell reads as a ZMP
    at the toe edge (+1): the regulator drives the trunk set point to its travel limit, where
    the anti-windup clamp holds it; the inner loop keeps ``|U| <= 12 V``.  The robot does not
    fall: the trunk's static authority over the ZMP is about 0.04, and the fast trunk motion
    adds a dynamic transient (the true ZMP reached 0.13 in the test below), but the true ZMP
    stays off the reference for as long as the fault lasts.
``"hold"``
    :class:`ZmpFallbackGate` feeds the outer loop the ZMP *reference* instead of the measured
    ZMP while ``sensor_fault`` is set: the error is zero, the regulator's states decay and the
    trunk set point coasts from where it was when the fault was flagged (it moves by the
    integral of the decaying regulator output).  When the flag clears the measured ZMP is used
    again.  How well this holds depends on the detection delay.

Measured (1 kg at the front at 0.3 s, fault at 0.5 s, 1.5 s run; set-point travel after the
flag, motor rad; ``tests/test_faults.py``):

=============  =============  ======================  ====================  ===============
fault          flagged after  set point, ``none``     set point, ``hold``   max |true ZMP|
                                                                            (none / hold)
=============  =============  ======================  ====================  ===============
dropout        1 sample       212 (toward the limit)  29                    0.13 / 0.04
noise burst    < 15 ms        174                     31                    0.04 / 0.04
stuck          0.2 s          164                     69                    0.04 / 0.04
saturate       0.2 s          195                     151                   0.05 / 0.05
=============  =============  ======================  ====================  ===============

In every case the run completes, nothing is NaN, ``|U| <= 12 V`` and the set point stays
within its travel limits; the robot does not fall (the trunk moves the true ZMP by a few
hundredths at most).  A stuck or saturated cell is caught only after one or two 0.1 s
blocks, by when the regulator has started to chase the faulty ZMP: holding then drifts
less than chasing, but not little.

``tests/test_faults.py`` runs each fault with both responses and checks: no NaN anywhere, the
motor command within the amplifier limit, the trunk set point within its travel limits, the
flag raised within its detection delay with no false alarm before, and that ``"hold"``
drifts less than ``"none"`` (and under 40 motor rad when the fault is caught at once).

Note: no ``from __future__ import annotations`` here: :class:`LoadCellFault` and
:class:`FaultSpec` are loadable with ``pydrake.common.yaml.yaml_load_typed``, which reads the
dataclass field types.
"""

import dataclasses
import math
from dataclasses import dataclass, field
from typing import List, Optional

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.framework import BasicVector, LeafSystem

__all__ = [
    "CELLS",
    "LOAD_CELL_FAULT_KINDS",
    "FAULT_RESPONSES",
    "LoadCellFault",
    "MotorVoltageFault",
    "EndStopFault",
    "FaultSpec",
    "LoadCellFaultInjector",
    "PlausibilityParams",
    "PlausibilityFlags",
    "PlausibilityChecks",
    "SensorPlausibilityMonitor",
    "ZmpFallbackGate",
    "SensorChain",
    "wire_sensor_chain",
    "with_motor_voltage_limit",
    "with_joint_on_end_stop",
    "apply_fault_spec",
    "nominal_weight_N",
]

CELLS = ("rear", "front")
LOAD_CELL_FAULT_KINDS = ("dropout", "stuck", "saturate", "noise_burst", "non_finite")
FAULT_RESPONSES = ("none", "hold")
JOINTS = ("ankle", "trunk")
SIDES = ("low", "high")

#: Longest noise burst [s] (its samples are drawn when the injector is built).
MAX_BURST_S = 600.0

PlausibilityFlags = namedview("PlausibilityFlags", [
    "rear_implausible", "front_implausible", "total_inconsistent", "sensor_fault"])

PlausibilityChecks = namedview("PlausibilityChecks", [
    "rear_range", "front_range", "rear_jump", "front_jump", "rear_stuck", "front_stuck",
    "total"])


def _fail(name: str, allowed: str, value) -> None:
    raise ValueError(f"{name} = {value!r} is outside the allowed range: {allowed}")


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)


def _check(name, value, ok: bool, allowed: str) -> None:
    if not ok:
        _fail(name, allowed, value)


def _finite_in(name, value, lo=-math.inf, hi=math.inf, *, lo_open=False, hi_open=False,
               allowed=None):
    ok = _is_number(value) and math.isfinite(value)
    if ok:
        ok = (value > lo if lo_open else value >= lo) and (value < hi if hi_open else value <= hi)
    if not ok:
        if allowed is None:
            allowed = (f"a finite number in {'(' if lo_open else '['}{lo}, {hi}"
                       f"{')' if hi_open else ']'}")
        _fail(name, allowed, value)


def _on_grid(t: float, period: float) -> float:
    """First sample instant k * period at or after t."""
    return math.ceil(t / period - 1e-9) * period


# ------------------------------------------------------------------------------------------
# Fault descriptions.
# ------------------------------------------------------------------------------------------
@dataclass
class LoadCellFault:
    """One fault of one load cell (see the module docstring for the kinds).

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
    end_time_s: Optional[float] = None
    saturation_N: float = 100.0
    noise_std_N: float = 20.0
    seed: int = 0

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "LoadCellFault") -> None:
        """Raise ValueError naming the first field (``path.field``) outside its range."""
        _check(f"{path}.cell", self.cell, self.cell in CELLS, f"one of {CELLS}")
        _check(f"{path}.kind", self.kind, self.kind in LOAD_CELL_FAULT_KINDS,
               f"one of {LOAD_CELL_FAULT_KINDS}")
        _finite_in(f"{path}.start_time_s", self.start_time_s, 0.0, 1e4)
        if self.end_time_s is not None:
            _finite_in(f"{path}.end_time_s", self.end_time_s, self.start_time_s, 1e4,
                       lo_open=True, allowed=f"> start_time_s = {self.start_time_s} s, "
                       "or None (never ends)")
        elif self.kind == "noise_burst":
            _fail(f"{path}.end_time_s", "a finite time > start_time_s for a noise_burst",
                  self.end_time_s)
        if self.kind == "noise_burst" and self.end_time_s - self.start_time_s > MAX_BURST_S:
            _fail(f"{path}.end_time_s", f"at most {MAX_BURST_S} s after start_time_s",
                  self.end_time_s)
        _finite_in(f"{path}.saturation_N", self.saturation_N, 0.0, 1e5, lo_open=True)
        _finite_in(f"{path}.noise_std_N", self.noise_std_N, 0.0, 1e4, lo_open=True)
        _check(f"{path}.seed", self.seed,
               isinstance(self.seed, (int, np.integer)) and not isinstance(self.seed, bool)
               and 0 <= self.seed < 2 ** 31, "an integer in [0, 2^31)")

    @property
    def cell_index(self) -> int:
        return CELLS.index(self.cell)


@dataclass
class MotorVoltageFault:
    """A motor amplifier that saturates at ``voltage_limit_V`` instead of its 12 V."""

    motor: str = "trunk"  # "ankle" or "trunk"
    voltage_limit_V: float = 6.0

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "MotorVoltageFault") -> None:
        _check(f"{path}.motor", self.motor, self.motor in JOINTS, f"one of {JOINTS}")
        _finite_in(f"{path}.voltage_limit_V", self.voltage_limit_V, 0.0, 1e3, lo_open=True)


@dataclass
class EndStopFault:
    """A joint on its mechanical end stop (see :func:`with_joint_on_end_stop`)."""

    joint: str = "ankle"  # "ankle" or "trunk"
    side: str = "high"  # "low" or "high"
    # How far into the stop it starts [motor rad], in [0, 0.05]: the stop spring (0.65 N m/rad
    # at the motor) reaches the 12 V motor's stall torque (0.06 N m) 0.09 rad in.
    penetration_motor_rad: float = 0.0

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "EndStopFault") -> None:
        _check(f"{path}.joint", self.joint, self.joint in JOINTS, f"one of {JOINTS}")
        _check(f"{path}.side", self.side, self.side in SIDES, f"one of {SIDES}")
        _finite_in(f"{path}.penetration_motor_rad", self.penetration_motor_rad, 0.0, 0.05,
                   allowed="[0, 0.05] motor rad (deeper, the holding torque exceeds the "
                   "motor's stall torque)")


@dataclass
class FaultSpec:
    """All faults of one scenario (a ``faults:`` mapping in a scenario file).

    ``response`` is what the controller does when the plausibility monitor flags the
    readings: one of :data:`FAULT_RESPONSES` (module docstring).
    """

    load_cells: List[LoadCellFault] = field(default_factory=list)
    motor_voltage: List[MotorVoltageFault] = field(default_factory=list)
    end_stop: Optional[EndStopFault] = None
    response: str = "none"

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "FaultSpec") -> None:
        if not isinstance(self.load_cells, list):
            _fail(f"{path}.load_cells", "a list of LoadCellFault", self.load_cells)
        for i, f in enumerate(self.load_cells):
            if not isinstance(f, LoadCellFault):
                _fail(f"{path}.load_cells[{i}]", "a LoadCellFault", type(f).__name__)
            f.validate(f"{path}.load_cells[{i}]")
        seen = set()
        for i, f in enumerate(self.motor_voltage):
            if not isinstance(f, MotorVoltageFault):
                _fail(f"{path}.motor_voltage[{i}]", "a MotorVoltageFault", type(f).__name__)
            f.validate(f"{path}.motor_voltage[{i}]")
            if f.motor in seen:
                _fail(f"{path}.motor_voltage[{i}].motor", "each motor at most once", f.motor)
            seen.add(f.motor)
        if self.end_stop is not None:
            if not isinstance(self.end_stop, EndStopFault):
                _fail(f"{path}.end_stop", "an EndStopFault or None", type(self.end_stop).__name__)
            self.end_stop.validate(f"{path}.end_stop")
        _check(f"{path}.response", self.response, self.response in FAULT_RESPONSES,
               f"one of {FAULT_RESPONSES}")


# ------------------------------------------------------------------------------------------
# The injector.
# ------------------------------------------------------------------------------------------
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

    Faults on the same cell apply in list order.  A ``stuck`` fault latches its value with a
    one-shot discrete update at its start instant; nothing else has state.  ``noise_burst``
    samples are drawn here (``numpy.random.default_rng(seed)``), so a run is reproducible.
    """

    def __init__(self, faults, sample_period_s: float = 0.9e-3):
        super().__init__()
        faults = list(faults)
        for i, f in enumerate(faults):
            if not isinstance(f, LoadCellFault):
                _fail(f"LoadCellFaultInjector.faults[{i}]", "a LoadCellFault", type(f).__name__)
            f.validate(f"LoadCellFaultInjector.faults[{i}]")
        _finite_in("LoadCellFaultInjector.sample_period_s", sample_period_s, 0.0, 1.0,
                   lo_open=True)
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
                        period_sec=1e9, offset_sec=t0,
                        update=self._make_latch(slot, f.cell_index))
        self._n_stuck = n_stuck
        self.DeclareVectorOutputPort("faulty_load_cell_forces", 2, self._calc,
                                     prerequisites_of_calc=prereqs)
        self.DeclareVectorOutputPort("fault_active", 2, self._calc_active,
                                     prerequisites_of_calc={self.time_ticket()})

    def _make_latch(self, slot: int, cell: int):
        def latch(context, discrete_state):
            x = discrete_state.get_mutable_vector(0)
            x.SetAtIndex(2 * slot, float(self._in.Eval(context)[cell]))
            x.SetAtIndex(2 * slot + 1, 1.0)
        return latch

    def _calc_active(self, context, output):
        t = context.get_time()
        active = np.zeros(2)
        for f, (t0, t1) in zip(self.faults, self._windows):
            if t0 <= t < t1:
                active[f.cell_index] = 1.0
        output.SetFromVector(active)

    def _calc(self, context, output):
        t = context.get_time()
        y = np.array(self._in.Eval(context), dtype=float)
        xd = context.get_discrete_state_vector().CopyToVector() if self._n_stuck else None
        for f, (t0, t1), noise, slot in zip(self.faults, self._windows, self._noise,
                                            self._stuck_slot):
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


# ------------------------------------------------------------------------------------------
# The plausibility monitor.
# ------------------------------------------------------------------------------------------
def nominal_weight_N() -> float:
    """Weight [N] of the *nominal* prototype on the load cells (what the estimator knows)."""
    from biped_zmp.model.params import PrototypeParams

    p = PrototypeParams()
    return p.total_mass_kg * p.gravity_m_per_s2


@dataclass(frozen=True)
class PlausibilityParams:
    """Thresholds of :class:`SensorPlausibilityMonitor` (module docstring).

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

    expected_total_N: Optional[float] = None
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
            _finite_in(n + "expected_total_N", self.expected_total_N, 0.0, 1e5, lo_open=True)
        _finite_in(n + "total_tolerance_fraction", self.total_tolerance_fraction, 0.0, 1.0,
                   lo_open=True)
        _finite_in(n + "cell_min_N", self.cell_min_N, -1e5, 1e5)
        _finite_in(n + "cell_max_N", self.cell_max_N, self.cell_min_N, 1e5, lo_open=True,
                   allowed=f"> cell_min_N = {self.cell_min_N}")
        _finite_in(n + "max_jump_N", self.max_jump_N, 0.0, 1e5, lo_open=True)
        _finite_in(n + "sample_period_s", self.sample_period_s, 0.0, 1.0, lo_open=True)
        _finite_in(n + "stuck_window_s", self.stuck_window_s, 10 * self.sample_period_s, 100.0,
                   allowed=f"[10 samples = {10 * self.sample_period_s:g} s, 100] s")
        _finite_in(n + "stuck_ratio", self.stuck_ratio, 0.0, 1.0, hi_open=True)
        _finite_in(n + "min_motion_N", self.min_motion_N, 0.0, 1e5, lo_open=True)
        _finite_in(n + "recovery_s", self.recovery_s, 0.0, 100.0)

    @property
    def expected_total(self) -> float:
        return nominal_weight_N() if self.expected_total_N is None else float(
            self.expected_total_N)


# Discrete state layout of SensorPlausibilityMonitor.
_PREV = slice(0, 2)        # previous finite readings
_HAVE_PREV = 2
_BLOCK = slice(3, 7)       # min_r, max_r, min_f, max_f
_COUNT = 7
_STUCK = slice(8, 10)      # stuck result of the last complete block
_FLAGS = slice(10, 13)     # latched rear, front, total
_TIMERS = slice(13, 16)    # time since each raw check was last raised
_CHECKS = slice(16, 23)    # raw checks of the last sample (PlausibilityChecks)
_DISTURBED = 23            # a range/jump check fired in the current block
_NX = 24


class SensorPlausibilityMonitor(LeafSystem):
    """Flags implausible load-cell readings (module docstring for the checks).

    .. pydrake_system::

        name: SensorPlausibilityMonitor
        input_ports:
        - cell_readings
        output_ports:
        - flags
        - checks

    * ``cell_readings`` (2): the rear, front readings the estimator receives [N].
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
            _fail("SensorPlausibilityMonitor.params", "a PlausibilityParams",
                  type(params).__name__)
        self.params = params
        self._expected = params.expected_total
        self._block_n = int(round(params.stuck_window_s / params.sample_period_s))
        self._in = self.DeclareVectorInputPort("load_cell_forces", 2)
        x0 = np.zeros(_NX)
        x0[_TIMERS] = 1e9
        self._xd = self.DeclareDiscreteState(BasicVector(x0))
        self.DeclarePeriodicDiscreteUpdateEvent(period_sec=params.sample_period_s,
                                                offset_sec=0.0, update=self._update)
        xd = {self.xd_ticket()}
        self.DeclareVectorOutputPort("flags", 4, self._calc_flags, prerequisites_of_calc=xd)
        self.DeclareVectorOutputPort("checks", 7, self._calc_checks, prerequisites_of_calc=xd)

    def get_cell_readings_input_port(self):
        return self._in

    def _update(self, context, discrete_state):
        # Scalar float code: about 8 times cheaper than numpy on vectors this small.
        p = self.params
        x = context.get_discrete_state_vector().CopyToVector().tolist()
        f = self._in.Eval(context)
        r = (float(f[0]), float(f[1]))
        fin = (math.isfinite(r[0]), math.isfinite(r[1]))
        prev = (x[0], x[1])
        r_use = tuple(r[i] if fin[i] else prev[i] for i in range(2))
        rng = [float(not fin[i] or r[i] < p.cell_min_N or r[i] > p.cell_max_N)
               for i in range(2)]
        have_prev = x[_HAVE_PREV] > 0.5
        jump = [float(have_prev and fin[i] and abs(r[i] - prev[i]) > p.max_jump_N)
                for i in range(2)]
        if x[_COUNT] < 0.5:
            blk = [r_use[0], r_use[0], r_use[1], r_use[1]]
        else:
            blk = [min(x[3], r_use[0]), max(x[4], r_use[0]),
                   min(x[5], r_use[1]), max(x[6], r_use[1])]
        count = x[_COUNT] + 1.0
        stuck = [x[8], x[9]]
        disturbed = max(x[_DISTURBED], rng[0], rng[1], jump[0], jump[1]) \
            if x[_COUNT] >= 0.5 else max(rng[0], rng[1], jump[0], jump[1])
        if count >= self._block_n:
            # A block holding a jump or an out-of-range reading says nothing about "stuck"
            # (the other cell's jump would make a good cell look frozen): keep the last result.
            if disturbed < 0.5:
                ptp = (blk[1] - blk[0], blk[3] - blk[2])
                for i, j in ((0, 1), (1, 0)):
                    stuck[i] = float(ptp[j] >= p.min_motion_N
                                     and ptp[i] <= p.stuck_ratio * ptp[j])
            count = 0.0
        total = r[0] + r[1]
        tot = float(not math.isfinite(total) or abs(total - self._expected)
                    > p.total_tolerance_fraction * self._expected)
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
            [r_use[0], r_use[1], 1.0, *blk, count, *stuck, *flags, *timers,
             rng[0], rng[1], jump[0], jump[1], stuck[0], stuck[1], tot,
             0.0 if count == 0.0 else disturbed])

    def _calc_flags(self, context, output):
        x = context.get_discrete_state_vector().CopyToVector()
        f = x[_FLAGS]
        output.SetFromVector(np.array([f[0], f[1], f[2], float(np.any(f > 0.5))]))

    def _calc_checks(self, context, output):
        output.SetFromVector(context.get_discrete_state_vector().CopyToVector()[_CHECKS])


class ZmpFallbackGate(LeafSystem):
    """Passes the measured ZMP, or the fallback (the ZMP reference) while a fault is flagged.

    .. pydrake_system::

        name: ZmpFallbackGate
        input_ports:
        - zmp_measured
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
            "zmp", 1, self._calc,
            prerequisites_of_calc={self._meas.ticket(), self._fallback.ticket(),
                                   self._fault.ticket()})

    def _calc(self, context, output):
        if self._fault.Eval(context)[0] > 0.5:
            output.SetFromVector(self._fallback.Eval(context))
        else:
            output.SetFromVector(self._meas.Eval(context))


# ------------------------------------------------------------------------------------------
# Wiring the sensor chain of the cascade.
# ------------------------------------------------------------------------------------------
@dataclass
class SensorChain:
    """What :func:`wire_sensor_chain` added, and the ports to use downstream."""

    readings_port: object  # the cell readings the estimator receives (faults applied)
    zmp_port: object  # the ZMP the outer loop should read
    injector: Optional[LoadCellFaultInjector] = None
    plausibility: Optional[SensorPlausibilityMonitor] = None
    gate: Optional[ZmpFallbackGate] = None

    def logged(self) -> list:
        """``(log name, port)`` pairs worth logging: ``sensor_flags`` and, with faults,
        ``faulty_load_cell_forces`` and ``fault_active``."""
        out = []
        if self.plausibility is not None:
            out.append(("sensor_flags", self.plausibility.GetOutputPort("flags")))
        if self.injector is not None:
            out.append(("faulty_load_cell_forces",
                        self.injector.GetOutputPort("faulty_load_cell_forces")))
            out.append(("fault_active", self.injector.GetOutputPort("fault_active")))
        return out

    def guarded(self) -> list:
        """``(label, port, depends_on)`` for :func:`biped_zmp.simulation.monitors.add_monitors`."""
        out = []
        if self.injector is not None:
            out.append((f"{self.injector.get_name()}.faulty_load_cell_forces",
                        self.injector.GetOutputPort("faulty_load_cell_forces"),
                        ("biped_plant.load_cell_forces",)))
        return out


def wire_sensor_chain(builder, plant, estimator, zmp_reference_port, *, faults=(),
                      fault_response: str = "none", plausibility: bool | PlausibilityParams = True,
                      sample_period_s: float = 0.9e-3) -> SensorChain:
    """Connect plant -> [fault injector] -> estimator, the plausibility monitor, and
    [the fallback gate]; return the ZMP port the outer loop should read.

    Connects ``estimator``'s ``load_cell_forces`` input (do not connect it elsewhere).  The
    caller connects ``chain.zmp_port`` to the outer loop's ``zmp_measured``.
    """
    if fault_response not in FAULT_RESPONSES:
        _fail("fault_response", f"one of {FAULT_RESPONSES}", fault_response)
    faults = list(faults)
    readings = plant.GetOutputPort("load_cell_forces")
    chain = SensorChain(readings_port=readings, zmp_port=estimator.GetOutputPort("zmp"))
    if faults:
        inj = builder.AddSystem(LoadCellFaultInjector(faults, sample_period_s))
        inj.set_name("load_cell_fault_injector")
        builder.Connect(readings, inj.get_input_port(0))
        readings = inj.GetOutputPort("faulty_load_cell_forces")
        chain.injector = inj
        chain.readings_port = readings
    builder.Connect(readings, estimator.get_load_cell_forces_input_port())
    if plausibility or fault_response != "none":
        params = plausibility if isinstance(plausibility, PlausibilityParams) else \
            PlausibilityParams(sample_period_s=sample_period_s)
        mon = builder.AddSystem(SensorPlausibilityMonitor(params))
        mon.set_name("sensor_plausibility_monitor")
        builder.Connect(readings, mon.get_cell_readings_input_port())
        chain.plausibility = mon
    if fault_response == "hold":
        gate = builder.AddSystem(ZmpFallbackGate())
        gate.set_name("zmp_fallback_gate")
        builder.Connect(estimator.GetOutputPort("zmp"), gate.GetInputPort("zmp"))
        builder.Connect(zmp_reference_port, gate.GetInputPort("zmp_fallback"))
        flag = builder.AddSystem(_FlagSelector())
        builder.Connect(chain.plausibility.GetOutputPort("flags"), flag.get_input_port(0))
        builder.Connect(flag.get_output_port(0), gate.GetInputPort("sensor_fault"))
        chain.gate = gate
        chain.zmp_port = gate.GetOutputPort("zmp")
    return chain


def _FlagSelector():
    """``sensor_fault`` = flags[3] (a C++ MatrixGain, no Python per step)."""
    from pydrake.systems.primitives import MatrixGain

    return MatrixGain(np.array([[0.0, 0.0, 0.0, 1.0]]))


# ------------------------------------------------------------------------------------------
# Configuration-level faults.
# ------------------------------------------------------------------------------------------
def with_motor_voltage_limit(config, motor: str, voltage_limit_V: float):
    """A copy of ``config`` whose true prototype's ``motor`` amplifier saturates at
    ``voltage_limit_V`` [V] (the controller is unchanged and still assumes 12 V)."""
    MotorVoltageFault(motor, voltage_limit_V)  # validates
    p = config.prototype
    name = f"{motor}_motor"
    motor_params = dataclasses.replace(getattr(p, name), voltage_limit_V=float(voltage_limit_V))
    return dataclasses.replace(config, prototype=p.replace(**{name: motor_params}))


def with_joint_on_end_stop(config, joint: str, side: str = "high",
                           penetration_motor_rad: float = 0.0):
    """A copy of ``config`` with ``joint`` on its end stop.

    * ``"ankle"``: the ankle motor starts on the stop (``penetration_motor_rad`` into it) and
      its reference is held there: the leg leans by the SMART's travel end for the whole run.
    * ``"trunk"``: the trunk starts on the stop, and the outer loop's set-point travel limits
      are (mis-)calibrated onto the stops themselves, so the controller may hold the motor
      pressed into the stop.  Gives the outer loop explicit parameters
      (:func:`biped_zmp.experiments.scenarios.outer_loop_params` with the limits widened) unless
      ``config.outer_loop`` is set, whose limits are then widened the same way.
    """
    EndStopFault(joint, side, penetration_motor_rad)  # validates
    from biped_zmp.model.plant import _Constants

    K = _Constants(config.prototype)
    i = JOINTS.index(joint)
    sign = 1.0 if side == "high" else -1.0
    stop = (K.stop_hi if side == "high" else K.stop_lo)[i]
    gamma = float(stop + sign * penetration_motor_rad)
    if joint == "ankle":
        return dataclasses.replace(config, initial_ankle_motor_rad=gamma)
    outer = config.outer_loop
    if outer is None:
        from biped_zmp.experiments.scenarios import outer_loop_params
        from biped_zmp.control.zmp_controller import ZmpControllerParams

        outer = outer_loop_params(config.prototype, ZmpControllerParams().k_ff)
    lo = min(outer.trunk_min_motor_rad, K.stop_lo[1] - 1.0 - penetration_motor_rad)
    hi = max(outer.trunk_max_motor_rad, K.stop_hi[1] + 1.0 + penetration_motor_rad)
    outer = dataclasses.replace(outer, trunk_min_motor_rad=lo, trunk_max_motor_rad=hi,
                                initial_trunk_motor_rad=gamma)
    return dataclasses.replace(config, initial_trunk_motor_rad=gamma, outer_loop=outer)


def apply_fault_spec(config, spec: FaultSpec):
    """A copy of ``config`` with the configuration-level faults of ``spec`` applied and its
    load-cell faults and response set (``CascadeConfig.faults`` / ``fault_response``, when
    the cascade has those fields)."""
    if not isinstance(spec, FaultSpec):
        _fail("spec", "a FaultSpec", type(spec).__name__)
    spec.validate()
    for f in spec.motor_voltage:
        config = with_motor_voltage_limit(config, f.motor, f.voltage_limit_V)
    if spec.end_stop is not None:
        e = spec.end_stop
        config = with_joint_on_end_stop(config, e.joint, e.side, e.penetration_motor_rad)
    names = {f.name for f in dataclasses.fields(config)}
    changes = {}
    if "faults" in names:
        changes["faults"] = list(spec.load_cells)
    elif spec.load_cells:
        raise ValueError("FaultSpec.load_cells needs CascadeConfig.faults (cascade integration "
                         "of biped_zmp.simulation.faults); allowed range here: []")
    if "fault_response" in names:
        changes["fault_response"] = spec.response
    return dataclasses.replace(config, **changes) if changes else config
