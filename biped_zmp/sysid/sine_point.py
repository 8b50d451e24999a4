"""One point of the sine-sweep identification (Caballero et al. 2004, sec. 7.1): the
experiment's settings (:class:`SineExperimentConfig`), the sinusoidal trunk set point on the
nonlinear prototype, run on the compiled kernel or the Drake diagram
(:func:`run_prototype_sine_point`), and its harmonic responses (:class:`SinePoint`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from biped_zmp.controllers.inner_loop import (
    SlidingModeController,
    SlidingModeGains,
    add_sinusoidal_motor_reference,
)
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.prototype import add_prototype, fix_unused_inputs_to_zero
from biped_zmp.simulation.cascade import CascadeConfig
from biped_zmp.simulation.kernel import kernel_inputs, run_kernel
from biped_zmp.sysid.harmonic import HarmonicFit, extract_harmonic
from biped_zmp.util.validation import check_choice, check_positive, fail

__all__ = [
    "DEFAULT_FREQUENCIES_RAD_S",
    "DEFAULT_AMPLITUDES_MOTOR_RAD",
    "SWEEP_BACKENDS",
    "KERNEL_STEP_S",
    "SineExperimentConfig",
    "measurement_window",
    "SinePoint",
    "build_sine_experiment",
    "kernel_sine_config",
    "run_prototype_sine_point",
]

#: 20 log-spaced frequencies over 0.1-30 rad/s (sec. 7.1's fitting band).
DEFAULT_FREQUENCIES_RAD_S = tuple(float(w) for w in np.logspace(-1.0, math.log10(30.0), 20))
#: Trunk set-point amplitudes [motor rad] (``docs/identification.md``, "Amplitudes").
DEFAULT_AMPLITUDES_MOTOR_RAD = (20.0, 50.0, 100.0)
#: ``SineExperimentConfig.backend`` values: the compiled loop or the Drake diagram.
SWEEP_BACKENDS = ("kernel", "drake")
#: The kernel's one step per inner-loop sample [s].
KERNEL_STEP_S = SlidingModeGains().sample_period_s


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
