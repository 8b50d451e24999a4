"""The sine-sweep identification experiment on the nonlinear prototype (Caballero et al. 2004,
sec. 7.1, Figs. 13-14).

Sinusoidal trunk set points of several amplitudes, the ZMP measured, and the complex
response at the excitation frequency per point (:func:`extract_harmonic`): the families
G_Ai(jw) of :class:`IdentificationResult`. Points run on the compiled loop
(:mod:`biped_zmp.simulation.kernel`, the default) or the Drake diagram, in parallel
processes, and are cached one JSON file per point. :func:`identify_lti` runs the same experiment on a linear system.
The experiment, its integration settings and the amplitudes: ``docs/identification.md``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import control as ct
import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from biped_zmp.controllers.inner_loop import (
    SlidingModeController,
    SlidingModeGains,
    add_sinusoidal_motor_reference,
)
from biped_zmp.design.frd import frd_response, make_frd
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.prototype import add_prototype, fix_unused_inputs_to_zero
from biped_zmp.simulation.cascade import CascadeConfig
from biped_zmp.simulation.kernel import compile_kernel, kernel_inputs, run_kernel
from biped_zmp.util.progress import Progress
from biped_zmp.util.validation import check_choice, check_positive, fail

__all__ = [
    "DEFAULT_FREQUENCIES_RAD_S",
    "DEFAULT_AMPLITUDES_MOTOR_RAD",
    "SWEEP_BACKENDS",
    "KERNEL_STEP_S",
    "HarmonicFit",
    "extract_harmonic",
    "SineExperimentConfig",
    "measurement_window",
    "SinePoint",
    "build_sine_experiment",
    "kernel_sine_config",
    "run_prototype_sine_point",
    "IdentificationResult",
    "identify_prototype",
    "identify_lti",
]

#: 20 log-spaced frequencies over 0.1-30 rad/s (sec. 7.1's fitting band).
DEFAULT_FREQUENCIES_RAD_S = tuple(float(w) for w in np.logspace(-1.0, math.log10(30.0), 20))
#: Trunk set-point amplitudes [motor rad] (``docs/identification.md``, "Amplitudes").
DEFAULT_AMPLITUDES_MOTOR_RAD = (20.0, 50.0, 100.0)
#: ``SineExperimentConfig.backend`` values: the compiled loop or the Drake diagram.
SWEEP_BACKENDS = ("kernel", "drake")
#: The kernel's one step per inner-loop sample [s].
KERNEL_STEP_S = SlidingModeGains().sample_period_s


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


def extract_harmonic(
    t,
    y,
    frequency_rad_s: float,
    *,
    t_start: float,
    n_periods: int | None = None,
    n_harmonics: int = 5,
) -> HarmonicFit:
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
        raise ValueError(
            f"extract_harmonic: {available:.3g} periods after t_start = {t_start} "
            f"s, {n_periods or 1} needed"
        )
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
    # Normal equations: over whole periods the basis is nearly orthogonal (Gram matrix close
    # to diag(n, n/2, ..., n/2), condition number about 2), so they lose nothing against an
    # SVD least-squares, which costs several times more through a multithreaded BLAS on a
    # loaded machine.  einsum keeps the products off the BLAS threads.
    gram = np.einsum("ki,kj->ij", X, X)
    coef = np.linalg.solve(gram, np.einsum("ki,k->i", X, yy))
    fit = X @ coef
    phasors = [complex(coef[2 * k - 1], coef[2 * k]) for k in range(1, n_harmonics + 1)]
    ac = yy - coef[0]
    ac_rms = float(np.sqrt(np.mean(ac**2)))
    residual_rms = float(np.sqrt(np.mean((yy - fit) ** 2)))
    frac = (abs(phasors[0]) ** 2 / 2) / ac_rms**2 if ac_rms > 0 else 0.0
    return HarmonicFit(
        frequency_rad_s=w,
        phasor=phasors[0],
        offset=float(coef[0]),
        harmonics=tuple(phasors[1:]),
        residual_rms=residual_rms,
        ac_rms=ac_rms,
        fundamental_fraction=float(min(frac, 1.0)),
        n_periods=int(n_periods),
        n_samples=int(tt.size),
    )


# ----------------------------------------------------------------- experiment config
@dataclass(frozen=True)
class SineExperimentConfig:
    """Settings of the sinusoidal identification experiment (sec. 7.1).

    Parameters
    ----------
    amplitudes_motor_rad : tuple of float
        Trunk set-point amplitudes A_i [motor rad] (at least one; the paper shows three).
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
        Drake backend: integrator name for ``ResetIntegratorFromFlags``
        (``"runge_kutta2"``), or ``"error_controlled"`` for the default RK3 with ``accuracy``.
        The kernel always steps RK3, one step per inner-loop sample.
    step_s : float
        Fixed step [s] (0.9 ms: one step per inner-loop sample; the kernel's only step).
    accuracy : float
        Target accuracy when ``integrator == "error_controlled"`` (Drake backend).
    ankle_motor_rad, trunk_centre_motor_rad : float
        Operating point [motor rad].
    prototype, sensors : optional
        :class:`~biped_zmp.model.params.PrototypeParams` and
        :class:`~biped_zmp.model.sensors.ForceSensorParams` (defaults if None).
    backend : str
        ``"kernel"`` (default): the compiled closed loop
        (:mod:`biped_zmp.simulation.kernel`); ``"drake"``: the Drake diagram of
        :func:`build_sine_experiment`.  :data:`SWEEP_BACKENDS`.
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
    backend: str = "kernel"

    def __post_init__(self):
        check_choice("SineExperimentConfig.backend", self.backend, SWEEP_BACKENDS)
        amps = tuple(float(a) for a in self.amplitudes_motor_rad)
        freqs = tuple(float(w) for w in self.frequencies_rad_s)
        if not amps or not all(math.isfinite(a) and a > 0 for a in amps):
            raise ValueError(
                f"amplitudes_motor_rad = {self.amplitudes_motor_rad!r} is outside "
                "the allowed range: one or more finite amplitudes > 0"
            )
        if (
            not freqs
            or not all(math.isfinite(w) and w > 0 for w in freqs)
            or any(b <= a for a, b in zip(freqs, freqs[1:]))
        ):
            raise ValueError(
                f"frequencies_rad_s = {self.frequencies_rad_s!r} is outside the "
                "allowed range: finite, > 0, strictly increasing"
            )
        for name in (
            "settle_time_s",
            "min_measure_time_s",
            "step_s",
            "max_log_period_s",
            "accuracy",
        ):
            check_positive(f"SineExperimentConfig.{name}", getattr(self, name))
        if self.min_periods < 1 or self.n_harmonics < 1 or self.samples_per_period < 8:
            raise ValueError(
                "SineExperimentConfig: min_periods >= 1, n_harmonics >= 1, samples_per_period >= 8"
            )
        if self.backend == "kernel" and abs(self.step_s - KERNEL_STEP_S) > 1e-15:
            fail(
                "SineExperimentConfig.step_s",
                f"{KERNEL_STEP_S} s (one step per inner-loop sample) on the kernel backend; "
                "backend='drake' for another step",
                self.step_s,
            )
        object.__setattr__(self, "amplitudes_motor_rad", amps)
        object.__setattr__(self, "frequencies_rad_s", freqs)

    @property
    def integration(self) -> str:
        """How a point is integrated, in words (recorded with the results)."""
        if self.backend == "kernel":
            return f"kernel: fixed-step RK3, h = {self.step_s * 1e3:g} ms (one step per sample)"
        if self.integrator == "error_controlled":
            return f"drake: error-controlled RK3, accuracy {self.accuracy:g}"
        return f"drake: fixed-step {self.integrator}, h = {self.step_s * 1e3:g} ms"

    def cache_key(self, amplitude: float, frequency: float) -> str:
        """Hash of everything that changes one point's result."""
        d = dataclasses.asdict(self)
        d.pop("amplitudes_motor_rad")
        d.pop("frequencies_rad_s")
        d["prototype"] = repr(self.prototype)
        d["sensors"] = repr(self.sensors)
        d["point"] = (float(amplitude), float(frequency))
        return hashlib.sha1(json.dumps(d, sort_keys=True, default=str).encode()).hexdigest()[:16]


def measurement_window(
    frequency_rad_s: float, config: SineExperimentConfig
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
    ankle: HarmonicFit | None = None  # measured ankle motor angle (held at its centre)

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

        return {
            "amplitude_motor_rad": self.amplitude_motor_rad,
            "frequency_rad_s": self.frequency_rad_s,
            "reference": hf(self.reference),
            "motor": hf(self.motor),
            "zmp": hf(self.zmp),
            "wall_s": self.wall_s,
            "simulated_s": self.simulated_s,
            "trace": self.trace,
            "ankle": hf(self.ankle) if self.ankle is not None else None,
        }

    @classmethod
    def from_json(cls, d: dict) -> SinePoint:
        def hf(x):
            x = dict(x)
            x["phasor"] = complex(*x["phasor"])
            x["harmonics"] = tuple(complex(*c) for c in x["harmonics"])
            return HarmonicFit(**x)

        return cls(
            d["amplitude_motor_rad"],
            d["frequency_rad_s"],
            hf(d["reference"]),
            hf(d["motor"]),
            hf(d["zmp"]),
            d["wall_s"],
            d["simulated_s"],
            d.get("trace", {}),
            hf(d["ankle"]) if d.get("ankle") else None,
        )


def build_sine_experiment(
    amplitude_motor_rad: float,
    frequency_rad_s: float,
    config: SineExperimentConfig,
    log_period_s: float,
):
    """Plant + estimator + sliding-mode inner loop + sinusoidal trunk set point."""
    b = DiagramBuilder()
    proto = add_prototype(
        b,
        config.prototype,
        config.sensors,
        ankle_motor_rad=config.ankle_motor_rad,
        trunk_motor_rad=config.trunk_centre_motor_rad,
    )
    plant, est = proto.plant, proto.estimator
    smc = b.AddNamedSystem("sliding_mode_controller", SlidingModeController())
    ref = add_sinusoidal_motor_reference(
        b,
        centre_rad=(config.ankle_motor_rad, config.trunk_centre_motor_rad),
        amplitude_rad=(0.0, float(amplitude_motor_rad)),
        frequency_rad_per_s=(float(frequency_rad_s), float(frequency_rad_s)),
    )
    b.Connect(ref, smc.GetInputPort("motor_reference"))
    b.Connect(plant.GetOutputPort("motor_state"), smc.GetInputPort("motor_state"))
    b.Connect(smc.GetOutputPort("motor_voltage_V"), plant.get_motor_voltage_input_port())
    fix_unused_inputs_to_zero(b, proto)
    logs = {
        "zmp": LogVectorOutput(est.GetOutputPort("zmp"), b, log_period_s),
        "motor_state": LogVectorOutput(plant.GetOutputPort("motor_state"), b, log_period_s),
        "reference": LogVectorOutput(ref, b, log_period_s),
        "command": LogVectorOutput(smc.GetOutputPort("motor_voltage_V"), b, log_period_s),
    }
    diagram = b.Build()
    diagram.set_name("trunk_sine_identification")
    return diagram, plant, proto.rest.plant_state, logs


def _simulate(diagram, plant, x0, config: SineExperimentConfig, t_end: float):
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


def kernel_sine_config(config: SineExperimentConfig, log_period_s: float) -> CascadeConfig:
    """The cascade of the experiment for the kernel: outer loop off, both motors held at the
    operating point by the sliding-mode loop (the trunk set point is the kernel's
    ``trunk_excitation``), no tipping stop (as the Drake experiment, which has no monitor)."""
    return CascadeConfig(
        prototype=PrototypeParams() if config.prototype is None else config.prototype,
        sensors=config.sensors,
        closed_loop=False,
        initial_ankle_motor_rad=config.ankle_motor_rad,
        initial_trunk_motor_rad=config.trunk_centre_motor_rad,
        log_period_s=log_period_s,
        tipping=False,
    )


# kernel_inputs of the last configuration (the resting point and the outer loop, built once
# per process and shared by the points of a sweep).
_KERNEL_INPUTS: dict = {}


def _kernel_inputs(config: SineExperimentConfig) -> dict:
    key = repr((config.prototype, config.sensors, config.ankle_motor_rad))
    key += repr(config.trunk_centre_motor_rad)
    if key not in _KERNEL_INPUTS:
        _KERNEL_INPUTS.clear()
        _KERNEL_INPUTS[key] = kernel_inputs(kernel_sine_config(config, config.step_s))
    return _KERNEL_INPUTS[key]


def _run_kernel_point(amplitude: float, w: float, config: SineExperimentConfig, log_period, t_end):
    inputs = _kernel_inputs(config)
    log = run_kernel(inputs, t_end, log_period, trunk_excitation=(amplitude, w))
    if not log.outcome.completed:
        raise RuntimeError(
            f"sine point A = {amplitude:g} motor rad, w = {w:g} rad/s: {log.outcome.reason}"
        )
    x = log["state"]
    return log.t, log.zmp, x[0], x[1], log.trunk_reference[0], log["motor_voltage_V"][1]


def _run_drake_point(amplitude: float, w: float, config: SineExperimentConfig, log_period, t_end):
    diagram, plant, x0, logs = build_sine_experiment(amplitude, w, config, log_period)
    sim = _simulate(diagram, plant, x0, config, t_end)
    ctx = sim.get_context()
    zl = logs["zmp"].FindLog(ctx)
    motor = logs["motor_state"].FindLog(ctx).data()
    return (
        zl.sample_times(),
        zl.data()[0],
        motor[0],
        motor[1],
        logs["reference"].FindLog(ctx).data()[1],
        logs["command"].FindLog(ctx).data()[1],
    )


def run_prototype_sine_point(
    amplitude_motor_rad: float, frequency_rad_s: float, config: SineExperimentConfig | None = None
) -> SinePoint:
    """Run one sinusoidal experiment on the nonlinear prototype (on ``config.backend``) and
    extract the response."""
    config = SineExperimentConfig() if config is None else config
    w = float(frequency_rad_s)
    period = 2 * math.pi / w
    log_period = _log_period(period, config)
    t0, n, t_end = measurement_window(w, config)
    run = _run_kernel_point if config.backend == "kernel" else _run_drake_point
    start = time.perf_counter()
    t, z, gamma1, gamma2, r2, u2 = run(
        float(amplitude_motor_rad), w, config, log_period, t_end + 2 * log_period
    )
    wall = time.perf_counter() - start
    kw = dict(t_start=t0, n_periods=n, n_harmonics=config.n_harmonics)
    ref = extract_harmonic(t, r2, w, **kw)
    mot = extract_harmonic(t, gamma2, w, **kw)
    zmp = extract_harmonic(t, z, w, **kw)
    ankle = extract_harmonic(t, gamma1, w, **kw)
    trace_t1 = t0 + min(n, 3) * period
    trace = _decimate_trace(
        t,
        {"zmp": z, "trunk_motor": gamma2, "trunk_motor_reference": r2, "trunk_command_V": u2},
        t0,
        trace_t1,
    )
    trace["zmp_fit"] = (
        zmp.offset + np.imag(zmp.phasor * np.exp(1j * w * np.asarray(trace["t"])))
    ).tolist()
    return SinePoint(float(amplitude_motor_rad), w, ref, mot, zmp, wall, float(t_end), trace, ankle)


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
        Per-point quality indices (``docs/identification.md``).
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
        np.savez(
            path,
            omega=self.omega,
            amplitudes=np.array(self.amplitudes),
            g_ref=self.response_array("families"),
            g_motor=self.response_array("families_motor"),
            servo=self.response_array("servo"),
            fundamental_fraction=self.fundamental_fraction,
            residual_fraction=self.residual_fraction,
            wall_s=self.wall_s,
            total_wall_s=self.total_wall_s,
        )

    @classmethod
    def load_npz(cls, path) -> IdentificationResult:
        d = np.load(path)
        return cls.from_arrays(
            d["omega"],
            tuple(float(a) for a in d["amplitudes"]),
            d["g_ref"],
            d["g_motor"],
            d["servo"],
            d["fundamental_fraction"],
            d["residual_fraction"],
            d["wall_s"],
            float(d["total_wall_s"]),
        )

    @classmethod
    def from_arrays(
        cls,
        omega,
        amplitudes,
        g_ref,
        g_motor,
        servo,
        fundamental_fraction,
        residual_fraction,
        wall_s,
        total_wall_s=0.0,
        points=(),
    ):
        omega = np.asarray(omega, float)
        fam = {a: make_frd(g_ref[i], omega, name=f"G_A{a:g}") for i, a in enumerate(amplitudes)}
        famm = {
            a: make_frd(g_motor[i], omega, name=f"G_motor_A{a:g}") for i, a in enumerate(amplitudes)
        }
        sv = {
            a: make_frd(
                servo[i],
                omega,
                inputs="trunk_motor_reference",
                outputs="trunk_motor_angle",
                name=f"servo_A{a:g}",
            )
            for i, a in enumerate(amplitudes)
        }
        return cls(
            omega,
            tuple(amplitudes),
            fam,
            famm,
            sv,
            np.asarray(fundamental_fraction),
            np.asarray(residual_fraction),
            np.asarray(wall_s),
            float(total_wall_s),
            list(points),
        )


def _point_file(cache_dir: Path, amplitude: float, frequency: float) -> Path:
    return cache_dir / f"point_A{amplitude:g}_w{frequency:.6g}.json"


def identify_prototype(
    config: SineExperimentConfig | None = None,
    *,
    cache_dir=None,
    max_workers: int | None = None,
    progress: Callable[[str], None] | None = None,
) -> IdentificationResult:
    """The sec. 7.1 experiment on the nonlinear prototype, every (A_i, w_k) point.

    Parameters
    ----------
    config : SineExperimentConfig, optional
    cache_dir : path, optional
        One JSON file per finished point; points already there (same settings) are loaded
        instead of run.
    max_workers : int, optional
        Processes (default ``os.cpu_count()``); 1 runs in this process.
    progress : callable or Progress, optional
        Called with a one-line message per finished point; a
        :class:`~biped_zmp.util.progress.Progress` also counts the cached points (``skip``)
        and advances one step per finished point.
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
    report = progress
    if isinstance(progress, Progress):
        progress.skip(len(done))  # cached points: in the count, not in the ETA's rate

        def report(message: str) -> None:
            progress.advance(1, message)

    def finish(a, w, d):
        pt = SinePoint.from_json(d)
        done[(a, w)] = (pt, False)
        if cache is not None:
            tmp = _point_file(cache, a, w).with_suffix(".tmp")
            tmp.write_text(json.dumps({"key": config.cache_key(a, w), "point": d}))
            os.replace(tmp, _point_file(cache, a, w))
        if report is not None:
            g = pt.g_ref
            report(
                f"A = {a:g} motor rad, w = {w:.4g} rad/s: |G| = {20 * math.log10(abs(g)):.2f}"
                f" dB, angle {math.degrees(math.atan2(g.imag, g.real)):.1f} deg, fundamental "
                f"fraction {pt.zmp.fundamental_fraction:.4f} ({pt.wall_s:.1f} s wall, "
                f"{len(done)}/{len(amps) * len(freqs)})"
            )

    workers = (os.cpu_count() or 1) if max_workers is None else int(max_workers)
    if todo and config.backend == "kernel":
        # Compiled (or loaded) once here: forked workers inherit it, spawned ones load the
        # cache this wrote instead of each compiling.
        compile_kernel()
        _kernel_inputs(config)
    if todo:
        if workers <= 1 or len(todo) == 1:
            for a, w in todo:
                finish(a, w, _point_worker((a, w, config)))
        else:
            import multiprocessing as mp  # lazy: only a parallel sweep needs it

            # "fork" where available: workers need no ``if __name__ == "__main__"`` guard in
            # the calling script, and nothing here runs threads before the fork.
            method = "fork" if "fork" in mp.get_all_start_methods() else "spawn"
            with ProcessPoolExecutor(
                max_workers=min(workers, len(todo)), mp_context=mp.get_context(method)
            ) as pool:
                futures = {pool.submit(_point_worker, (a, w, config)): (a, w) for a, w in todo}
                for fut in as_completed(futures):
                    a, w = futures[fut]
                    finish(a, w, fut.result())
    total = time.perf_counter() - start
    shape = (len(amps), len(freqs))
    g_ref, g_mot, sv = (np.zeros(shape, complex) for _ in range(3))
    ff, rf, wall = (np.zeros(shape) for _ in range(3))
    points = []
    for i, a in enumerate(amps):
        for k, w in enumerate(freqs):
            pt, cached = done[(a, w)]
            points.append(pt)
            g_ref[i, k], g_mot[i, k], sv[i, k] = pt.g_ref, pt.g_motor, pt.servo
            ff[i, k] = pt.zmp.fundamental_fraction
            rf[i, k] = pt.zmp.residual_fraction
            wall[i, k] = 0.0 if cached else pt.wall_s
    return IdentificationResult.from_arrays(
        np.array(freqs), amps, g_ref, g_mot, sv, ff, rf, wall, total, points
    )


def identify_lti(
    sys,
    amplitudes: Sequence[float] = (1.0,),
    frequencies_rad_s: Sequence[float] = DEFAULT_FREQUENCIES_RAD_S,
    *,
    settle_time_s: float = 4.0,
    min_measure_time_s: float = 4.0,
    samples_per_period: int = 200,
    max_sample_period_s: float = 0.005,
    n_harmonics: int = 5,
    output_noise_std: float = 0.0,
    seed: int = 0,
) -> IdentificationResult:
    """The same experiment and extractor on a linear python-control system (``forced_response``).

    Used to check the extractor against a known frequency response
    (``tests/test_identification.py``).
    """
    sys = ct.ss(sys)
    if sys.ninputs != 1 or sys.noutputs != 1:
        raise ValueError("identify_lti: SISO system required")
    cfg = SineExperimentConfig(
        amplitudes_motor_rad=tuple(amplitudes),
        frequencies_rad_s=tuple(frequencies_rad_s),
        settle_time_s=settle_time_s,
        min_measure_time_s=min_measure_time_s,
        samples_per_period=samples_per_period,
        n_harmonics=n_harmonics,
    )
    rng = np.random.default_rng(seed)
    shape = (len(cfg.amplitudes_motor_rad), len(cfg.frequencies_rad_s))
    g = np.zeros(shape, complex)
    ff, rf = np.zeros(shape), np.zeros(shape)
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
    return IdentificationResult.from_arrays(
        np.array(cfg.frequencies_rad_s),
        cfg.amplitudes_motor_rad,
        g,
        g,
        ones,
        ff,
        rf,
        np.zeros(shape),
        total,
    )
