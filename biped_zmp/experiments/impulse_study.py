"""The trunk-impulse study of single support (Caballero et al. 2004, sec. 4, Fig. 3): the
largest push on the trunk that the robot takes without its foot rotating, with the inner loop
alone and with the ZMP loop, over push durations, against the bound that the trunk's static
authority on one foot puts on any outer loop.  Numbers: ``docs/single_support.md``.
"""

from __future__ import annotations

import dataclasses
import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import control as ct
import numpy as np

from biped_zmp.design.single_support import design_single_support_regulator
from biped_zmp.experiments.push_bound import PushBound, largest_push_any_trunk_motion
from biped_zmp.model.single_support import SingleSupportModel
from biped_zmp.model.single_support_reduced import single_support_eq2
from biped_zmp.simulation.single_support import (
    SingleSupportConfig,
    SingleSupportLog,
    build_single_support_diagram,
)
from biped_zmp.simulation.single_support_fast import prepare_fast
from biped_zmp.util.processes import worker_context
from biped_zmp.util.validation import check_choice, check_number, fail

__all__ = [
    "PUSH_DURATIONS_S",
    "IMPULSE_BACKENDS",
    "ImpulseRun",
    "ImpulseThreshold",
    "ImpulseStudy",
    "run_impulse",
    "largest_survived_impulse",
    "impulse_study",
    "impulse_example_logs",
    "heel_reach",
    "PushDurationRow",
    "push_duration_table",
    "push_grid_N_s",
    "InnerLoopRow",
    "inner_loop_rows",
]

#: The push durations of the table [s]: a kick, a shove, and two quasi-static pushes.
PUSH_DURATIONS_S = (0.1, 0.3, 1.0, 4.0)
#: Where the pushes run: the compiled loop (every contact mode), or the Drake diagram
#: throughout.
IMPULSE_BACKENDS = ("kernel", "drake")


@dataclass(frozen=True)
class ImpulseRun:
    """One push: did the foot rotate, and how far did the ZMP and the foot go."""

    impulse_N_s: float
    closed_loop: bool
    rotated: bool
    rotation_time_s: float  # the first switch (exact event time); nan when it did not rotate
    max_abs_true_zmp: float  # over the log's samples
    max_abs_foot_angle_rad: float  # over the log's samples
    outcome: str  # RunOutcome.status
    #: The fraction of the push window's log samples (its start to its end, or to the stop on
    #: rotation) with the trunk motor's amplifier on its rail.
    trunk_on_rail_fraction: float = math.nan


@dataclass(frozen=True)
class ImpulseThreshold:
    """The largest impulse taken without foot rotation, bracketed to ``rel_tol``."""

    closed_loop: bool
    largest_survived_N_s: float
    first_failing_N_s: float
    runs: tuple  # ImpulseRun, in the order simulated

    @property
    def relative_bracket(self) -> float:
        """(first failing - largest survived) / first failing."""
        return (self.first_failing_N_s - self.largest_survived_N_s) / self.first_failing_N_s


@dataclass(frozen=True)
class ImpulseStudy:
    """Largest trunk impulses without foot rotation, open and closed loop."""

    open_loop: ImpulseThreshold
    closed_loop: ImpulseThreshold
    push_duration_s: float
    push_shape: str
    duration_s: float

    def summary(self) -> dict:
        """The thresholds as plain numbers."""
        return {
            name: {
                "largest_survived_N_s": th.largest_survived_N_s,
                "first_failing_N_s": th.first_failing_N_s,
                "relative_bracket": th.relative_bracket,
                "runs": len(th.runs),
            }
            for name, th in (("open_loop", self.open_loop), ("closed_loop", self.closed_loop))
        } | {"push_duration_s": self.push_duration_s, "push_shape": self.push_shape}


def _config(base, impulse_N_s, closed_loop, stop_on_rotation):
    base = SingleSupportConfig() if base is None else base
    return dataclasses.replace(
        base,
        closed_loop=closed_loop,
        push=dataclasses.replace(base.push, impulse_N_s=impulse_N_s),
        stop_on_rotation=stop_on_rotation,
    )


