"""Batched fast path: many independent copies of the cascade advanced together with numpy.

The Drake diagram (:mod:`biped_zmp.simulation.cascade`) is the reference and the readable source of
truth, and this path calls the same model functions:

* the plant's :func:`biped_zmp.model.plant.evaluate_prototype`;
* the SMART kinematics :meth:`~biped_zmp.model.smart.SmartLinkage.joint_angle_derivatives`;
* the sliding-mode law :meth:`SlidingModeController.control`;
* the outer-loop law of :class:`ZmpHinfController`
  (:func:`biped_zmp.controllers.outer_loop_law.outer_loop_law`, compiled over the copies).

Each of these runs on float arrays with one entry per copy. Only the stepping is re-written:

* the same fixed-step third-order Runge-Kutta as the default Drake path, with one step per
  0.9 ms sample;
* zero-order holds and discrete updates at each sample instant, in Drake's order (every
  update reads the pre-update state);
* the same estimator filter.

``tests/test_batch.py`` checks a batch of one against the Drake diagram on the same
scenario.  :func:`simulate_batch` runs the copies on the compiled loop
(:mod:`biped_zmp.simulation.kernel`) by default, or on this path.  The copies may differ in every prototype parameter, the SMART geometry
included, and in their disturbances.  They share the controller, the sensor filter and the
sample period.
"""

from __future__ import annotations

import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from biped_zmp.controllers.outer_loop_law import outer_loop_law
from biped_zmp.model.disturbances import AnkleReferenceSource, FootLoadSource, PlatformMotionSource
from biped_zmp.model.plant import PrototypeScalars, evaluate_prototype
from biped_zmp.model.prototype import resting_point
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram
from biped_zmp.simulation.kernel import (
    KERNEL_SIGNALS,
    compile_kernel,
    kernel_inputs,
    regulator_key,
    run_kernels,
)
from biped_zmp.simulation.kernel_outer import outer_loop_copies
from biped_zmp.util.validation import check_choice, fail

__all__ = [
    "LOG_SIGNALS",
    "SCALAR_MAX_COPIES",
    "BATCH_BACKENDS",
    "BatchLog",
    "BatchCascade",
    "simulate_batch",
]


def _linkage_batch(linkages) -> SmartLinkage:
    """A SmartLinkage whose kinematic constants are arrays over the copies."""
    batch = object.__new__(SmartLinkage)
    for name in ("_a", "_b", "_c", "_d", "_sig", "_s", "_phi_c", "_gc", "_N"):
        setattr(batch, name, np.array([getattr(lk, name) for lk in linkages], dtype=float))
    batch._umid = (
        np.array([lk._umid[0] for lk in linkages]),
        np.array([lk._umid[1] for lk in linkages]),
    )
    return batch


def _per_copy(values):
    """One number per copy as an array, or a Python float when every copy has the same
    (numpy then multiplies by a scalar, and products of shared constants stay scalar)."""
    arr = np.array(values, dtype=float)
    if arr.size and np.all(arr == arr[0]):
        return float(arr[0])
    return arr


def _constants_batch(constants: list) -> PrototypeScalars:
    """Stack per-copy :class:`PrototypeScalars` into one whose numbers are arrays (or floats when
    shared by every copy)."""
    out = object.__new__(PrototypeScalars)
    first = constants[0]
    for name, value in vars(first).items():
        if name == "params":
            out.params = [k.params for k in constants]
        elif name == "linkages":
            out.linkages = tuple(
                _linkage_batch([k.linkages[i] for k in constants]) for i in range(2)
            )
        elif isinstance(value, (tuple, list)):
            out.__dict__[name] = type(value)(
                _per_copy([getattr(k, name)[i] for k in constants]) for i in range(len(value))
            )
        else:
            out.__dict__[name] = _per_copy([getattr(k, name) for k in constants])
    # evaluate_prototype's hook: both joints in one vectorised call (half the numpy calls).
    out.linkage_pair = _linkage_pair(constants)
    return out


