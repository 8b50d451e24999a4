"""Simulated identification of the trunk-to-ZMP response (paper section 7.1, Figs. 13-14).

The paper excites the upper degree of freedom with sinusoids of several amplitudes A_i and
varying frequency, measures the ZMP, and plots the families |G_Ai(jw)|, angle G_Ai(jw); it
then fits the rigid-body model ``c3 s^2 - c0`` by weighted least squares on
0.1 <= w <= 30 rad/s and adds four poles far from the origin (eq. 9).  This module runs the
same experiment on the *nonlinear* simulated prototype and the same fit.

The experiment (:func:`run_prototype_sine_point`)
------------------------------------------------
A small diagram: :class:`~biped_zmp.model.plant.BipedPlant` + :class:`~biped_zmp.model.sensors.
ForceSensorZmpEstimator` + :class:`~biped_zmp.control.inner_loop.SlidingModeController` (0.9 ms,
saturated at 12 V) + a C++ sinusoidal motor reference
(:func:`~biped_zmp.control.inner_loop.add_sinusoidal_motor_reference`): trunk set point
``270 + A sin(w t)`` motor rad, ankle held at its centre 50 (outer loop off, as in the
paper).  The run starts at the static equilibrium; after ``settle_time_s`` an integer number
of periods is analysed (:func:`extract_harmonic`): least squares on
``1, sin(k w t), cos(k w t)`` (k = 1..n_harmonics) gives the complex amplitude of the
fundamental of the reference, of the measured trunk motor angle and of the estimated ZMP.
Per point the module reports

* ``G_ref = Z/R``: ZMP per trunk *set point* (the response the outer loop sees, the family
  :attr:`IdentificationResult.families`),
* ``G_motor = Z/Gamma``: ZMP per *measured* trunk motor angle (the plant alone),
* ``servo = Gamma/R``: how well the inner loop follows,
* the fundamental fraction (a coherence-like index: the share of the ZMP's AC power at the
  excitation frequency, 1 for a linear noise-free response) and the rms residual of the
  harmonic fit relative to the ZMP's AC rms (what is neither the fundamental nor one of its
  harmonics).

Integration (measured on this diagram, ``analysis/identify.py`` repeats it): the default
error-controlled RK3 (accuracy 1e-4) runs at about 0.3x real time because the 556 Hz chatter
of the saturated sliding-mode loop forces several steps per 0.9 ms sample; fixed-step RK2
with h = 0.9 ms (one step per sample, steps aligned with the samples) runs at about 3.5x real
time and changes the identified G by at most 1.5e-3 relative (0.012 dB, 0.05 deg; checked
at (A, w) = (50, 5), (10, 20), (100, 0.8), (100, 10), (20, 25) against the error-controlled
run, which took 5-8 times longer; RK3 with h = 0.45 ms: 2e-4 to 1.3e-3).  It is the default
here.  Log samples are a whole number of steps apart so that logging does not shorten steps.

Points run in parallel processes (``concurrent.futures.ProcessPoolExecutor``, each builds
its own diagram) and are cached one JSON file per (amplitude, frequency) in ``cache_dir``:
an interrupted sweep loses nothing, and points already present (with the same settings)
are skipped.

Amplitudes
----------
The paper does not print its amplitudes.  The default family is 20, 50 and 100 motor rad of
trunk set point (crank angles 0.085, 0.21, 0.42 rad; the trunk SMART's dq/dgamma at the
extremes is cos(A/236) = 0.996, 0.98, 0.91 of its centre value).  The choice follows the
actuator: the trunk motor's no-load speed at 12 V is 12/0.039 = 308 motor rad/s, so a set
point ``A sin(w t)`` can be followed while ``A w`` stays well below that: 100 motor rad up
to about 3 rad/s, 50 up to about 5, 20 up to about 12 (measured: servo gain >= 0.99 there).
Above those frequencies the amplifier saturates and the inner loop falls behind (servo gain
0.77 at 100 motor rad and 5 rad/s, 0.76 at 50 and 10 rad/s, 0.87 at 20 and 20 rad/s): the
amplitude-dependent "actuator nonlinearity" the paper saw above about 2 Hz.  Below those
frequencies the families differ only through the SMART curvature (a few tenths of a dB).
Larger amplitudes than 100 would push the ZMP towards the foot edge at the structural mode
and reach further into the SMART's curved region; smaller ones than 20 make the ZMP signal
(1e-4 of the half foot per motor rad) comparable to the chatter-induced ripple at low
frequency (fundamental fraction 0.92 at 10 motor rad and 2 rad/s against 0.97 at 20).

Measured on the default sweep (``analysis/identify.py``, 3 x 20 points, 240 s wall on 2
busy cores; the points' own wall times add up to 470 s)
------------------------------------------------------------------------------------------
* Below the saturation frequencies the families agree with the linearized prototype and
  eq. 9 within a few per cent, except at small amplitude and low frequency: A = 20 reads
  +1.2 dB, -5.5 deg at 0.1 rad/s (A = 50: +0.5 dB, -1.8 deg; A = 100: +0.1 dB, -0.8 deg).
  The cause is the *ankle*: its sliding-mode loop lets the ankle motor move by a nearly
  amplitude-independent ~0.7 motor rad in response to the trunk's reaction (3.6 % of the
  trunk motion at A = 20, 0.7 % at A = 100, 0.2 rad/s), and the ZMP is about 4.5 times
  more sensitive to the ankle than to the trunk.  With both measured motor angles as inputs
  the two-input linearization predicts the identified ZMP phasor within 0.05 % and 0.04 deg
  (A = 20, 0.2 rad/s) and 0.1 % / 0.1 deg at 2 and 10 rad/s.
* Above the saturation frequencies the set-point families fall (servo gain 0.12 at 100
  motor rad and 30 rad/s); the fundamental fraction dips to 0.1-0.3 where the saturated
  motion's third harmonic excites the 26.6 rad/s structural mode.
* Every point lies inside eq. 10's cover of eq. 9: max_k |G/G_P - 1| / |W_G| = 0.31 (at
  0.1 rad/s, A = 20).
* Nominal fit (43 of 60 points used; the others are saturated): c3 = 7.58 (+6.8 %),
  c0 = 147.5 (+2.4 %) on eq. 9's four poles; right-half-plane zero 4.41 rad/s (-2.1 %);
  the lag's group delay a1/a0 = 0.071 s (eq. 9: 0.079 s, -10 %).  An unconstrained Levy
  fit of the four poles is unstable (the structural mode and the servo lag dominate
  what the data say about them).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Optional, Sequence

import control as ct
import numpy as np

from biped_zmp.paper import equations as pm

__all__ = [
    "DEFAULT_FREQUENCIES_RAD_S", "DEFAULT_AMPLITUDES_MOTOR_RAD", "HarmonicFit",
    "extract_harmonic", "SineExperimentConfig", "measurement_window", "SinePoint",
    "run_prototype_sine_point", "IdentificationResult", "identify_prototype", "identify_lti",
    "RigidFit", "fit_rigid_numerator", "fit_lag_group_delay", "fit_denominator", "NominalFit",
    "fit_nominal_model",
    "average_family", "make_frd", "frd_response",
]

#: 20 log-spaced frequencies over 0.1-30 rad/s (section 7.1's fitting band).
DEFAULT_FREQUENCIES_RAD_S = tuple(float(w) for w in np.logspace(-1.0, math.log10(30.0), 20))
#: Trunk set-point amplitudes [motor rad] (module docstring).
DEFAULT_AMPLITUDES_MOTOR_RAD = (20.0, 50.0, 100.0)


# ----------------------------------------------------------------------- FRD helpers
def make_frd(response, omega, *, inputs="trunk_motor_angle", outputs="zmp",
             name: str | None = None) -> ct.FrequencyResponseData:
    """SISO FRD from complex samples ``response`` at ``omega`` [rad/s]."""
    response = np.asarray(response, dtype=complex).reshape(-1)
    omega = np.asarray(omega, dtype=float).reshape(-1)
    return ct.frd(response, omega, inputs=[inputs], outputs=[outputs], name=name)


def frd_response(frd: ct.FrequencyResponseData) -> tuple[np.ndarray, np.ndarray]:
    """(omega, complex response) of a SISO FRD, omega increasing."""
    omega = np.asarray(frd.omega, float)
    resp = np.asarray(frd.frdata if hasattr(frd, "frdata") else frd.fresp, complex).reshape(-1)
    return omega, resp


# ------------------------------------------------------------------------ extractor
@dataclass(frozen=True)
class HarmonicFit:
    """Fundamental of a periodic signal, from :func:`extract_harmonic`.

    ``phasor`` is Y in ``y(t) ~ offset + Im(Y exp(j w t)) + harmonics``, i.e. the complex
    amplitude relative to ``sin(w t)``: a signal ``a sin(w t + phi)`` has ``Y = a exp(j phi)``.
    """

    frequency_rad_s: float
    phasor: complex
    offset: float
    harmonics: tuple  # phasors of harmonics 2..n
    residual_rms: float  # rms of y minus the full harmonic fit
    ac_rms: float  # rms of y minus its offset
    fundamental_fraction: float  # |Y|^2/2 / ac_rms^2, in [0, 1]
    n_periods: int
    n_samples: int

    @property
    def residual_fraction(self) -> float:
        """residual_rms / ac_rms (0 for a noise-free periodic signal)."""
        return self.residual_rms / self.ac_rms if self.ac_rms > 0 else 0.0


def extract_harmonic(t, y, frequency_rad_s: float, *, t_start: float,
                     n_periods: int | None = None, n_harmonics: int = 5) -> HarmonicFit:
    """Least-squares fit of ``offset + sum_k (b_k sin k w t + c_k cos k w t)`` to ``y``.

    Parameters
    ----------
    t, y : array
        Samples (time in s); only ``t_start <= t <= t_start + n_periods * 2 pi / w`` is used.
    frequency_rad_s : float
        Excitation frequency w [rad/s].
    t_start : float
        Start of the analysis window [s] (after the transient).
    n_periods : int, optional
        Whole periods analysed; default all that fit in the samples after ``t_start``.
    n_harmonics : int
        Harmonics fitted (1 = fundamental only).

    Returns
    -------
    HarmonicFit

    Raises
    ------
    ValueError
        Non-finite samples, no complete period, or fewer samples than unknowns.
    """
    t = np.asarray(t, float).reshape(-1)
    y = np.asarray(y, float).reshape(-1)
    w = float(frequency_rad_s)
    if t.shape != y.shape:
        raise ValueError(f"extract_harmonic: t and y differ in length ({t.size}, {y.size})")
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"extract_harmonic: frequency {w!r} must be finite and > 0")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise ValueError("extract_harmonic: samples must be finite")
    period = 2 * math.pi / w
    available = (t[-1] - t_start) / period if t.size else 0.0
    if n_periods is None:
        n_periods = int(math.floor(available + 1e-9))
    if n_periods < 1 or available + 1e-6 < n_periods:
        raise ValueError(f"extract_harmonic: {available:.3g} periods after t_start = {t_start} "
                         f"s, {n_periods or 1} needed")
    t_end = t_start + n_periods * period
    m = (t >= t_start - 1e-12) & (t <= t_end + 1e-9)
    # Drop the last sample if it closes the period exactly (keeps the sum uniform).
    tt, yy = t[m], y[m]
    if tt.size > 1 and abs(tt[-1] - t_end) < 1e-9 and abs(tt[0] - t_start) < 1e-9:
        tt, yy = tt[:-1], yy[:-1]
    cols = [np.ones_like(tt)]
    for k in range(1, n_harmonics + 1):
        cols += [np.sin(k * w * tt), np.cos(k * w * tt)]
    X = np.column_stack(cols)
    if tt.size < 2 * X.shape[1]:
        raise ValueError(f"extract_harmonic: {tt.size} samples for {X.shape[1]} unknowns")
    coef, *_ = np.linalg.lstsq(X, yy, rcond=None)
    fit = X @ coef
    phasors = [complex(coef[2 * k - 1], coef[2 * k]) for k in range(1, n_harmonics + 1)]
    ac = yy - coef[0]
    ac_rms = float(np.sqrt(np.mean(ac ** 2)))
    residual_rms = float(np.sqrt(np.mean((yy - fit) ** 2)))
    frac = (abs(phasors[0]) ** 2 / 2) / ac_rms ** 2 if ac_rms > 0 else 0.0
    return HarmonicFit(frequency_rad_s=w, phasor=phasors[0], offset=float(coef[0]),
                       harmonics=tuple(phasors[1:]), residual_rms=residual_rms, ac_rms=ac_rms,
                       fundamental_fraction=float(min(frac, 1.0)), n_periods=int(n_periods),
                       n_samples=int(tt.size))


# ----------------------------------------------------------------- experiment config
@dataclass(frozen=True)
class SineExperimentConfig:
    """Settings of the sinusoidal identification experiment (section 7.1).

    Parameters
    ----------
    amplitudes_motor_rad : tuple of float
        Trunk set-point amplitudes A_i [motor rad] (at least one; the issue asks >= 3).
    frequencies_rad_s : tuple of float
        Excitation frequencies [rad/s], increasing.
    settle_time_s : float
        Transient discarded before the analysis window [s].  The slowest mode of the
        servo-held prototype is the trunk structural mode (decay rate 2.06 1/s), so 4 s
        leaves e^-8 = 3e-4 of its initial transient.
    min_measure_time_s : float
        The window holds ``max(min_periods, ceil(min_measure_time_s / period))`` periods.
    min_periods : int
    n_harmonics : int
        Harmonics in the least-squares fit.
    samples_per_period : int
        Log period ``min(max_log_period_s, period / samples_per_period)``.
    max_log_period_s : float
    integrator : str
        Drake integrator name for ``ResetIntegratorFromFlags`` (``"runge_kutta2"``), or
        ``"error_controlled"`` for the default RK3 with ``accuracy``.
    step_s : float
        Fixed step [s] (0.9 ms: one step per inner-loop sample).
    accuracy : float
        Target accuracy when ``integrator == "error_controlled"``.
    ankle_motor_rad, trunk_centre_motor_rad : float
        Operating point [motor rad].
    prototype, sensors : optional
        :class:`~biped_zmp.model.params.PrototypeParams` and
        :class:`~biped_zmp.model.sensors.ForceSensorParams` (defaults if None).
    """

    amplitudes_motor_rad: tuple = DEFAULT_AMPLITUDES_MOTOR_RAD
    frequencies_rad_s: tuple = DEFAULT_FREQUENCIES_RAD_S
    settle_time_s: float = 4.0
    min_measure_time_s: float = 4.0
    min_periods: int = 1
    n_harmonics: int = 5
    samples_per_period: int = 200
    max_log_period_s: float = 0.0045
    integrator: str = "runge_kutta2"
    step_s: float = 0.9e-3
    accuracy: float = 1e-4
    ankle_motor_rad: float = 50.0
    trunk_centre_motor_rad: float = 270.0
    prototype: object = None
    sensors: object = None

    def __post_init__(self):
        amps = tuple(float(a) for a in self.amplitudes_motor_rad)
        freqs = tuple(float(w) for w in self.frequencies_rad_s)
        if not amps or not all(math.isfinite(a) and a > 0 for a in amps):
            raise ValueError(f"amplitudes_motor_rad = {self.amplitudes_motor_rad!r} is outside "
                             "the allowed range: one or more finite amplitudes > 0")
        if not freqs or not all(math.isfinite(w) and w > 0 for w in freqs) or \
                any(b <= a for a, b in zip(freqs, freqs[1:])):
            raise ValueError(f"frequencies_rad_s = {self.frequencies_rad_s!r} is outside the "
                             "allowed range: finite, > 0, strictly increasing")
        for name in ("settle_time_s", "min_measure_time_s", "step_s", "max_log_period_s",
                     "accuracy"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"SineExperimentConfig.{name} = {v!r} is outside the allowed "
                                 "range: finite and > 0")
        if self.min_periods < 1 or self.n_harmonics < 1 or self.samples_per_period < 8:
            raise ValueError("SineExperimentConfig: min_periods >= 1, n_harmonics >= 1, "
                             "samples_per_period >= 8")
        object.__setattr__(self, "amplitudes_motor_rad", amps)
        object.__setattr__(self, "frequencies_rad_s", freqs)

    def cache_key(self, amplitude: float, frequency: float) -> str:
        """Hash of everything that changes one point's result."""
        d = dataclasses.asdict(self)
        d.pop("amplitudes_motor_rad"); d.pop("frequencies_rad_s")
        d["prototype"] = repr(self.prototype)
        d["sensors"] = repr(self.sensors)
        d["point"] = (float(amplitude), float(frequency))
        return hashlib.sha1(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def measurement_window(frequency_rad_s: float, config: SineExperimentConfig
                       ) -> tuple[float, int, float]:
    """(t_start, n_periods, t_end) of the analysis window for one frequency."""
    period = 2 * math.pi / frequency_rad_s
    n = max(config.min_periods, int(math.ceil(config.min_measure_time_s / period - 1e-9)))
    t0 = config.settle_time_s
    return t0, n, t0 + n * period


# ----------------------------------------------------------------------- one point
@dataclass
class SinePoint:
    """Result of one (amplitude, frequency) experiment."""

    amplitude_motor_rad: float
    frequency_rad_s: float
    reference: HarmonicFit
    motor: HarmonicFit
    zmp: HarmonicFit
    wall_s: float
    simulated_s: float
    trace: dict = field(default_factory=dict, repr=False)  # decimated window for figures
    ankle: Optional[HarmonicFit] = None  # measured ankle motor angle (held at its centre)

    @property
    def g_ref(self) -> complex:
        """ZMP per trunk set point [normalised ZMP / motor rad]."""
        return self.zmp.phasor / self.reference.phasor

    @property
    def g_motor(self) -> complex:
        """ZMP per measured trunk motor angle."""
        return self.zmp.phasor / self.motor.phasor

    @property
    def servo(self) -> complex:
        """Measured trunk motor angle per set point."""
        return self.motor.phasor / self.reference.phasor

    @property
    def ankle_coupling(self) -> complex:
        """Measured ankle motor angle per trunk set point (0 for an ideal ankle servo)."""
        return self.ankle.phasor / self.reference.phasor if self.ankle is not None else 0j

    def to_json(self) -> dict:
        def hf(h: HarmonicFit):
            d = dataclasses.asdict(h)
            d["phasor"] = [h.phasor.real, h.phasor.imag]
            d["harmonics"] = [[c.real, c.imag] for c in h.harmonics]
            return d
        return {"amplitude_motor_rad": self.amplitude_motor_rad,
                "frequency_rad_s": self.frequency_rad_s, "reference": hf(self.reference),
                "motor": hf(self.motor), "zmp": hf(self.zmp), "wall_s": self.wall_s,
                "simulated_s": self.simulated_s, "trace": self.trace,
                "ankle": hf(self.ankle) if self.ankle is not None else None}

    @classmethod
    def from_json(cls, d: dict) -> "SinePoint":
        def hf(x):
            x = dict(x)
            x["phasor"] = complex(*x["phasor"])
            x["harmonics"] = tuple(complex(*c) for c in x["harmonics"])
            return HarmonicFit(**x)
        return cls(d["amplitude_motor_rad"], d["frequency_rad_s"], hf(d["reference"]),
                   hf(d["motor"]), hf(d["zmp"]), d["wall_s"], d["simulated_s"],
                   d.get("trace", {}), hf(d["ankle"]) if d.get("ankle") else None)


def build_sine_experiment(amplitude_motor_rad: float, frequency_rad_s: float,
                          config: SineExperimentConfig, log_period_s: float):
    """Plant + estimator + sliding-mode inner loop + sinusoidal trunk set point."""
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

    from biped_zmp.control.inner_loop import SlidingModeController, add_sinusoidal_motor_reference
    from biped_zmp.model.params import PrototypeParams
    from biped_zmp.model.plant import (BipedPlant, _Constants, evaluate_prototype, holding_voltage,
                                 static_equilibrium_state)
    from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator

    p = config.prototype if config.prototype is not None else PrototypeParams()
    sp = config.sensors if config.sensors is not None else ForceSensorParams(foot=p.foot)
    x0 = static_equilibrium_state(p, config.ankle_motor_rad, config.trunk_centre_motor_rad)
    static = evaluate_prototype(_Constants(p), x0, holding_voltage(p, x0), (0.0, 0.0, 0.0),
                                (0.0,) * 4)
    b = DiagramBuilder()
    plant = b.AddNamedSystem("biped_plant", BipedPlant(p))
    est = b.AddNamedSystem("force_sensor_zmp_estimator", ForceSensorZmpEstimator(
        sp, initial_cell_forces_N=tuple(float(v) for v in static["cells"])))
    smc = b.AddNamedSystem("sliding_mode_controller", SlidingModeController())
    ref = add_sinusoidal_motor_reference(
        b, centre_rad=(config.ankle_motor_rad, config.trunk_centre_motor_rad),
        amplitude_rad=(0.0, float(amplitude_motor_rad)),
        frequency_rad_per_s=(float(frequency_rad_s), float(frequency_rad_s)))
    b.Connect(ref, smc.GetInputPort("motor_reference"))
    b.Connect(plant.GetOutputPort("motor_state"), smc.GetInputPort("motor_state"))
    b.Connect(smc.GetOutputPort("motor_voltage_V"), plant.get_motor_voltage_input_port())
    b.Connect(plant.GetOutputPort("load_cell_forces"), est.get_load_cell_forces_input_port())
    for label, port, n in (("platform_motion", plant.get_platform_motion_input_port(), 3),
                           ("foot_loads", plant.get_foot_loads_input_port(), 4),
                           ("force_noise", est.get_force_noise_input_port(), 2)):
        src = b.AddNamedSystem(f"zero_{label}", ConstantVectorSource(np.zeros(n)))
        b.Connect(src.get_output_port(), port)
    logs = {"zmp": LogVectorOutput(est.GetOutputPort("zmp"), b, log_period_s),
            "motor_state": LogVectorOutput(plant.GetOutputPort("motor_state"), b, log_period_s),
            "reference": LogVectorOutput(ref, b, log_period_s),
            "command": LogVectorOutput(smc.GetOutputPort("motor_voltage_V"), b, log_period_s)}
    diagram = b.Build()
    diagram.set_name("trunk_sine_identification")
    return diagram, plant, x0, logs


def _simulate(diagram, plant, x0, config: SineExperimentConfig, t_end: float):
    from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator

    sim = Simulator(diagram)
    plant.GetMyMutableContextFromRoot(sim.get_mutable_context()).SetContinuousState(x0)
    if config.integrator == "error_controlled":
        sim.get_mutable_integrator().set_target_accuracy(config.accuracy)
    else:
        ResetIntegratorFromFlags(sim, config.integrator, config.step_s)
        sim.get_mutable_integrator().set_fixed_step_mode(True)
    sim.Initialize()
    sim.AdvanceTo(t_end)
    return sim


def _decimate_trace(t, signals: dict, t0: float, t1: float, n: int = 600) -> dict:
    m = (t >= t0) & (t <= t1)
    idx = np.flatnonzero(m)
    if idx.size > n:
        idx = idx[np.linspace(0, idx.size - 1, n).astype(int)]
    out = {"t": t[idx].tolist()}
    for k, v in signals.items():
        out[k] = np.asarray(v)[idx].tolist()
    return out


def _log_period(period: float, config: SineExperimentConfig) -> float:
    """A whole number of integration steps (log events then fall on step boundaries and do
    not shorten steps), at most ``max_log_period_s`` and ``period / samples_per_period``."""
    target = min(config.max_log_period_s, period / config.samples_per_period)
    k = max(1, int(math.floor(target / config.step_s + 1e-9)))
    return k * config.step_s


def run_prototype_sine_point(amplitude_motor_rad: float, frequency_rad_s: float,
                             config: SineExperimentConfig | None = None) -> SinePoint:
    """Run one sinusoidal experiment on the nonlinear prototype and extract the response."""
    config = SineExperimentConfig() if config is None else config
    w = float(frequency_rad_s)
    period = 2 * math.pi / w
    log_period = _log_period(period, config)
    t0, n, t_end = measurement_window(w, config)
    diagram, plant, x0, logs = build_sine_experiment(amplitude_motor_rad, w, config, log_period)
    start = time.perf_counter()
    sim = _simulate(diagram, plant, x0, config, t_end + 2 * log_period)
    wall = time.perf_counter() - start
    ctx = sim.get_context()
    zl = logs["zmp"].FindLog(ctx)
    t = zl.sample_times()
    z = zl.data()[0]
    gamma1 = logs["motor_state"].FindLog(ctx).data()[0]
    gamma2 = logs["motor_state"].FindLog(ctx).data()[1]
    r2 = logs["reference"].FindLog(ctx).data()[1]
    u2 = logs["command"].FindLog(ctx).data()[1]
    kw = dict(t_start=t0, n_periods=n, n_harmonics=config.n_harmonics)
    ref = extract_harmonic(t, r2, w, **kw)
    mot = extract_harmonic(t, gamma2, w, **kw)
    zmp = extract_harmonic(t, z, w, **kw)
    ankle = extract_harmonic(t, gamma1, w, **kw)
    trace_t1 = t0 + min(n, 3) * period
    trace = _decimate_trace(t, {"zmp": z, "trunk_motor": gamma2, "trunk_motor_reference": r2,
                                "trunk_command_V": u2}, t0, trace_t1)
    trace["zmp_fit"] = (zmp.offset + np.imag(zmp.phasor * np.exp(1j * w * np.asarray(
        trace["t"])))).tolist()
    return SinePoint(float(amplitude_motor_rad), w, ref, mot, zmp, wall, float(t_end), trace,
                     ankle)


def _point_worker(args):
    amplitude, frequency, config = args
    return run_prototype_sine_point(amplitude, frequency, config).to_json()


# --------------------------------------------------------------------- the families
@dataclass
class IdentificationResult:
    """Families of identified frequency responses, one per amplitude.

    Attributes
    ----------
    omega : ndarray
        Frequencies [rad/s].
    amplitudes : tuple of float
        A_i [motor rad] (for :func:`identify_lti`: input amplitudes).
    families : dict
        A_i -> FRD of the ZMP per trunk set point (``trunk_motor_angle`` -> ``zmp``), the
        paper's G_Ai (Figs. 13-14).
    families_motor : dict
        A_i -> FRD of the ZMP per *measured* trunk motor angle.
    servo : dict
        A_i -> FRD of measured motor angle per set point (1 for an ideal inner loop).
    fundamental_fraction, residual_fraction : ndarray (n_amplitudes, n_frequencies)
        Per-point quality indices (module docstring).
    wall_s : ndarray (n_amplitudes, n_frequencies)
        Wall time per point [s] (0 for cached points).
    total_wall_s : float
    points : list of SinePoint
    """

    omega: np.ndarray
    amplitudes: tuple
    families: dict
    families_motor: dict
    servo: dict
    fundamental_fraction: np.ndarray
    residual_fraction: np.ndarray
    wall_s: np.ndarray
    total_wall_s: float = 0.0
    points: list = field(default_factory=list, repr=False)

    def response_array(self, which: str = "families") -> np.ndarray:
        """Complex responses (n_amplitudes, n_frequencies) of ``families``/``families_motor``/``servo``."""
        d = getattr(self, which)
        return np.array([frd_response(d[a])[1] for a in self.amplitudes])

    def save_npz(self, path) -> None:
        np.savez(path, omega=self.omega, amplitudes=np.array(self.amplitudes),
                 g_ref=self.response_array("families"),
                 g_motor=self.response_array("families_motor"),
                 servo=self.response_array("servo"),
                 fundamental_fraction=self.fundamental_fraction,
                 residual_fraction=self.residual_fraction, wall_s=self.wall_s,
                 total_wall_s=self.total_wall_s)

    @classmethod
    def load_npz(cls, path) -> "IdentificationResult":
        d = np.load(path)
        return cls.from_arrays(d["omega"], tuple(float(a) for a in d["amplitudes"]), d["g_ref"],
                               d["g_motor"], d["servo"], d["fundamental_fraction"],
                               d["residual_fraction"], d["wall_s"], float(d["total_wall_s"]))

    @classmethod
    def from_arrays(cls, omega, amplitudes, g_ref, g_motor, servo, fundamental_fraction,
                    residual_fraction, wall_s, total_wall_s=0.0, points=()):
        omega = np.asarray(omega, float)
        fam = {a: make_frd(g_ref[i], omega, name=f"G_A{a:g}") for i, a in enumerate(amplitudes)}
        famm = {a: make_frd(g_motor[i], omega, name=f"G_motor_A{a:g}")
                for i, a in enumerate(amplitudes)}
        sv = {a: make_frd(servo[i], omega, inputs="trunk_motor_reference",
                          outputs="trunk_motor_angle", name=f"servo_A{a:g}")
              for i, a in enumerate(amplitudes)}
        return cls(omega, tuple(amplitudes), fam, famm, sv, np.asarray(fundamental_fraction),
                   np.asarray(residual_fraction), np.asarray(wall_s), float(total_wall_s),
                   list(points))


def _point_file(cache_dir: Path, amplitude: float, frequency: float) -> Path:
    return cache_dir / f"point_A{amplitude:g}_w{frequency:.6g}.json"


def identify_prototype(config: SineExperimentConfig | None = None, *,
                       cache_dir=None, max_workers: int | None = None,
                       progress: Optional[Callable[[str], None]] = None
                       ) -> IdentificationResult:
    """The section 7.1 experiment on the nonlinear prototype, every (A_i, w_k) point.

    Parameters
    ----------
    config : SineExperimentConfig, optional
    cache_dir : path, optional
        One JSON file per finished point; points already there (same settings) are loaded
        instead of run.
    max_workers : int, optional
        Processes (default ``os.cpu_count()``); 1 runs in this process.
    progress : callable, optional
        Called with a one-line message per finished point.
    """
    config = SineExperimentConfig() if config is None else config
    cache = Path(cache_dir) if cache_dir is not None else None
    if cache is not None:
        cache.mkdir(parents=True, exist_ok=True)
    amps, freqs = config.amplitudes_motor_rad, config.frequencies_rad_s
    done: dict = {}
    todo = []
    for a in amps:
        for w in freqs:
            key = config.cache_key(a, w)
            f = _point_file(cache, a, w) if cache is not None else None
            if f is not None and f.exists():
                try:
                    d = json.loads(f.read_text())
                    if d.get("key") == key:
                        done[(a, w)] = (SinePoint.from_json(d["point"]), True)
                        continue
                except (ValueError, KeyError, TypeError):
                    pass
            todo.append((a, w))
    # Longest runs first so the pool stays busy to the end.
    todo.sort(key=lambda aw: -measurement_window(aw[1], config)[2])
    start = time.perf_counter()

    def finish(a, w, d):
        pt = SinePoint.from_json(d)
        done[(a, w)] = (pt, False)
        if cache is not None:
            tmp = _point_file(cache, a, w).with_suffix(".tmp")
            tmp.write_text(json.dumps({"key": config.cache_key(a, w), "point": d}))
            os.replace(tmp, _point_file(cache, a, w))
        if progress is not None:
            g = pt.g_ref
            progress(f"A = {a:g} motor rad, w = {w:.4g} rad/s: |G| = {20 * math.log10(abs(g)):.2f}"
                     f" dB, angle {math.degrees(math.atan2(g.imag, g.real)):.1f} deg, fundamental "
                     f"fraction {pt.zmp.fundamental_fraction:.4f} ({pt.wall_s:.1f} s wall, "
                     f"{len(done)}/{len(amps) * len(freqs)})")

    workers = (os.cpu_count() or 1) if max_workers is None else int(max_workers)
    if todo:
        if workers <= 1 or len(todo) == 1:
            for a, w in todo:
                finish(a, w, _point_worker((a, w, config)))
        else:
            import multiprocessing as mp
            # "fork" where available: workers need no ``if __name__ == "__main__"`` guard in
            # the calling script, and nothing here runs threads before the fork.
            method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
            with ProcessPoolExecutor(max_workers=min(workers, len(todo)),
                                     mp_context=mp.get_context(method)) as pool:
                futures = {pool.submit(_point_worker, (a, w, config)): (a, w) for a, w in todo}
                for fut in as_completed(futures):
                    a, w = futures[fut]
                    finish(a, w, fut.result())
    total = time.perf_counter() - start
    shape = (len(amps), len(freqs))
    g_ref = np.zeros(shape, complex); g_mot = np.zeros(shape, complex); sv = np.zeros(shape, complex)
    ff = np.zeros(shape); rf = np.zeros(shape); wall = np.zeros(shape)
    points = []
    for i, a in enumerate(amps):
        for k, w in enumerate(freqs):
            pt, cached = done[(a, w)]
            points.append(pt)
            g_ref[i, k], g_mot[i, k], sv[i, k] = pt.g_ref, pt.g_motor, pt.servo
            ff[i, k] = pt.zmp.fundamental_fraction
            rf[i, k] = pt.zmp.residual_fraction
            wall[i, k] = 0.0 if cached else pt.wall_s
    return IdentificationResult.from_arrays(np.array(freqs), amps, g_ref, g_mot, sv, ff, rf, wall,
                                            total, points)


def identify_lti(sys, amplitudes: Sequence[float] = (1.0,),
                 frequencies_rad_s: Sequence[float] = DEFAULT_FREQUENCIES_RAD_S, *,
                 settle_time_s: float = 4.0, min_measure_time_s: float = 4.0,
                 samples_per_period: int = 200, max_sample_period_s: float = 0.005,
                 n_harmonics: int = 5, output_noise_std: float = 0.0,
                 seed: int = 0) -> IdentificationResult:
    """The same experiment and extractor on a linear python-control system (``forced_response``).

    Used to check the extractor against a known frequency response
    (``tests/test_identification.py``).
    """
    sys = ct.ss(sys)
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError("identify_lti: SISO system required")
    cfg = SineExperimentConfig(amplitudes_motor_rad=tuple(amplitudes),
                               frequencies_rad_s=tuple(frequencies_rad_s),
                               settle_time_s=settle_time_s, min_measure_time_s=min_measure_time_s,
                               samples_per_period=samples_per_period, n_harmonics=n_harmonics)
    rng = np.random.default_rng(seed)
    shape = (len(cfg.amplitudes_motor_rad), len(cfg.frequencies_rad_s))
    g = np.zeros(shape, complex); ff = np.zeros(shape); rf = np.zeros(shape)
    start = time.perf_counter()
    for i, a in enumerate(cfg.amplitudes_motor_rad):
        for k, w in enumerate(cfg.frequencies_rad_s):
            t0, n, t_end = measurement_window(w, cfg)
            dt = min(max_sample_period_s, 2 * math.pi / w / samples_per_period)
            t = np.arange(0.0, t_end + 2 * dt, dt)
            u = a * np.sin(w * t)
            y = np.asarray(ct.forced_response(sys, t, u).outputs).reshape(-1)
            if output_noise_std > 0:
                y = y + output_noise_std * rng.standard_normal(y.size)
            fu = extract_harmonic(t, u, w, t_start=t0, n_periods=n, n_harmonics=n_harmonics)
            fy = extract_harmonic(t, y, w, t_start=t0, n_periods=n, n_harmonics=n_harmonics)
            g[i, k] = fy.phasor / fu.phasor
            ff[i, k] = fy.fundamental_fraction
            rf[i, k] = fy.residual_fraction
    total = time.perf_counter() - start
    ones = np.ones(shape, complex)
    return IdentificationResult.from_arrays(np.array(cfg.frequencies_rad_s),
                                            cfg.amplitudes_motor_rad, g, g, ones, ff, rf,
                                            np.zeros(shape), total)


# ------------------------------------------------------------------------ the fits
def average_family(families, omega=None) -> ct.FrequencyResponseData:
    """Complex mean over the family members (same grid required)."""
    items = list(families.values()) if isinstance(families, dict) else list(families)
    if not items:
        raise ValueError("average_family: empty family")
    w0, r0 = frd_response(items[0])
    acc = np.zeros_like(r0)
    for f in items:
        w, r = frd_response(f)
        if w.shape != w0.shape or not np.allclose(w, w0, rtol=1e-12):
            raise ValueError("average_family: family members on different frequency grids")
        acc = acc + r
    return make_frd(acc / len(items), w0, name="G_mean")


def _pooled(data, omega=None, quality=None, servo_tolerance: float = 0.02):
    """(omega, response, quality) pooled over all members.

    ``data``: an :class:`IdentificationResult` (quality from its points, below), an FRD, a
    dict/list of FRDs, or a complex array with ``omega``.  For an IdentificationResult the
    quality of a point is its fundamental fraction where the measured trunk motor followed
    its set point within ``servo_tolerance`` (``|servo - 1|``, complex), and 0 elsewhere:
    points where the amplifier saturated (the inner loop fell behind) say nothing about the
    plant's rigid response.  Otherwise quality is ``quality`` or 1.
    """
    if isinstance(data, IdentificationResult):
        g = data.response_array("families")
        sv = data.response_array("servo")
        w = np.tile(data.omega, (g.shape[0], 1))
        q = data.fundamental_fraction * (np.abs(sv - 1.0) <= servo_tolerance)
        return w.ravel(), g.ravel(), q.ravel().astype(float)
    if isinstance(data, ct.FrequencyResponseData):
        w, g = frd_response(data)
    elif isinstance(data, dict) or (isinstance(data, (list, tuple)) and data and
                                    isinstance(data[0], ct.FrequencyResponseData)):
        items = list(data.values()) if isinstance(data, dict) else list(data)
        if not items:
            raise ValueError("empty family")
        ws, rs = zip(*(frd_response(f) for f in items))
        w, g = np.concatenate(ws), np.concatenate(rs)
    else:
        if omega is None:
            raise ValueError("omega is required with array data")
        w = np.asarray(omega, float).reshape(-1)
        g = np.asarray(data, complex).reshape(-1)
    if w.shape != g.shape:
        raise ValueError(f"{w.size} frequencies for {g.size} responses")
    q = np.ones(w.size) if quality is None else np.asarray(quality, float).reshape(-1)
    if q.shape != w.shape:
        raise ValueError("quality does not match the data")
    return w, g, q


@dataclass(frozen=True)
class RigidFit:
    """Rigid-body model ``c3 s^2 - c0`` in DC-normalised form (numerator / den(0)).

    ``G(s) ~ (c3n s^2 - c0n) H(s)`` with a unity-DC-gain lag H (eq. 9: c3n = 7.1/1.185e6,
    c0n = 144.1/1.185e6 = -G(0)).  The right-half-plane zero is ``sqrt(c0/c3)`` [rad/s].
    """

    c3_normalised: float  # [normalised ZMP per motor rad per (rad/s)^2]
    c0_normalised: float  # [normalised ZMP per motor rad]
    band_rad_s: tuple
    n_points: int  # points with nonzero weight
    weighted_rms_relative_error: float

    @property
    def rhp_zero_rad_s(self) -> float:
        return math.sqrt(self.c0_normalised / self.c3_normalised)


def fit_rigid_numerator(data, omega=None, *, band_rad_s=(0.1, 30.0), weights=None,
                        quality=None, servo_tolerance: float = 0.02,
                        rigid_corner_rad_s: float | None = 4 * math.pi,
                        lag=None) -> RigidFit:
    """Weighted least squares of the rigid-body model ``c3 s^2 - c0`` (section 7.1).

    On s = jw the rigid model is real, ``-(c3 w^2 + c0)``: its phase is constant (180 deg)
    and only the magnitude carries (c3, c0).  The fit is therefore the linear least squares
    of ``c3 w^2 + c0 = |G(jw)|`` over the band with weights

        ``q_k / |G_k| / (1 + (w_k / rigid_corner)^4)``

    (relative error; ``q_k`` the point's quality, see :func:`_pooled`; a roll-off above the
    corner, default 2 Hz, where the paper's data left the rigid model).  ``weights``
    overrides all of it.  Exact data of any ``c3 s^2 - c0`` (or with a lag of unit
    magnitude) are recovered exactly.

    Parameters
    ----------
    data : IdentificationResult, FRD, dict/list of FRD (pooled), or complex array with omega
    band_rad_s : (float, float)
    weights : array, optional
        Per-point weights, same length as the pooled data.
    quality : array, optional
        Per-point quality for FRD/array data (an IdentificationResult supplies its own).
    servo_tolerance : float
        See :func:`_pooled`.
    rigid_corner_rad_s : float or None
        None: no roll-off.
    lag : LTI, optional
        A unity-DC-gain lag H already decided on (e.g. eq. 9's four poles): the data are
        divided by |H(jw)| first, so that ``(c3 s^2 - c0) H`` is what is fitted.
    """
    w, g, q = _pooled(data, omega, quality, servo_tolerance)
    if lag is not None:
        g = g / np.abs(np.asarray(ct.frequency_response(lag, w).complex).reshape(-1))
    if w.size == 0 or not (np.all(np.isfinite(w)) and np.all(np.isfinite(g))):
        raise ValueError("fit_rigid_numerator: data must be non-empty and finite")
    if weights is None:
        wt = q / np.maximum(np.abs(g), 1e-300)
        if rigid_corner_rad_s is not None:
            wt = wt / (1.0 + (w / rigid_corner_rad_s) ** 4)
    else:
        wt = np.asarray(weights, float).reshape(-1)
        if wt.size != w.size:
            raise ValueError("fit_rigid_numerator: weights do not match the data")
    m = (w >= band_rad_s[0] * (1 - 1e-12)) & (w <= band_rad_s[1] * (1 + 1e-12)) & (wt > 0)
    if m.sum() < 2:
        raise ValueError(f"fit_rigid_numerator: {m.sum()} usable points in the band "
                         f"{band_rad_s}, need at least 2")
    w, mag, wt = w[m], np.abs(g[m]), wt[m]
    X = np.column_stack([w ** 2, np.ones_like(w)]) * wt[:, None]
    coef, *_ = np.linalg.lstsq(X, mag * wt, rcond=None)
    c3, c0 = float(coef[0]), float(coef[1])
    if not (c3 > 0 and c0 > 0):
        raise ValueError(f"fit_rigid_numerator: fitted c3 = {c3:.3g}, c0 = {c0:.3g} are not "
                         "both positive: the data do not look like c3 s^2 - c0")
    rel = (c3 * w ** 2 + c0 - mag) / mag
    rms = float(np.sqrt(np.sum((wt * mag * rel) ** 2) / np.sum((wt * mag) ** 2)))
    return RigidFit(c3, c0, tuple(band_rad_s), int(w.size), rms)


def fit_lag_group_delay(data, rigid: RigidFit, omega=None, *, band_rad_s=(0.1, 4 * math.pi),
                        quality=None, servo_tolerance: float = 0.02,
                        with_offset: bool = True) -> float:
    """Low-frequency group delay b1 = a1/a0 [s] of the lag ``H = G / (c3n s^2 - c0n)``.

    For H = a0/D(s), ``angle H(jw) = -b1 w + O(w^3)``; least squares of the phase on
    ``(w, w^3)`` and, with ``with_offset``, a constant (the prototype's small-amplitude data
    carry a frequency-independent phase offset of a few degrees at low frequency: the
    ankle's inner loop lets the ankle move by a fixed ~0.7 motor rad in response to the
    trunk's reaction, a hysteresis-like effect), over the band, quality-weighted.
    Eq. 9: 93908/1.185e6 = 0.0792 s.  This is the one property of the four poles that data
    below ~10 rad/s determine well.
    """
    w, g, q = _pooled(data, omega, quality, servo_tolerance)
    m = (w >= band_rad_s[0] * (1 - 1e-12)) & (w <= band_rad_s[1] * (1 + 1e-12)) & (q > 0)
    if m.sum() < 2:
        raise ValueError("fit_lag_group_delay: fewer than 2 usable points in the band")
    w, g, q = w[m], g[m], q[m]
    n_rigid = rigid.c3_normalised * (1j * w) ** 2 - rigid.c0_normalised
    ph = np.angle(g / n_rigid)  # within +-pi: the lag is below 90 deg in this band
    cols = [w, w ** 3] + ([np.ones_like(w)] if with_offset else [])
    X = np.column_stack(cols) * q[:, None]
    coef, *_ = np.linalg.lstsq(X, ph * q, rcond=None)
    return float(-coef[0])


def fit_denominator(data, rigid: RigidFit, omega=None, *, order: int = 4,
                    band_rad_s=(0.1, 30.0), quality=None, servo_tolerance: float = 0.02,
                    iterations: int = 10) -> np.ndarray:
    """Monic denominator of ``G = (c3n s^2 - c0n) a0 / D(s)`` fitted to the lag ``H = G / N``.

    Linear least squares on ``D(jw)/a0 = 1/H(jw)`` (Levy), then Sanathanan-Koerner
    iterations (weights ``1/|D_prev(jw)|``), quality-weighted.  Returns the monic
    coefficients, highest power first.  Exact data of a rigid numerator over a 4th-order
    lag are recovered exactly; on the prototype's data the fit is ill-conditioned (below
    ~10 rad/s the lag is almost a pure group delay and the trunk's structural mode sits at
    26.6 rad/s), so :func:`fit_nominal_model` keeps eq. 9's poles by default.
    """
    w, g, q = _pooled(data, omega, quality, servo_tolerance)
    m = (w >= band_rad_s[0] * (1 - 1e-12)) & (w <= band_rad_s[1] * (1 + 1e-12)) & (q > 0)
    w, g, q = w[m], g[m], q[m]
    if w.size < order:
        raise ValueError(f"fit_denominator: {w.size} points for order {order}")
    s = 1j * w
    n_rigid = rigid.c3_normalised * s ** 2 - rigid.c0_normalised
    h_inv = n_rigid / g  # = D(s)/a0
    sk = np.ones(w.size)
    b = None
    for _ in range(max(1, iterations)):
        # unknowns b1..b_order: D/a0 = 1 + b1 s + ... + b_order s^order
        X = np.column_stack([s ** k for k in range(1, order + 1)]) * (q * sk)[:, None]
        rhs = (h_inv - 1.0) * q * sk
        b, *_ = np.linalg.lstsq(np.vstack([X.real, X.imag]),
                                np.concatenate([rhs.real, rhs.imag]), rcond=None)
        d_fit = 1.0 + sum(b[k - 1] * s ** k for k in range(1, order + 1))
        sk = 1.0 / np.maximum(np.abs(d_fit), 1e-12)
    a0 = 1.0 / b[-1]
    return np.concatenate([[1.0], b[-2::-1] * a0, [a0]])  # s^n + ... + a0


@dataclass
class NominalFit:
    """Nominal model from identified data (eq. 9's procedure), compared with eq. 9."""

    rigid: RigidFit
    numerator: np.ndarray  # (c3, 0, -c0), highest power first, on the denominator's a0
    denominator: np.ndarray  # monic, order 4
    model: ct.TransferFunction
    denominator_source: str  # "eq9" or "fitted"
    lag_group_delay_s: float  # a1/a0 of the data's lag (fit_lag_group_delay)
    fitted_denominator: np.ndarray | None = None  # Levy/SK four poles, for information
    rigid_without_lag: RigidFit | None = None  # the paper's literal first step

    @property
    def c3(self) -> float:
        return float(self.numerator[0])

    @property
    def c0(self) -> float:
        return float(-self.numerator[-1])

    @property
    def rhp_zero_rad_s(self) -> float:
        return self.rigid.rhp_zero_rad_s

    def comparison_with_eq9(self) -> dict:
        """Coefficient-by-coefficient comparison with eq. 9 (relative differences)."""
        eq9_num = np.array(pm.G_P_NUM)
        eq9_den = np.array(pm.G_P_DEN)
        out = {"c3": {"fit": self.c3, "eq9": eq9_num[0]},
               "c0": {"fit": self.c0, "eq9": -eq9_num[-1]},
               "c3/a0": {"fit": self.rigid.c3_normalised, "eq9": eq9_num[0] / eq9_den[-1]},
               "c0/a0 (= -DC gain)": {"fit": self.rigid.c0_normalised,
                                      "eq9": -eq9_num[-1] / eq9_den[-1]},
               "rhp_zero_rad_s": {"fit": self.rhp_zero_rad_s,
                                  "eq9": math.sqrt(-eq9_num[-1] / eq9_num[0])},
               "a1/a0 (lag group delay, s)": {"fit": self.lag_group_delay_s,
                                              "eq9": eq9_den[-2] / eq9_den[-1]}}
        for k, name in enumerate(("a3 (s^3)", "a2 (s^2)", "a1 (s^1)", "a0 (s^0)")):
            out[name] = {"fit": float(self.denominator[k + 1]), "eq9": float(eq9_den[k + 1]),
                         "source": self.denominator_source}
        for v in out.values():
            f, e = np.asarray(v["fit"], float), np.asarray(v["eq9"], float)
            v["relative_difference"] = ((f - e) / e).tolist()
        if self.rigid_without_lag is not None:
            r = self.rigid_without_lag
            out["rigid fit before the poles (c3/a0, c0/a0, zero)"] = {
                "fit": [r.c3_normalised, r.c0_normalised, r.rhp_zero_rad_s],
                "eq9": [eq9_num[0] / eq9_den[-1], -eq9_num[-1] / eq9_den[-1],
                        math.sqrt(-eq9_num[-1] / eq9_num[0])]}
        if self.fitted_denominator is not None:
            poles = np.sort_complex(np.roots(self.fitted_denominator))
            out["levy_fit_denominator"] = {
                "coefficients": self.fitted_denominator.tolist(),
                "poles": [[p.real, p.imag] for p in poles],
                "stable": bool(np.all(poles.real < 0))}
        out["poles_eq9"] = [[p.real, p.imag] for p in np.sort_complex(np.roots(eq9_den))]
        return out


def fit_nominal_model(data, omega=None, *, band_rad_s=(0.1, 30.0),
                      rigid_corner_rad_s: float | None = 4 * math.pi,
                      denominator: str = "eq9", denominator_band_rad_s=(0.1, 4 * math.pi),
                      quality=None, servo_tolerance: float = 0.02) -> NominalFit:
    """Eq. 9's procedure: rigid numerator by weighted LS, then four poles.

    Parameters
    ----------
    data : IdentificationResult (preferred: its per-point quality is used), FRD(s), arrays
    denominator : {"eq9", "fit"}
        ``"eq9"`` (default): the paper's four poles "added far from the origin", eq. 9's
        denominator; the rigid numerator is then refitted on them (the data divided by the
        poles' |a0/D(jw)|), c3 = c3n a0, c0 = c0n a0.  The first, pole-free fit is kept in
        :attr:`NominalFit.rigid_without_lag`.
        ``"fit"``: the Levy/SK fit of :func:`fit_denominator` over
        ``denominator_band_rad_s`` (ill-conditioned on the prototype's data; see there).
        Either way the Levy fit and the lag's group delay are reported.
    """
    kw = dict(quality=quality, servo_tolerance=servo_tolerance)
    fit_kw = dict(band_rad_s=band_rad_s, rigid_corner_rad_s=rigid_corner_rad_s, **kw)
    rigid0 = fit_rigid_numerator(data, omega, **fit_kw)
    b1 = fit_lag_group_delay(data, rigid0, omega, **kw)
    try:
        levy = fit_denominator(data, rigid0, omega, band_rad_s=denominator_band_rad_s, **kw)
    except (ValueError, np.linalg.LinAlgError):
        levy = None
    if denominator == "fit":
        if levy is None:
            raise ValueError("fit_nominal_model: too few points to fit the denominator")
        den, src = levy, "fitted"
    elif denominator == "eq9":
        den, src = np.array(pm.G_P_DEN, float), "eq9"
    else:
        raise ValueError(f"denominator = {denominator!r} is outside the allowed range: "
                         "'eq9' or 'fit'")
    a0 = den[-1]
    # With the poles decided, refit the numerator on them (|data| / |a0 / D|).
    if np.all(np.real(np.roots(den)) < 0):
        rigid = fit_rigid_numerator(data, omega, lag=ct.tf([a0], den), **fit_kw)
    else:
        rigid = rigid0
    num = np.array([rigid.c3_normalised * a0, 0.0, -rigid.c0_normalised * a0])
    model = ct.tf(num, den, inputs="trunk_motor_angle", outputs="zmp", name="G_P_identified")
    return NominalFit(rigid=rigid, numerator=num, denominator=den, model=model,
                      denominator_source=src, lag_group_delay_s=b1, fitted_denominator=levy,
                      rigid_without_lag=rigid0)