def _as_run(impulse_N_s, closed_loop, log: SingleSupportLog, config) -> ImpulseRun:
    rotated = bool(log.mode_state[2] > 0)
    t_rot = float(log.mode_state[3]) if rotated else math.nan
    push = config.push
    window = (log.t >= push.start_time_s) & (log.t <= push.start_time_s + push.duration_s)
    rail_V = config.params.motors[1].voltage_limit_V
    trunk_V = np.abs(log["motor_voltage_V"][1, window])
    return ImpulseRun(
        float(impulse_N_s),
        bool(closed_loop),
        rotated,
        t_rot,
        float(np.max(np.abs(log["true_zmp"][0]))),
        float(np.max(np.abs(log["foot_angle"][0]))),
        log.outcome.status,
        float(np.mean(trunk_V >= rail_V - 1e-9)) if trunk_V.size else 0.0,
    )


class _Runner:
    """Pushes on one configuration (``base`` but the impulse), on ``backend``: the compiled
    loop is set up once and reused."""

    def __init__(self, base, closed_loop, backend):
        check_choice("backend", backend, IMPULSE_BACKENDS)
        self.base = SingleSupportConfig() if base is None else base
        self.closed_loop = bool(closed_loop)
        self.backend = backend
        self._fast = None

    def __call__(self, impulse_N_s, duration_s, stop_on_rotation=True):
        config = _config(self.base, impulse_N_s, self.closed_loop, stop_on_rotation)
        if self.backend == "kernel":
            if self._fast is None:
                self._fast = prepare_fast(config)
            log = self._fast.simulate(config.push, duration_s, stop_on_rotation)
        else:
            log = build_single_support_diagram(config).simulate(duration_s)
        return _as_run(impulse_N_s, self.closed_loop, log, config), log


def run_impulse(
    impulse_N_s: float,
    closed_loop: bool,
    *,
    base: SingleSupportConfig | None = None,
    duration_s: float = 2.0,
    stop_on_rotation: bool = True,
    backend: str = "kernel",
) -> tuple[ImpulseRun, SingleSupportLog]:
    """Simulate one push (``base`` supplies everything but the impulse and the loop) on
    ``backend`` (:data:`IMPULSE_BACKENDS`)."""
    return _Runner(base, closed_loop, backend)(impulse_N_s, duration_s, stop_on_rotation)


def largest_survived_impulse(
    closed_loop: bool,
    grid_N_s,
    *,
    rel_tol: float = 0.02,
    base: SingleSupportConfig | None = None,
    duration_s: float = 2.0,
    backend: str = "kernel",
) -> ImpulseThreshold:
    """Scan ``grid_N_s`` (increasing, positive) up to the first rotation, then bisect the
    bracket until its relative width is below ``rel_tol`` (runs on ``backend``)."""
    grid = [float(v) for v in grid_N_s]
    if not grid or any(b <= a for a, b in zip(grid, grid[1:])) or grid[0] <= 0.0:
        fail("grid_N_s", "an increasing sequence of impulses > 0 N s", grid_N_s)
    check_number("rel_tol", rel_tol, 0.0, 1.0, lo_open=True, hi_open=True)
    push = _Runner(base, closed_loop, backend)
    runs = []
    lo, hi = 0.0, None
    for value in grid:
        run, _ = push(value, duration_s)
        runs.append(run)
        if run.rotated:
            hi = value
            break
        lo = value
    if hi is None:
        return ImpulseThreshold(closed_loop, lo, math.inf, tuple(runs))
    while (hi - lo) / hi > rel_tol:
        mid = 0.5 * (lo + hi)
        run, _ = push(mid, duration_s)
        runs.append(run)
        if run.rotated:
            hi = mid
        else:
            lo = mid
    return ImpulseThreshold(closed_loop, lo, hi, tuple(runs))