def _linkage_pair(constants: list):
    """Both joints' SMART kinematics as one batch of 2 n linkages, evaluated in one call."""
    n = len(constants)
    both = _linkage_batch([k.linkages[0] for k in constants] + [k.linkages[1] for k in constants])

    def pair(gamma1, gamma2):
        q, dq, _ = both.joint_angle_derivatives(np.concatenate((gamma1, gamma2)))
        return (q[:n], q[n:]), (dq[:n], dq[n:])

    return pair


#: The signals a batch logs (``BatchCascade.simulate(log_signals=...)`` picks some).
LOG_SIGNALS = (
    "zmp",
    "true_zmp",
    "state",
    "motor_voltage_V",
    "sliding_variables",
    "trunk_motor_reference",
    "active_regulator",
    "contact_valid",
)

#: Up to this many copies ``BatchCascade.simulate(mode="auto")`` runs them one at a time in
#: Python floats: about 60 us per copy and sample against about 0.75 ms per sample for numpy
#: (pydrake 1.51, numpy 2, 2-core machine; numpy's per-call overhead dominates small batches).
SCALAR_MAX_COPIES = 8


@dataclass
class BatchLog:
    """Logged signals of a batch: arrays of shape (copies, components, samples) on the time
    grid ``t``.  On the kernel ``outcomes`` holds each copy's
    :class:`~biped_zmp.simulation.monitors.RunOutcome`; a copy that stopped (tipping, a
    non-finite value) has NaN after its stop sample."""

    t: np.ndarray
    signals: dict
    outcomes: list | None = None

    def __getitem__(self, name):
        return self.signals[name]


