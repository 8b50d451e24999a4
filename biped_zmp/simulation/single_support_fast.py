"""The compiled single-support cascade's set-up and entry point: the constants read from the
Drake diagram that :func:`~biped_zmp.simulation.single_support.build_single_support_diagram`
builds for the same configuration (so both paths run one configuration), and a run that
returns the diagram's :class:`~biped_zmp.simulation.single_support.SingleSupportLog`.

The compiled loop (:mod:`biped_zmp.simulation.single_support_kernel`) runs the foot in every
contact mode (flat, rotating about the toe or heel, landing), and stops at the first rotation
when a threshold only needs to know whether the foot tipped.  Agreement with the diagram: ``tests/test_single_support_fast.py``.
"""

from __future__ import annotations

import math

import numpy as np

from biped_zmp.controllers.inner_loop import sliding_mode_constants
from biped_zmp.model.sensors import sensor_constants
from biped_zmp.model.single_support import FLAT, HEEL, TOE
from biped_zmp.simulation.cascade import check_duration
from biped_zmp.simulation.monitors import RunOutcome
from biped_zmp.simulation.single_support import (
    SingleSupportConfig,
    SingleSupportLog,
    build_single_support_diagram,
)
from biped_zmp.simulation.single_support_kernel import (
    FALLEN,
    LIFT_OFF,
    LOG_ROWS,
    RESUME_HEADER,
    ROTATED,
    KernelConstants,
    run_single_support,
)
from biped_zmp.util.validation import fail

__all__ = ["WITNESS_ISOLATION_S", "FastSingleSupport", "prepare_fast"]

#: Drake's witness isolation on the fixed-step path: ``0.01 * accuracy * 1 s`` with the
#: accuracy 1e-4 that ``SingleSupportDiagram.simulate`` sets (``Simulator::
#: GetCurrentWitnessTimeIsolation``).
WITNESS_ISOLATION_S = 1e-6


def _plant_constants(model) -> KernelConstants:
    pivots = [model.pivots[m] for m in (FLAT, TOE, HEEL)]
    V = np.zeros((3, 4, 4, 2))
    VM = np.zeros((4, 4))
    PV = np.zeros((3, 4, 2))
    PM = np.zeros(4)
    for m, pv in enumerate(pivots):
        for b, vectors in enumerate(pv.vectors):
            for k, v in enumerate(vectors):
                if v is not None:
                    V[m, b, k] = v
                    VM[b, k] = 1.0
        for k, v in enumerate(pv.push):
            if v is not None:
                PV[m, k] = v
                PM[k] = 1.0

    def stack(name):
        return np.array([np.asarray(getattr(pv, name), dtype=float) for pv in pivots])

    f = np.asarray
    return KernelConstants(
        P=stack("P"),
        Q=stack("Q"),
        Gx=stack("Gx"),
        Gz=stack("Gz"),
        V=V,
        VM=VM,
        PV=PV,
        PM=PM,
        ex=stack("ex"),
        edge=stack("forward_position_m"),
        mass=f(pivots[0].masses, float),
        inertia=f(pivots[0].inertias, float),
        Jm=f(model.Jm, float),
        ktR=f(model.kt_over_R, float),
        ke=f(model.ke, float),
        b=f(model.b, float),
        umax=f(model.Umax, float),
        stop_lo=f(model.stop_lo, float),
        stop_hi=f(model.stop_hi, float),
        k_stop=float(model.k_stop),
        c_stop=float(model.c_stop),
        g=float(model.g),
        s_rear=float(model.s_rear),
        s_front=float(model.s_front),
        s_heel=float(model.s_heel),
        s_toe=float(model.s_toe),
        zmp_centre=float(model.zmp_centre),
        zmp_half=float(model.zmp_half),
        weight=float(model.weight_N),
        min_load=float(model.params.min_normal_load_N),
        fall_angle=float(model.params.fall_foot_angle_rad),
    )


