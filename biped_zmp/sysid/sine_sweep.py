"""The sine-sweep identification experiment on the nonlinear prototype (Caballero et al. 2004,
sec. 7.1, Figs. 13-14).

Sinusoidal trunk set points of several amplitudes, the ZMP measured, and the complex
response at the excitation frequency per point (:mod:`biped_zmp.sysid.sine_point`,
:mod:`biped_zmp.sysid.harmonic`): the families G_Ai(jw) of :class:`IdentificationResult`.
Points run on the compiled loop or the Drake diagram, in parallel processes, and are cached
one JSON file per point. :func:`identify_lti` runs the same experiment on a linear system.
The experiment, its integration settings and the amplitudes: ``docs/identification.md``.
"""

from __future__ import annotations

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

from biped_zmp.design.frd import frd_response, make_frd
from biped_zmp.simulation.kernel import compile_kernel
from biped_zmp.sysid.harmonic import HarmonicFit, extract_harmonic
from biped_zmp.sysid.sine_point import (
    DEFAULT_AMPLITUDES_MOTOR_RAD,
    DEFAULT_FREQUENCIES_RAD_S,
    KERNEL_STEP_S,
    SWEEP_BACKENDS,
    SineExperimentConfig,
    SinePoint,
    _kernel_inputs,
    _point_worker,
    build_sine_experiment,
    kernel_sine_config,
    measurement_window,
    run_prototype_sine_point,
)
from biped_zmp.util.processes import worker_context
from biped_zmp.util.progress import Progress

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
        # Compiled (or loaded) once here: the workers load numba's cache this wrote instead
        # of each compiling.
        compile_kernel()
        _kernel_inputs(config)
    if todo:
        if workers <= 1 or len(todo) == 1:
            for a, w in todo:
                finish(a, w, _point_worker((a, w, config)))
        else:
            # Fresh workers, not forks of this process (which may run Drake's or numba's
            # threads): a calling script needs an ``if __name__ == "__main__"`` guard.
            with ProcessPoolExecutor(
                max_workers=min(workers, len(todo)),
                mp_context=worker_context((_point_worker.__module__,)),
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