class BatchCascade:
    """N copies of the cascade described by ``configs``.

    Parameters
    ----------
    configs : list of CascadeConfig
        One per copy.  The prototypes, initial motor angles, ZMP references and disturbances
        may differ.  The controller (regulators, gains, outer-loop parameters), the sensor
        parameters, the closed/open-loop flag and the log period must be the same.  Sensor
        noise is not supported here: use the Drake path.
    """

    def __init__(self, configs, trunk_excitation=None):
        """``trunk_excitation``: optional ``(amplitudes_rad, frequencies_rad_per_s)`` arrays
        (one per copy) that replace the trunk set point by ``centre + A sin(w t)`` (outer
        loop off): the identification experiment of section 7.1."""
        configs = list(configs)
        if not configs:
            raise ValueError("configs must hold at least one CascadeConfig")
        for c in configs:
            if not isinstance(c, CascadeConfig):
                raise ValueError("configs must hold CascadeConfig items")
            if c.force_noise_std_N > 0:
                raise ValueError(
                    "CascadeConfig.force_noise_std_N must be 0 on the batched "
                    "path (allowed range: 0); use the Drake diagram for noise"
                )
        head = configs[0]
        for c in configs[1:]:
            for name in ("closed_loop", "log_period_s", "inner_loop", "outer_loop", "sensors"):
                if getattr(c, name) is not getattr(head, name) and getattr(c, name) != getattr(
                    head, name
                ):
                    raise ValueError(
                        f"CascadeConfig.{name} must be the same for every copy of a batch"
                    )
            # Regulators by their numbers: equal objects built per copy are the same one.
            for name in ("regulator_centre", "regulator_end"):
                if regulator_key(getattr(c, name)) != regulator_key(getattr(head, name)):
                    raise ValueError(
                        f"CascadeConfig.{name} must be the same for every copy of a batch"
                    )
            keys = [tuple(regulator_key(r) for r in x.regulators or ()) for x in (c, head)]
            if keys[0] != keys[1] or (c.regulators is None) != (head.regulators is None):
                raise ValueError(
                    "CascadeConfig.regulators must be the same for every copy of a batch"
                )
        self.configs = configs
        self.n = n = len(configs)
        # One Drake diagram supplies the shared controller and sensor systems exactly as the
        # reference path constructs them; per copy only the initial state and the sources.
        head_cd = build_cascade_diagram(head)
        # Each copy starts at rest, as add_prototype starts the diagram.
        rests = [
            resting_point(c.prototype, c.initial_ankle_motor_rad, c.initial_trunk_motor_rad)
            for c in configs
        ]
        initial = [r.plant_state for r in rests]
        # Copies with the same disturbances share one evaluation of the sources.
        keys, self._group = {}, np.empty(n, dtype=int)
        self._sources, self._source_contexts = [], []
        for i, (c, x0) in enumerate(zip(configs, initial)):
            key = repr(
                (
                    c.platform_profiles,
                    c.foot_loads,
                    c.ankle_amplitude_rad,
                    c.ankle_frequency_hz,
                    c.ankle_start_time_s,
                    x0[0],
                )
            )
            if key not in keys:
                keys[key] = len(keys)
                srcs = (
                    PlatformMotionSource(c.platform_profiles),
                    FootLoadSource(c.foot_loads),
                    AnkleReferenceSource(
                        x0[0], c.ankle_amplitude_rad, c.ankle_frequency_hz, c.ankle_start_time_s
                    ),
                )
                self._sources.append(srcs)
                self._source_contexts.append(tuple(s.CreateDefaultContext() for s in srcs))
            self._group[i] = keys[key]
        self._excitation = None
        if trunk_excitation is not None:
            amp, freq = (
                np.broadcast_to(np.asarray(v, dtype=float), (n,)) for v in trunk_excitation
            )
            if not (np.all(np.isfinite(amp)) and np.all(np.isfinite(freq)) and np.all(freq > 0)):
                raise ValueError(
                    "trunk_excitation is outside the allowed range: finite "
                    "amplitudes [motor rad] and frequencies > 0 rad/s"
                )
            self._excitation = (amp.copy(), freq.copy())
        self.smc = head_cd.inner_loop
        self.outer = head_cd.outer_loop
        self.T = head.inner_loop.sample_period_s
        self.K = _constants_batch([PrototypeScalars(c.prototype) for c in configs])
        self.x0 = np.stack(initial, axis=1)  # (8, n)
        est = head_cd.estimator
        self._fA, self._fB = est._A, est._B
        self._fn = est._n
        self.sensor_params = est.params
        self._hold_tau = est.params.hold_time_constant_s
        feet = [c.prototype.foot for c in configs]
        self._s_rear = _per_copy([f.rear_cell_position_m for f in feet])
        self._s_front = _per_copy([f.front_cell_position_m for f in feet])
        self._centre = _per_copy([f.centre_position_m for f in feet])
        self._half = _per_copy([0.5 * f.length_m for f in feet])
        self._zmp_ref = np.array([c.zmp_reference for c in configs])
        # Initial estimator state: steady filter on the static cell loads.
        cells0 = np.array([r.cell_forces_N for r in rests])  # (n, 2)
        # Per-copy float models for the scalar path: the constants and the estimator as the
        # Drake diagram builds them (sensor parameters on each copy's own foot by default).
        self._scalar_models = []
        for c, cells in zip(configs, cells0):
            sp = c.sensors or ForceSensorParams(foot=c.prototype.foot)
            self._scalar_models.append(
                (
                    PrototypeScalars(c.prototype),
                    ForceSensorZmpEstimator(
                        sp, initial_cell_forces_N=tuple(float(v) for v in cells)
                    ),
                )
            )
        steady = np.linalg.solve(self._fA, -self._fB)
        self.f0 = np.einsum("k,nc->nck", steady, cells0)  # (n, 2, filter order)
        zmp0, _ = self._zmp_from(self._calibrated(self.f0[:, :, 0].T), np.zeros(n))
        self.held0 = zmp0
        # The filter's companion form as Python floats, in the estimator's own order
        # (ForceSensorZmpEstimator.DoCalcTimeDerivatives): super-diagonal shift, last row.
        nf = self._fn
        self._f_super = np.array([self._fA[k, k + 1] for k in range(nf - 1)])[:, None]
        self._f_last = [float(v) for v in self._fA[-1, :]]
        self._f_blast = float(self._fB[-1])
        # Packed state (rows): plant x (8), rear-cell filter (nf), front-cell filter (nf),
        # held ZMP (1); columns are the copies.
        self._filtered_rows = slice(8, 8 + 2 * nf, nf)
        self.X0 = np.concatenate(
            [self.x0, self.f0[:, 0, :].T, self.f0[:, 1, :].T, self.held0[None, :]]
        )
        self._input_memo = {}
        p = self.outer.params
        self._closed = bool(p.zmp_loop_enabled)
        self._kff = float(p.k_ff)
        self._sign = float(p.error_sign)
        self._accel = p.acceleration_output == "backward_difference"
        self._law = self.outer.law_constants()
        self._nreg = int(self._law.n)
        self._gamma_t0 = np.array([x0[1] for x0 in initial])

    # ------------------------------------------------------------------- pieces
    def _calibrated(self, filtered):
        """Calibrated cell loads (rear, front) from the filtered ones, shape (2, copies)."""
        p = self.sensor_params
        return (
            p.cell_gains[0] * filtered[0] + p.cell_offsets_N[0],
            p.cell_gains[1] * filtered[1] + p.cell_offsets_N[1],
        )

    def _zmp_from(self, cells, held):
        total = cells[0] + cells[1]
        thr = self.sensor_params.min_normal_load_N
        valid = total > thr
        safe = np.where(valid, total, thr)
        s = (cells[0] * self._s_rear + cells[1] * self._s_front) / safe
        live = (s - self._centre) / self._half
        return np.where(valid, live, held), valid

    def _inputs(self, t):
        """Platform motion (3, n), foot loads (4, n), ankle reference (3, n) at time t.

        Memoised on t: an RK3 step asks for its start time at the sample update and again
        at its first stage."""
        hit = self._input_memo.get(t)
        if hit is not None:
            return hit
        groups = len(self._sources)
        plat, loads, ank = np.empty((3, groups)), np.empty((4, groups)), np.empty((3, groups))
        for i, (srcs, ctxs) in enumerate(zip(self._sources, self._source_contexts)):
            for src, ctx, dst in zip(srcs, ctxs, (plat, loads, ank)):
                ctx.SetTime(t)
                dst[:, i] = src.get_output_port().Eval(ctx)
        if groups == 1:
            # Shared by every copy: Python floats, so the source-only arithmetic (platform
            # kinematics, the foot loads' terms) runs once on scalars, not once per copy.
            result = tuple(tuple(float(v) for v in a[:, 0]) for a in (plat, loads, ank))
        else:
            g = self._group
            result = plat[:, g], loads[:, g], ank[:, g]
        if len(self._input_memo) > 3:
            self._input_memo.clear()
        self._input_memo[t] = result
        return result

    def _excited_trunk(self, t):
        amp, w = self._excitation
        s, c = np.sin(w * t), np.cos(w * t)
        return np.stack([self._gamma_t0 + amp * s, amp * w * c, -amp * w * w * s])

    def _derivatives(self, X, u, t):
        """Time derivative of the packed state X (rows: plant, filters, held ZMP) and the
        plant's evaluate_prototype output."""
        plat, loads, _ = self._inputs(t)
        out = evaluate_prototype(self.K, X[:8], u, plat, loads)
        nf = self._fn
        dX = np.empty_like(X)
        dX[:8] = out["xdot"]
        # Estimator: the scaled companion filter of each cell (the same operations, in the
        # same order, as ForceSensorZmpEstimator), then the hold state.
        F = X[8 : 8 + 2 * nf].reshape(2, nf, -1)
        dF = dX[8 : 8 + 2 * nf].reshape(2, nf, -1)
        dF[:, :-1] = self._f_super * F[:, 1:]
        last = self._f_last
        acc = last[0] * F[:, 0]
        for k in range(1, nf):
            acc = acc + last[k] * F[:, k]
        dF[:, -1] = acc + self._f_blast * np.array(out["cells"])
        held = X[-1]
        zmp, _ = self._zmp_from(self._calibrated(X[self._filtered_rows]), held)
        dX[-1] = (zmp - held) / self._hold_tau
        return dX, out

    # ------------------------------------------------------------------- the run
    def simulate(self, duration_s: float, *, mode: str = "auto", log_signals=None) -> BatchLog:
        """Advance all copies for ``duration_s``; logs at the configs' log period.

        ``mode``: ``"vectorized"`` (numpy, one array entry per copy), ``"scalar"`` (one copy
        after another in Python floats) or ``"auto"`` (scalar for at most
        :data:`SCALAR_MAX_COPIES` copies, where numpy's per-call overhead dominates).
        ``log_signals``: names of the signals to log (default all of :data:`LOG_SIGNALS`).
        """
        if not (duration_s > 0 and math.isfinite(duration_s)):
            raise ValueError(f"duration_s = {duration_s!r} is outside the allowed range: > 0")
        if mode not in ("auto", "vectorized", "scalar"):
            raise ValueError(
                f"mode = {mode!r} is outside the allowed range: 'auto', 'vectorized' or 'scalar'"
            )
        names = LOG_SIGNALS if log_signals is None else tuple(log_signals)
        unknown = set(names) - set(LOG_SIGNALS)
        if unknown:
            raise ValueError(
                f"log_signals {sorted(unknown)} are outside the allowed range: "
                f"names from {LOG_SIGNALS}"
            )
        if mode == "scalar" or (mode == "auto" and self.n <= SCALAR_MAX_COPIES):
            return self._simulate_scalar(duration_s, names)
        T, n = self.T, self.n
        # End on the last sample instant <= duration_s (as Drake's logger does).
        steps = int(math.floor(duration_s / T + 1e-9))
        log_every = max(1, int(round(self.configs[0].log_period_s / T)))
        X = self.X0.copy()
        u = np.zeros((2, n))
        phi = np.zeros((2, n))
        # Outer-loop state: trunk reference (pos, speed, acc), active, regulator states.
        trunk = np.stack([self._gamma_t0, np.zeros(n), np.zeros(n)])
        active = np.array([self.outer._initial_active(g) for g in self._gamma_t0], dtype=float)
        xr = np.zeros((self._nreg, n))
        smc = self.smc
        logs = {k: [] for k in names}
        times = []
        filtered_rows = self._filtered_rows
        self._input_memo.clear()

        def record(t, out, zmp, valid):
            # The values before this instant's discrete update (Drake publishes first).
            times.append(t)
            values = {
                "zmp": lambda: zmp.copy(),
                "true_zmp": lambda: (
                    (out["moment_N_m"] / out["normal_N"] - self._centre) / self._half
                ),
                "state": lambda: X[:8].copy(),
                "motor_voltage_V": lambda: u.copy(),
                "sliding_variables": lambda: phi.copy(),
                "trunk_motor_reference": lambda: trunk.copy(),
                "active_regulator": lambda: active.copy(),
                "contact_valid": lambda: valid.astype(float),
            }
            for name in names:
                logs[name].append(values[name]())

        for k in range(steps + 1):
            t = k * T
            plat, loads, ank = self._inputs(t)
            zmp, valid = self._zmp_from(self._calibrated(X[filtered_rows]), X[-1])
            log_now = k % log_every == 0
            if k == steps:
                if log_now:
                    record(t, evaluate_prototype(self.K, X[:8], u, plat, loads), zmp, valid)
                break
            # Discrete updates at t, all from the pre-update values (Drake's semantics).
            reference = (ank[0], trunk[0], ank[1], trunk[1], ank[2], trunk[2])
            motor_state = (X[0], X[1], X[4], X[5])
            u1, u2, p1, p2 = smc.control(reference, motor_state)
            error = self._sign * (self._zmp_ref - zmp)
            if self._excitation is not None:
                trunk_new, active_new, xr_new = self._excited_trunk(t), active, xr
            elif self._closed:
                trunk_new, active_new, xr_new = self._outer_update(
                    trunk, active, xr, error, ank[1], t
                )
            else:
                trunk_new, active_new, xr_new = trunk, active, xr
            u_new = np.stack([u1, u2])
            # One RK3 step (Drake's RungeKutta3Integrator tableau) with u held.  The first
            # stage is at (x, t): its load cells and true ZMP (which do not depend on u) are
            # the logged ones.
            k1, out = self._derivatives(X, u_new, t)
            if log_now:
                record(t, out, zmp, valid)
            u, phi = u_new, np.stack([p1, p2])
            trunk, active, xr = trunk_new, active_new, xr_new
            k2, _ = self._derivatives(X + 0.5 * T * k1, u, t + 0.5 * T)
            k3, _ = self._derivatives(X + T * (2 * k2 - k1), u, t + T)
            X = X + T / 6 * (k1 + 4 * k2 + k3)
        signals = {}
        for name, values in logs.items():
            arr = np.array(values)  # (samples, ...) -> (copies, components, samples)
            if arr.ndim == 2:
                signals[name] = arr.T[:, None, :]
            else:
                signals[name] = np.moveaxis(arr, 0, -1).swapaxes(0, 1)
        return BatchLog(t=np.array(times), signals=signals)

    def _outer_update(self, trunk, active, xr, e, ankle_speed, t):
        """:func:`~biped_zmp.controllers.outer_loop_law.outer_loop_law` at time ``t``: on
        every copy (arrays, compiled) or on one copy's Python floats (``xr`` then a 1-D
        array)."""
        ff = self._kff * ankle_speed
        if isinstance(e, np.ndarray):
            n = e.shape[0]
            trunk_new, active_new, xr_new = np.empty((3, n)), np.empty(n), np.empty_like(xr)
            outer_loop_copies(
                self._law,
                t,
                self._accel,
                np.ascontiguousarray(trunk, dtype=float),
                np.ascontiguousarray(active, dtype=float),
                np.ascontiguousarray(np.broadcast_to(ff, (n,)), dtype=float),
                np.ascontiguousarray(e, dtype=float),
                xr,
                trunk_new,
                active_new,
                xr_new,
            )
            return trunk_new, active_new, xr_new
        x_next = np.empty_like(xr)
        g, s, a = outer_loop_law(self._law, t, trunk[0], trunk[1], int(active), ff, e, xr, x_next)
        acc = (s - trunk[1]) / self.T if self._accel else 0.0
        return (g, s, acc), float(a), x_next

    # ------------------------------------------------------- one copy at a time, in floats
    def _source_table(self, group, steps):
        """The group's source values at every time an RK3 step asks for: ``table[k]`` holds
        (platform, loads, ankle) at k T, k T + T/2 and k T + T, as tuples of floats."""
        # Each source's value_at skips a Drake context per evaluation.
        sources = [src.value_at for src in self._sources[group]]

        def at(t):
            return tuple(tuple(float(v) for v in value_at(t)) for value_at in sources)

        T, table, last = self.T, [], None
        for k in range(steps + 1):
            t = k * T
            start = last if (last is not None and last[0] == t) else (t, at(t))
            mid = at(t + 0.5 * T)
            end = (t + T, at(t + T))
            table.append((start[1], mid, end[1]))
            last = end
        return table

    def _simulate_scalar(self, duration_s: float, names=None) -> BatchLog:
        """:meth:`simulate` for one copy after another with Python floats (the Drake
        LeafSystems' float path), several times cheaper per copy than numpy on a few copies.
        Same model functions, same RK3, same update order."""
        T = self.T
        steps = int(math.floor(duration_s / T + 1e-9))
        log_every = max(1, int(round(self.configs[0].log_period_s / T)))
        smc = self.smc
        tables = {}
        names = LOG_SIGNALS if names is None else names
        per_copy = {k: [] for k in names}
        times = [k * T for k in range(0, steps + 1, log_every)]
        for i in range(self.n):
            group = int(self._group[i])
            if group not in tables:
                tables[group] = self._source_table(group, steps)
            table = tables[group]
            K, est = self._scalar_models[i]
            zmp_ref = float(self._zmp_ref[i])
            X = self.X0[:, i].tolist()
            u, phi = [0.0, 0.0], [0.0, 0.0]
            g0 = float(self._gamma_t0[i])
            trunk = (g0, 0.0, 0.0)
            active = float(self.outer._initial_active(g0))
            xr = np.zeros(self._nreg)
            excite = None
            if self._excitation is not None:
                excite = (float(self._excitation[0][i]), float(self._excitation[1][i]))
            logs = {k: [] for k in names}

            def deriv(X, u, sources, K=K, est=est):
                plat, loads, _ = sources
                out = evaluate_prototype(K, X[:8], u, plat, loads)
                dX = list(out["xdot"])
                dX.extend(est.state_derivatives(X[8:], out["cells"]))
                return dX, out

            for k in range(steps + 1):
                at_start, at_mid, at_end = table[k]
                ank = at_start[2]
                zmp, valid = est.zmp_and_validity(X[8:])
                log_now = k % log_every == 0
                if k == steps:
                    if log_now:
                        out = evaluate_prototype(K, X[:8], u, at_start[0], at_start[1])
                        _record(logs, names, out, X, zmp, valid, u, phi, trunk, active, est)
                    break
                reference = (ank[0], trunk[0], ank[1], trunk[1], ank[2], trunk[2])
                u1, u2, p1, p2 = smc.control(reference, (X[0], X[1], X[4], X[5]))
                error = self._sign * (zmp_ref - zmp)
                if excite is not None:
                    amp, w = excite
                    t = k * T
                    sw, cw = math.sin(w * t), math.cos(w * t)
                    trunk_new, active_new, xr_new = (
                        (g0 + amp * sw, amp * w * cw, -amp * w * w * sw),
                        active,
                        xr,
                    )
                elif self._closed:
                    trunk_new, active_new, xr_new = self._outer_update(
                        trunk, active, xr, error, ank[1], k * T
                    )
                else:
                    trunk_new, active_new, xr_new = trunk, active, xr
                u_new = [u1, u2]
                k1, out = deriv(X, u_new, at_start)
                if log_now:
                    _record(logs, names, out, X, zmp, valid, u, phi, trunk, active, est)
                u, phi = u_new, [p1, p2]
                trunk, active, xr = trunk_new, active_new, xr_new
                h = 0.5 * T
                k2, _ = deriv([a + h * b for a, b in zip(X, k1)], u, at_mid)
                k3, _ = deriv([a + T * (2 * b - c) for a, b, c in zip(X, k2, k1)], u, at_end)
                h = T / 6
                X = [a + h * (b + 4 * c + d) for a, b, c, d in zip(X, k1, k2, k3)]
            for name in names:
                per_copy[name].append(np.array(logs[name], dtype=float).T)
        signals = {}
        for name in names:
            arr = np.stack(per_copy[name])  # (copies, components, samples)
            signals[name] = arr
        return BatchLog(t=np.array(times), signals=signals)