class FastSingleSupport:
    """One configuration's constants, ready for runs that differ only in the push."""

    def __init__(self, config: SingleSupportConfig):
        d = build_single_support_diagram(config)
        self.config = config
        model = d.plant.model
        smc, swing = d.inner_loops
        outer = d.outer_loop
        T = config.inner_loop.sample_period_s
        op = outer.params
        if abs(op.sample_period_s - T) > 1e-15:
            fail(
                "ZmpControllerParams.sample_period_s",
                f"the inner loop's {T} s on the compiled path",
                op.sample_period_s,
            )
        shaped = d.diagram.HasSubsystemNamed("trunk_reference_shaper")
        SH = np.zeros(6)
        if shaped:
            sp = d.diagram.GetSubsystemByName("trunk_reference_shaper").params
            if abs(sp.sample_period_s - T) > 1e-15:
                fail("TrunkReferenceShaperParams.sample_period_s", f"{T} s", sp.sample_period_s)
            SH[:] = (
                sp.acceleration_limit_motor_rad_s2,
                sp.speed_limit_motor_rad_per_s,
                sp.min_motor_rad,
                sp.max_motor_rad,
                sp.tracking_time_constant_s,
                sp.sample_period_s,
            )
        self._SH = SH
        context = d.diagram.CreateDefaultContext()
        xp = d.plant.GetMyContextFromRoot(context).get_continuous_state_vector().CopyToVector()
        xe = d.estimator.GetMyContextFromRoot(context).get_continuous_state_vector()
        self._X0 = np.concatenate((xp, xe.CopyToVector()))
        self._C = _plant_constants(model)
        self._L = tuple(link.core for link in model.linkages)
        self._S = sensor_constants(d.estimator.params)
        self._G = sliding_mode_constants(smc.gains)
        if sliding_mode_constants(swing.gains) != self._G:
            fail("inner_loop", "the same gains on both controllers", swing.gains)
        self._FF = np.vstack((smc.model.kernel_row(), swing.model.kernel_row()))
        self._O = outer.law_constants()
        centres = config.params.motor_centres_rad
        g0 = float(op.initial_trunk_motor_rad)
        self._loop = np.array(
            [
                T,
                config.log_period_s,
                1.0 if op.zmp_loop_enabled else 0.0,
                1.0 if shaped else 0.0,
                float(op.error_sign),
                float(config.zmp_reference),
                centres[0],
                g0,
                centres[2],
                float(outer.initial_region(g0)),
                WITNESS_ISOLATION_S,
                1.0,
                0.0,
            ]
        )

    def initial_motor_state(self) -> np.ndarray:
        """The run's initial motor angles and speeds (6)."""
        return self._X0[[1, 2, 3, 5, 6, 7]].copy()

    def resume_state_size(self) -> int:
        """The length of :meth:`run_chunk`'s state vector."""
        return RESUME_HEADER + self._X0.shape[0] + int(self._O.n)

    def run_chunk(
        self,
        push,
        end_time_s: float,
        state: np.ndarray,
        trunk_program=None,
        additive: bool = False,
        stop_on_rotation: bool = True,
        log_period_s: float | None = None,
    ):
        """Advance the run whose whole loop state is ``state`` (zeros: the start) to
        ``end_time_s``; ``state`` is updated in place.  Returns ``(log rows (LOG_ROWS, k),
        status)``: the log times after the chunk's start (and the start itself for the first
        chunk).  ``trunk_program`` as in :meth:`simulate`; with ``additive`` it is added to
        the ZMP loop's shaped set point instead of replacing it (the loop closed).  End
        chunks on the inner loop's samples (``k * sample period``) so that chunking does not
        change a step."""
        if state.shape != (self.resume_state_size(),):
            fail("state", f"a vector of {self.resume_state_size()}", state.shape)
        T = float(self.config.inner_loop.sample_period_s)
        k = round(float(end_time_s) / T)
        if not (k >= 1 and abs(float(end_time_s) - k * T) <= 1e-9 * T * k):
            # Off the grid a chunk's last step is shortened and the next one starts off it.
            fail(
                "end_time_s",
                f"a positive multiple k * {T} s of the inner loop's sample",
                end_time_s,
            )
        RT, rt_step = self._program(trunk_program, additive)
        loop = self._loop.copy()
        loop[11] = 1.0 if stop_on_rotation else 0.0
        loop[12] = 1.0 if additive else 0.0
        if log_period_s is not None:
            loop[1] = float(log_period_s)
        t0 = float(state[1]) if state[0] > 0 else 0.0
        rows_max = int(math.ceil((end_time_s - t0) / loop[1])) + 3
        log = np.zeros((LOG_ROWS, max(rows_max, 3)))
        rows, status = self._run(loop, push, end_time_s, log, np.zeros(4), RT, rt_step, state)
        return log[:, :rows], int(status)

    def _run(self, loop, push, end_time_s, log, mode_state, RT, rt_step, state):
        """:func:`run_single_support` on this configuration's constants: ``(rows, status)``."""
        L1, L2, L3 = self._L
        return run_single_support(
            self._C,
            L1,
            L2,
            L3,
            self._S,
            self._G,
            self._FF,
            self._O,
            self._SH,
            loop,
            self._push_vector(push),
            self._X0,
            float(end_time_s),
            log,
            mode_state,
            RT,
            rt_step,
            state,
        )

    def _program(self, trunk_program, additive):
        if trunk_program is None:
            return np.zeros((3, 0)), 1.0
        if self._loop[2] > 0.0 and not additive:
            fail("trunk_program", "a run with the ZMP loop open (closed_loop=False)", "closed")
        if additive and self._loop[2] <= 0.0:
            fail("additive", "a run with the ZMP loop closed", "open")
        rt_step, RT = float(trunk_program[0]), np.ascontiguousarray(trunk_program[1], float)
        if not (rt_step > 0.0 and RT.ndim == 2 and RT.shape[0] == 3 and RT.shape[1] > 0):
            fail("trunk_program", "(step_s > 0, a (3, m) table)", (rt_step, RT.shape))
        return RT, rt_step

    @staticmethod
    def _push_vector(push):
        return np.array(
            [
                push.impulse_N_s,
                push.start_time_s,
                push.duration_s,
                1.0 if push.shape == "rectangular" else 0.0,
            ]
        )

    def simulate(
        self, push, duration_s: float, stop_on_rotation: bool = True, trunk_program=None
    ) -> SingleSupportLog:
        """The run with ``push`` (a ``TrunkPush``) for ``duration_s``, as the diagram's log:
        stopped at the foot's first rotation with ``stop_on_rotation`` (as the diagram's
        ``RotationStop``), else through the rotations and landings (until a fall).

        ``trunk_program`` ``(step_s, table)``: the inner loop's trunk reference read from
        ``table`` (3, m: motor angle, speed, acceleration every ``step_s``, the acceleration
        held in between) instead of the outer loop's, which must then be open (a
        precomputed trunk motion, e.g. a :class:`~biped_zmp.experiments.push_bound.PushBound`'s;
        no diagram has this input)."""
        check_duration("duration_s", duration_s)
        RT, rt_step = self._program(trunk_program, False)
        loop = self._loop.copy()
        loop[11] = 1.0 if stop_on_rotation else 0.0
        rows_max = int(math.ceil(duration_s / self.config.log_period_s)) + 3
        log = np.zeros((LOG_ROWS, rows_max))
        mode_state = np.zeros(4)
        state = np.zeros(self.resume_state_size())
        rows, status = self._run(loop, push, duration_s, log, mode_state, RT, rt_step, state)
        return _as_log(log[:, :rows], int(status), mode_state)