def impulse_study(
    grid_N_s=(1.0, 2.0, 3.0, 4.0, 6.0, 8.0),
    *,
    rel_tol: float = 0.02,
    base: SingleSupportConfig | None = None,
    duration_s: float = 2.0,
    backend: str = "kernel",
) -> ImpulseStudy:
    """:func:`largest_survived_impulse` open loop (inner loop only) and closed loop."""
    base = SingleSupportConfig() if base is None else base
    thresholds = [
        largest_survived_impulse(
            closed, grid_N_s, rel_tol=rel_tol, base=base, duration_s=duration_s, backend=backend
        )
        for closed in (False, True)
    ]
    return ImpulseStudy(
        open_loop=thresholds[0],
        closed_loop=thresholds[1],
        push_duration_s=base.push.duration_s,
        push_shape=base.push.shape,
        duration_s=duration_s,
    )


def impulse_example_logs(
    study: ImpulseStudy,
    *,
    base: SingleSupportConfig | None = None,
    backend: str = "kernel",
    jobs: int = 1,
) -> dict:
    """The runs a figure shows: ``{(closed_loop, impulse_N_s): log}`` for the largest survived
    and the first failing impulse of each loop, run to the end (no stop on rotation; on the
    diagram backend in ``jobs`` worker processes)."""
    check_number("jobs", jobs, 1, 1024)
    check_choice("backend", backend, IMPULSE_BACKENDS)
    base = SingleSupportConfig() if base is None else base
    logs, on_diagram = {}, []
    for th in (study.open_loop, study.closed_loop):
        push = _Runner(base, th.closed_loop, backend)
        for impulse in (th.largest_survived_N_s, th.first_failing_N_s):
            if not math.isfinite(impulse) or impulse <= 0.0:
                continue
            if backend == "kernel":
                logs[(th.closed_loop, impulse)] = push(impulse, study.duration_s, False)[1]
            else:
                on_diagram.append((impulse, th.closed_loop))
    regulator = _portable_regulator(base, len(on_diagram) > 1 and int(jobs) > 1)
    tasks = [
        (impulse, closed, dataclasses.replace(base, regulator=None), study.duration_s, regulator)
        for impulse, closed in on_diagram
    ]
    for (impulse, closed), log in zip(on_diagram, _map(_diagram_log_task, tasks, jobs)):
        logs[(closed, impulse)] = log
    return logs


def _diagram_log_task(task) -> SingleSupportLog:
    impulse, closed, cfg, duration_s, regulator = task
    cfg = _with_regulator(cfg, regulator)
    return run_impulse(
        impulse, closed, base=cfg, duration_s=duration_s, stop_on_rotation=False, backend="drake"
    )[1]


def _map(fn, tasks, jobs):
    """``fn`` over ``tasks``, in ``jobs`` worker processes when there are two or more: fresh
    ones (:func:`~biped_zmp.util.processes.worker_context`, this module imported before the
    work), not forks of this process."""
    if int(jobs) <= 1 or len(tasks) <= 1:
        return [fn(t) for t in tasks]
    with ProcessPoolExecutor(
        max_workers=min(int(jobs), len(tasks)), mp_context=worker_context((__name__,))
    ) as pool:
        return list(pool.map(fn, tasks))


def _portable_regulator(base: SingleSupportConfig, parallel: bool):
    """``base``'s regulator as arrays a worker process can take (python-control systems do
    not pickle): a given one as its transfer function's coefficients; the default design
    (None) as its state-space matrices when ``parallel`` (designed once here, not in every
    worker: the same matrices run the same steps), else None (designed where it runs)."""
    if base.regulator is not None:
        tf = ct.tf(base.regulator)
        return ("tf", np.asarray(tf.num[0][0], float), np.asarray(tf.den[0][0], float))
    if not parallel:
        return None
    ss = design_single_support_regulator(base.params).reduced_unscaled
    return ("ss", *(np.asarray(m, float) for m in (ss.A, ss.B, ss.C, ss.D)))