def _record(logs, names, out, X, zmp, valid, u, phi, trunk, active, est):
    for name in names:
        if name == "zmp":
            logs[name].append([zmp])
        elif name == "true_zmp":
            logs[name].append([(out["moment_N_m"] / out["normal_N"] - est._centre) / est._half])
        elif name == "state":
            logs[name].append(X[:8])
        elif name == "motor_voltage_V":
            logs[name].append(list(u))
        elif name == "sliding_variables":
            logs[name].append(list(phi))
        elif name == "trunk_motor_reference":
            logs[name].append(list(trunk))
        elif name == "active_regulator":
            logs[name].append([active])
        else:
            logs[name].append([valid])


#: ``simulate_batch(backend=...)`` values.
BATCH_BACKENDS = ("auto", "kernel", "batch")


def _kernel_chunk(configs, duration_s, trunk_excitation, names, threads=1) -> BatchLog:
    """One process's copies on the compiled loop, in one compiled call over ``threads``
    threads (:func:`~biped_zmp.simulation.kernel.run_kernels`), on a shared time grid."""
    T = configs[0].inner_loop.sample_period_s
    steps = int(math.floor(duration_s / T + 1e-9))
    log_every = max(1, int(round(configs[0].log_period_s / T)))
    t = np.arange(0, steps + 1, log_every) * T
    excitations = None
    if trunk_excitation is not None:
        excitations = [
            (float(trunk_excitation[0][i]), float(trunk_excitation[1][i]))
            for i in range(len(configs))
        ]
    kernel_logs = run_kernels(
        [kernel_inputs(c) for c in configs],
        duration_s,
        configs[0].log_period_s,
        excitations=excitations,
        threads=threads,
    )
    signals = {}
    outcomes = []
    for i, log in enumerate(kernel_logs):
        outcomes.append(log.outcome)
        # A stopped run also logged its stop sample, off the grid: keep the grid's samples.
        rows = min(log.t.size, t.size)
        if not log.outcome.completed and rows and abs(log.t[rows - 1] - t[rows - 1]) > 1e-12:
            rows -= 1
        for name in names:
            data = log.signals[name]
            if name not in signals:
                signals[name] = np.full((len(configs), data.shape[0], t.size), np.nan)
            signals[name][i, :, :rows] = data[:, :rows]
    return BatchLog(t=t, signals=signals, outcomes=outcomes)