def _as_log(rows: np.ndarray, status: int, mode_state: np.ndarray) -> SingleSupportLog:
    n = rows.shape[1]
    signals = {
        "true_zmp": rows[1:2].copy(),
        "zmp": rows[2:3].copy(),
        "foot_angle": rows[18:19].copy(),
        "mode": rows[19:20].copy(),
        "motor_state": rows[3:9].copy(),
        "motor_voltage_V": rows[9:12].copy(),
        "trunk_motor_reference": rows[12:15].copy(),
        "push_force_N": np.vstack((rows[15], np.zeros(n))),
        "load_cell_forces": rows[16:18].copy(),
    }
    t_switch = float(mode_state[1])
    if status == ROTATED:
        cause = "toe_edge" if mode_state[0] > 0 else "heel_edge"
        outcome = RunOutcome(
            "tipped",
            t_switch,
            f"tipped: {cause}: the foot rotates at t = {t_switch:.6f} s",
            cause,
            "rotation_stop",
        )
    elif status in (LIFT_OFF, FALLEN):
        cause = "lift_off" if status == LIFT_OFF else "fallen"
        outcome = RunOutcome(
            "tipped",
            float(rows[0, -1]),
            f"tipped: {cause}: single support ended",
            cause,
            "single_support_plant",
        )
    else:
        outcome = RunOutcome("completed", float(rows[0, -1]))
    return SingleSupportLog(
        t=rows[0].copy(), signals=signals, outcome=outcome, mode_state=mode_state.copy()
    )


def prepare_fast(config: SingleSupportConfig) -> FastSingleSupport:
    """The compiled path for ``config`` (its push and ``stop_on_rotation`` are ignored: each
    run passes its own)."""
    if not isinstance(config, SingleSupportConfig):
        fail("config", "a SingleSupportConfig", type(config).__name__)
    return FastSingleSupport(config)