def _with_regulator(cfg: SingleSupportConfig, regulator) -> SingleSupportConfig:
    """``cfg`` with the regulator of :func:`_portable_regulator` (None: ``cfg`` as it is)."""
    if regulator is None:
        return cfg
    kind, *arrays = regulator
    return dataclasses.replace(cfg, regulator=(ct.tf if kind == "tf" else ct.ss)(*arrays))


def heel_reach(config: SingleSupportConfig | None = None) -> float:
    """How far toward the heel the trunk can hold the ZMP at rest [half-foot]: eq. 2's static
    ZMP with the trunk at the outer loop's set-point limit (leaned back), the other motors at
    their centres; minus that number, the static ZMP is positive (toward the toes)."""
    config = SingleSupportConfig() if config is None else config
    p = config.params
    if config.outer_loop is not None:
        limit = config.outer_loop.trunk_max_motor_rad
    else:
        limit = float(SingleSupportModel(p).stop_hi[1]) - 10.0
    c = p.motor_centres_rad
    return float(-single_support_eq2(p, (c[0], limit, c[2])).zmp_static)


@dataclass(frozen=True)
class PushDurationRow:
    """Both loops' thresholds for one push duration, and the static authority bound.

    ``static_bound_N_s`` is the open loop's threshold times ``1 + heel_reach``: a quasi-static
    push moves the ZMP in proportion to its force, the open loop fails where that reaches the
    toe edge, and no outer loop can hold the ZMP further toward the heel than the trunk's
    full lean.  It bounds quasi-static pushes only (a short push is a dynamic event).
    """

    push_duration_s: float
    open_loop: ImpulseThreshold
    closed_loop: ImpulseThreshold
    heel_reach: float
    run_duration_s: float
    #: The largest push some trunk motion takes, the trunk at rest until the push starts
    #: (:func:`~biped_zmp.experiments.push_bound.largest_push_any_trunk_motion`); None when
    #: not computed.
    trajectory_bound: PushBound | None = None

    @property
    def trajectory_bound_N_s(self) -> float:
        return math.nan if self.trajectory_bound is None else self.trajectory_bound.largest_push_N_s

    @property
    def fraction_of_trajectory_bound(self) -> tuple[float, float]:
        """(inner loop only, with the ZMP loop) over :attr:`trajectory_bound_N_s`."""
        b = self.trajectory_bound_N_s
        return (self.open_loop.largest_survived_N_s / b, self.closed_loop.largest_survived_N_s / b)

    @property
    def static_bound_N_s(self) -> float:
        return self.open_loop.largest_survived_N_s * (1.0 + self.heel_reach)

    @property
    def closed_over_open(self) -> float:
        return self.closed_loop.largest_survived_N_s / self.open_loop.largest_survived_N_s


def _threshold_task(task) -> ImpulseThreshold:
    closed, grid, rel_tol, cfg, run_s, regulator, backend = task
    return largest_survived_impulse(
        closed,
        grid,
        rel_tol=rel_tol,
        base=_with_regulator(cfg, regulator),
        duration_s=run_s,
        backend=backend,
    )