def _simulate_chunk(args):
    configs, duration_s, trunk_excitation, options = args
    if options["backend"] == "kernel":
        return _kernel_chunk(
            configs, duration_s, trunk_excitation, options["log_signals"], options["threads"]
        )
    return BatchCascade(configs, trunk_excitation=trunk_excitation).simulate(
        duration_s, mode=options["mode"], log_signals=options["log_signals"]
    )


def simulate_batch(
    configs,
    duration_s: float,
    *,
    workers: int | None = None,
    trunk_excitation=None,
    executor=None,
    mode: str = "auto",
    log_signals=None,
    backend: str = "auto",
) -> BatchLog:
    """Simulate many copies, split into one chunk per worker process.

    ``backend``: ``"kernel"`` (the compiled loop, :mod:`biped_zmp.simulation.kernel`: load-cell
    noise, faults, tipping and non-finite stops per copy, as the configs say), ``"batch"``
    (:class:`BatchCascade`, numpy or Python floats by ``mode``: no noise, no stops) or
    ``"auto"`` (the kernel unless ``mode`` asks for ``"vectorized"`` or ``"scalar"``).
    ``workers`` defaults to the machine's cores; 1 runs in this process (on the kernel, without an
    ``executor``, the copies run in this process on ``workers`` threads).  ``executor``: any
    ``concurrent.futures.Executor`` (a local process pool is made when None).  ``mode`` and
    ``log_signals`` as :meth:`BatchCascade.simulate` (on the kernel any name of
    :data:`~biped_zmp.simulation.kernel.KERNEL_SIGNALS`).  Returns one :class:`BatchLog` with
    the copies in the order given.
    """
    configs = list(configs)
    n = len(configs)
    if n == 0:
        raise ValueError("configs must hold at least one CascadeConfig")
    check_choice("backend", backend, BATCH_BACKENDS)
    check_choice("mode", mode, ("auto", "vectorized", "scalar"))
    if backend == "auto":
        backend = "kernel" if mode == "auto" else "batch"
    if backend == "kernel":
        if mode != "auto":
            fail("mode", "'auto' on the kernel backend (a mode picks the batch path)", mode)
        for i, c in enumerate(configs):
            if not isinstance(c, CascadeConfig):
                fail(f"configs[{i}]", "a CascadeConfig", type(c).__name__)
            for name in ("log_period_s", "inner_loop"):
                if getattr(c, name) != getattr(configs[0], name):
                    fail(
                        f"configs[{i}].{name}",
                        "the same for every copy (one time grid)",
                        getattr(c, name),
                    )
        names = LOG_SIGNALS if log_signals is None else tuple(log_signals)
        unknown = sorted(set(names) - set(KERNEL_SIGNALS))
        if unknown:
            fail("log_signals", f"names from {tuple(KERNEL_SIGNALS)}", unknown)
        log_signals = names
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"workers = {workers} is outside the allowed range: >= 1")
    workers = min(workers, n)
    threads = 1
    if backend == "kernel" and executor is None:
        # One compiled call over every copy, on ``workers`` threads: no worker processes.
        threads, workers = workers, 1
    bounds = np.linspace(0, n, workers + 1).astype(int)
    chunks = []
    options = dict(mode=mode, log_signals=log_signals, backend=backend, threads=threads)
    for lo, hi in zip(bounds[:-1], bounds[1:]):
        exc = None
        if trunk_excitation is not None:
            exc = tuple(
                np.broadcast_to(np.asarray(v, dtype=float), (n,))[lo:hi] for v in trunk_excitation
            )
        chunks.append((configs[lo:hi], duration_s, exc, options))
    if backend == "kernel" and executor is not None:
        # Compiled (or loaded) here once: forked workers inherit it, others load its cache.
        compile_kernel()
    if workers == 1 and executor is None:
        logs = [_simulate_chunk(chunks[0])]
    elif executor is not None:
        logs = list(executor.map(_simulate_chunk, chunks))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            logs = list(pool.map(_simulate_chunk, chunks))
    signals = {k: np.concatenate([lg.signals[k] for lg in logs], axis=0) for k in logs[0].signals}
    outcomes = None
    if backend == "kernel":
        outcomes = [o for lg in logs for o in lg.outcomes]
    return BatchLog(t=logs[0].t, signals=signals, outcomes=outcomes)