def push_duration_table(
    durations_s=PUSH_DURATIONS_S,
    *,
    rel_tol: float = 0.02,
    base: SingleSupportConfig | None = None,
    settle_s: float = 2.0,
    peak_forces_N=(20.0, 35.0, 50.0, 65.0, 80.0),
    jobs: int = 1,
    backend: str = "kernel",
    trajectory_bound: bool = True,
) -> tuple:
    """:class:`PushDurationRow` per duration: each push's grid is ``peak_forces_N`` as a
    half-sine's impulse (``2 F T / pi``; the open loop fails near 50 N at every duration),
    runs last ``start + duration + settle_s``.  The thresholds (two per duration) are
    independent: ``jobs`` > 1 runs them in that many worker processes; ``backend``
    (:data:`IMPULSE_BACKENDS`) is where the pushes run; with ``trajectory_bound`` each row
    carries the linear program's bound (:mod:`biped_zmp.experiments.push_bound`)."""
    base = SingleSupportConfig() if base is None else base
    durations = [float(d) for d in durations_s]
    if not durations:
        fail("durations_s", "one push duration or more", durations_s)
    check_number("jobs", jobs, 1, 1024)
    check_choice("backend", backend, IMPULSE_BACKENDS)
    reach = heel_reach(base)
    regulator = _portable_regulator(base, int(jobs) > 1)
    base = dataclasses.replace(base, regulator=None)
    tasks = []
    for duration in durations:
        check_number("durations_s", duration, 1e-3, 10.0, unit="s")
        cfg = dataclasses.replace(base, push=dataclasses.replace(base.push, duration_s=duration))
        grid = push_grid_N_s(cfg.push, peak_forces_N)
        run_s = cfg.push.start_time_s + duration + settle_s
        tasks += [
            (closed, grid, rel_tol, cfg, run_s, regulator, backend) for closed in (False, True)
        ]
    if backend == "kernel" and int(jobs) > 1:
        # Compile (or load) the loop once here: the workers load numba's cache this wrote
        # instead of each compiling it.
        prepare_fast(base).simulate(base.push, 1e-3)
    results = _map(_threshold_task, tasks, jobs)
    bounds = [
        largest_push_any_trunk_motion(
            d,
            params=base.params,
            start_time_s=base.push.start_time_s,
            settle_s=settle_s,
            step_s=_bound_step_s(d),
        )
        if trajectory_bound and base.push.shape == "half_sine"
        else None
        for d in durations
    ]
    return tuple(
        PushDurationRow(d, results[2 * i], results[2 * i + 1], reach, tasks[2 * i][4], bounds[i])
        for i, d in enumerate(durations)
    )


def _bound_step_s(duration_s: float) -> float:
    # 5 ms (20 steps over a 0.1 s push) up to 10 ms for the 4 s push: the bound moves by
    # under 0.2 % from 5 to 2.5 ms (docs/single_support.md).
    return float(min(max(duration_s / 400.0, 0.005), 0.01))


def push_grid_N_s(push, peak_forces_N) -> tuple:
    """The impulses [N s] of ``peak_forces_N`` [N] as pushes of ``push``'s shape and duration
    (a half-sine's impulse is ``2 F T / pi``, a rectangle's ``F T``)."""
    scale = 2.0 / math.pi if push.shape == "half_sine" else 1.0
    return tuple(scale * f * push.duration_s for f in peak_forces_N)


@dataclass(frozen=True)
class InnerLoopRow:
    """The inner loop alone's threshold for one push duration, by :func:`push_duration_table`'s
    rule (its grid, tolerance and run length), without the ZMP loop's or the LP bound's."""

    push_duration_s: float
    open_loop: ImpulseThreshold
    run_duration_s: float


def inner_loop_rows(
    durations_s,
    *,
    rel_tol: float = 0.02,
    base: SingleSupportConfig | None = None,
    settle_s: float = 2.0,
    peak_forces_N=(20.0, 35.0, 50.0, 65.0, 80.0),
    backend: str = "kernel",
) -> tuple:
    """:class:`InnerLoopRow` per duration of ``durations_s``: the same bisection as
    :func:`push_duration_table`'s open loop (so a check at its first failing impulse is held
    to the same rule as the table's), at a duration outside the table."""
    base = SingleSupportConfig() if base is None else base
    check_choice("backend", backend, IMPULSE_BACKENDS)
    out = []
    for duration in (float(d) for d in durations_s):
        check_number("durations_s", duration, 1e-3, 10.0, unit="s")
        cfg = dataclasses.replace(base, push=dataclasses.replace(base.push, duration_s=duration))
        run_s = cfg.push.start_time_s + duration + settle_s
        th = largest_survived_impulse(
            False,
            push_grid_N_s(cfg.push, peak_forces_N),
            rel_tol=rel_tol,
            base=cfg,
            duration_s=run_s,
            backend=backend,
        )
        out.append(InnerLoopRow(duration, th, run_s))
    return tuple(out)
