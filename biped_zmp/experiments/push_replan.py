"""A re-planning (receding-horizon) outer loop for single support, emulated around the
compiled cascade (Caballero et al. 2004, sec. 4, eq. 2): every few inner-loop samples, a
linear program over the trunk's motion on a horizon from the current state, with the push
predicted from its estimate (:class:`~biped_zmp.design.push_force_estimator.
PushForceEstimator`); its plan is the inner loop's trunk reference.  Its Drake system is
:mod:`~biped_zmp.experiments.push_replan_system`; the numbers are in
``docs/single_support.md``.
"""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass

import highspy
import numpy as np
import scipy.sparse as sp

from biped_zmp.design.push_force_estimator import PushForceEstimator
from biped_zmp.design.trunk_lp import trajectory_equalities, trunk_table
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.paper.equations import SAMPLE_PERIOD_S
from biped_zmp.simulation.single_support_kernel import RESUME_MODE_STATE
from biped_zmp.util.validation import check_choice, check_number, fail

__all__ = [
    "PREDICTORS",
    "PLAN_STARTS",
    "ReplanParams",
    "TrunkPlan",
    "TrunkReplanner",
    "hold_plan",
    "ReplanRecord",
    "ReplanningLoop",
    "ReplanRun",
    "run_replanning",
]

#: How a re-plan predicts the push over its horizon: held at the estimate; extrapolated
#: along the estimate's slope; three branches (held, growing at the slope, ended) that share
#: the step the plan commits to.
PREDICTORS = ("hold", "linear", "scenarios")
#: Where a plan starts: the measured trunk angle and speed, or the reference being tracked.
PLAN_STARTS = ("measured", "reference")


@dataclass(frozen=True)
class ReplanParams:
    """The re-planning loop's constants (each one's criterion in ``docs/single_support.md``).

    ``replan_samples`` inner-loop samples between re-plans (the plan's step, its
    acceleration held over it; a plan takes effect one step after the samples it is solved
    from: the time to solve it); ``horizon_steps`` of them in a plan.  Objective: the worst
    ZMP margin to the foot's edges over the horizon, plus ``mean_margin_weight`` times the
    mean margin, plus ``terminal_weight`` times the margin at the horizon's end (where the
    trunk is at rest with ``terminal_rest``); a volt above ``voltage_limit_V`` on any motor
    costs ``overload_cost_per_V`` (the limit is soft so that every re-plan has a plan); with
    ``near_margin`` the plan's first free step keeps at least that margin (hard); with
    ``margin_floor`` the worst margin's shortfall below it costs ``floor_cost`` and the worst
    margin itself nothing (keep the floor, then maximise the final rest's margin); the
    planned acceleration within ``acceleration_limit_motor_rad_s2`` (None: free).  The trunk's
    set point stays ``stop_clearance_motor_rad`` inside its end stops.  ``predictor``
    (:data:`PREDICTORS`): the push over the horizon; ``lag_s``: the estimate advanced by its
    slope over this time (the sensor filter's lag, :func:`sensor_filter_lag_s`);
    ``plan_from`` (:data:`PLAN_STARTS`)."""

    sample_period_s: float = SAMPLE_PERIOD_S
    replan_samples: int = 20
    horizon_steps: int = 80
    voltage_limit_V: float = 12.0
    mean_margin_weight: float = 0.01
    overload_cost_per_V: float = 10.0
    stop_clearance_motor_rad: float = 10.0
    predictor: str = "hold"
    lag_s: float = 0.0
    terminal_weight: float = 0.0
    plan_from: str = "measured"
    terminal_rest: bool = True
    near_margin: float | None = None
    margin_floor: float | None = None
    acceleration_limit_motor_rad_s2: float | None = None
    floor_cost: float = 10.0

    def __post_init__(self):
        n = "ReplanParams."
        check_number(n + "sample_period_s", self.sample_period_s, 1e-5, 0.1, unit="s")
        for name, lo, hi in (("replan_samples", 1, 1000), ("horizon_steps", 2, 2000)):
            v = getattr(self, name)
            if not isinstance(v, int) or not lo <= v <= hi:
                fail(n + name, f"an integer in [{lo}, {hi}]", v)
        check_number(n + "voltage_limit_V", self.voltage_limit_V, 0.0, 100.0, lo_open=True)
        check_number(n + "mean_margin_weight", self.mean_margin_weight, 0.0, 1.0)
        check_number(n + "overload_cost_per_V", self.overload_cost_per_V, 0.0, 1e6, lo_open=True)
        check_number(n + "stop_clearance_motor_rad", self.stop_clearance_motor_rad, 0.0, 100.0)
        check_choice(n + "predictor", self.predictor, PREDICTORS)
        check_number(n + "lag_s", self.lag_s, 0.0, 1.0, unit="s")
        check_number(n + "terminal_weight", self.terminal_weight, 0.0, 100.0)
        check_choice(n + "plan_from", self.plan_from, PLAN_STARTS)
        for name in ("near_margin", "margin_floor"):
            if getattr(self, name) is not None:
                check_number(n + name, getattr(self, name), -1.0, 1.0)
        check_number(n + "floor_cost", self.floor_cost, 0.0, 1e6, lo_open=True)
        if self.acceleration_limit_motor_rad_s2 is not None:
            check_number(
                n + "acceleration_limit_motor_rad_s2",
                self.acceleration_limit_motor_rad_s2,
                0.0,
                1e6,
                lo_open=True,
            )

    @property
    def step_s(self) -> float:
        """The plan's step [s]: ``replan_samples`` inner-loop samples."""
        return self.replan_samples * self.sample_period_s


@dataclass(frozen=True)
class TrunkPlan:
    """A trunk motion on the plan's grid from ``start_time_s``: angle and speed at each
    step's start, the acceleration held over it; ``margin`` the worst planned ZMP margin;
    ``overload_V`` the largest planned voltage above the limit."""

    start_time_s: float
    step_s: float
    trunk_motor_rad: np.ndarray  # (n + 1)
    trunk_speed_motor_rad_s: np.ndarray  # (n + 1)
    trunk_acceleration_motor_rad_s2: np.ndarray  # (n)
    margin: float
    overload_V: float
    # The solver's final basis (None: none), to warm-start the next re-plan's solve.
    basis: object = dataclasses.field(default=None, compare=False, repr=False)

    def step(self, j: int) -> tuple:
        """(angle, speed, acceleration) at the start of step ``j`` (held beyond the end)."""
        n = len(self.trunk_acceleration_motor_rad_s2)
        if j >= n:
            return float(self.trunk_motor_rad[-1]), 0.0, 0.0
        return (
            float(self.trunk_motor_rad[j]),
            float(self.trunk_speed_motor_rad_s[j]),
            float(self.trunk_acceleration_motor_rad_s2[j]),
        )


def hold_plan(start_time_s: float, step_s: float, trunk_motor_rad: float, n: int) -> TrunkPlan:
    """The trunk held at rest at ``trunk_motor_rad``."""
    return TrunkPlan(
        float(start_time_s),
        float(step_s),
        np.full(n + 1, float(trunk_motor_rad)),
        np.zeros(n + 1),
        np.zeros(n),
        math.nan,
        0.0,
    )


class TrunkReplanner:
    """The linear program of one re-plan: from the measured trunk angle and speed, its first
    step's acceleration the one already commanded (the plan takes effect one step later,
    the step being the time to solve it), the push held at its estimate, maximise the ZMP's
    margin to the foot's edges over the horizon with every motor's voltage within its
    limit and the trunk at rest at the horizon's end (a state it can hold under the held
    push).

    Eq. 2's static ZMP, its acceleration coefficient, the push's lever and the motor
    equations' coefficients (:func:`~biped_zmp.design.trunk_lp.trunk_coefficients`) are
    taken along the previous plan (linearised about it), the ankle and swing hip's static
    ZMP offsets held at their measured values."""

    def __init__(self, params: SingleSupportParams, replan: ReplanParams):
        self.table = trunk_table(params)
        self.params = replan
        tb = self.table
        self.lo = tb.stop_lo_motor_rad + replan.stop_clearance_motor_rad
        self.hi = tb.stop_hi_motor_rad - replan.stop_clearance_motor_rad
        self._build_structure()

    def _build_structure(self):
        n = self.params.horizon_steps
        h = self.params.step_s
        # Variables: g_0..n, v_0..n, a_0..n-1, m_0..n (each step's margin), m, overload.
        self.ig, self.iv, self.ia = 0, n + 1, 2 * (n + 1)
        self.im = 3 * n + 2
        self.iw = self.im + n + 1
        self.io = self.iw + 1
        self.isf = self.io + 1  # the worst margin's shortfall below the floor
        self.nv = self.isf + 1
        rows, cols, vals, rhs = trajectory_equalities(n, h, self.ig, self.iv, self.ia)
        self._eq = (rows + 4, cols, vals)  # after g_0, v_0, a_0, v_n
        cost = np.zeros(self.nv)
        cost[self.iw] = -1.0
        cost[self.im : self.im + n + 1] = -self.params.mean_margin_weight / (n + 1)
        cost[self.io] = self.params.overload_cost_per_V
        cost[self.im + n] -= self.params.terminal_weight
        if self.params.margin_floor is not None:
            # Keep the worst margin above the floor (its shortfall costs more than the final
            # margin's whole range), then maximise the final rest's margin.
            cost[self.iw] = 0.0
            cost[self.isf] = self.params.floor_cost
        self.cost = cost
        a_max = self.params.acceleration_limit_motor_rad_s2
        acc = (None, None) if a_max is None else (-a_max, a_max)
        self.bounds = (
            [(self.lo, self.hi)] * (n + 1)
            + [(None, None)] * (n + 1)
            + [acc] * n
            + [(None, None)] * (n + 2)
            + [(0.0, None), (0.0, None)]
        )
        self._build_pattern()

    def plan(
        self,
        time_s: float,
        motor_state,
        force_N: float,
        committed_acceleration: float,
        nominal: np.ndarray | None = None,
        nominal_speed: np.ndarray | None = None,
        warm_start=None,
    ) -> TrunkPlan | None:
        """The plan from ``time_s`` (None if the solver fails).  ``motor_state``: the
        angles and speeds it starts from; ``force_N``: the push over the horizon's n + 1
        points (a number: held; (branches, n + 1): one plan per branch, sharing the first
        free step); ``nominal``, ``nominal_speed``: the trunk angles and speeds (n + 1) to
        linearise about (default: held at rest at the start's angle); ``warm_start``: a
        previous plan of the same shape whose final basis starts the simplex."""
        forces = np.atleast_2d(np.asarray(force_N, dtype=float))
        parts = [
            self._branch(motor_state, f, committed_acceleration, nominal, nominal_speed)
            for f in forces
        ]
        B = len(parts)
        nv = self.nv
        if B == 1:
            # The matrix's pattern is fixed: its values go straight into the stored
            # row-wise structure (no sparse assembly per re-plan).
            vals, row_lo, row_hi, col_lo, col_hi = parts[0]
            start, index, value = self._start, self._index, vals[self._order]
            cost = self.cost
        else:
            mats = [self._matrix(q[0]) for q in parts]
            A = sp.block_diag(mats, format="csr")
            # One plan until the next re-plan: every branch's first free step is the same.
            rows = np.repeat(np.arange(B - 1), 2)
            cols = np.ravel([[self.ia + 1, b * nv + self.ia + 1] for b in range(1, B)])
            link = sp.csr_matrix((np.tile([1.0, -1.0], B - 1), (rows, cols)), (B - 1, B * nv))
            A = sp.vstack((A, link)).tocsr()
            row_lo = np.concatenate([q[1] for q in parts] + [np.zeros(B - 1)])
            row_hi = np.concatenate([q[2] for q in parts] + [np.zeros(B - 1)])
            col_lo = np.concatenate([q[3] for q in parts])
            col_hi = np.concatenate([q[4] for q in parts])
            start, index, value = A.indptr, A.indices, A.data
            cost = np.concatenate([self.cost / B] * B)
        x, basis = self._solve(
            cost,
            col_lo,
            col_hi,
            row_lo,
            row_hi,
            start,
            index,
            value,
            None if warm_start is None else warm_start.basis,
        )
        if x is None:
            return None
        ig, iv, ia, io = self.ig, self.iv, self.ia, self.io
        n, h = self.params.horizon_steps, self.params.step_s
        return TrunkPlan(
            float(time_s),
            h,
            x[ig : ig + n + 1].copy(),
            x[iv : iv + n + 1].copy(),
            x[ia : ia + n].copy(),
            # The worst planned margin after step 0 (the objective's variable for it is
            # free above the floor when only its shortfall is costed: not its value).
            float(min(x[b * nv + self.im + 1 : b * nv + self.im + n + 1].min() for b in range(B))),
            float(max(x[b * nv + io] for b in range(B))),
            basis if B == 1 else None,
        )

    def _solve(self, cost, col_lo, col_hi, row_lo, row_hi, start, index, value, basis):
        """HiGHS on ``min cost x``, ``row_lo <= A x <= row_hi``, ``col_lo <= x <= col_hi``
        (A row-wise); from ``basis`` when given (the last re-plan's: the dual simplex then
        starts a few pivots from this LP's optimum).  (x, final basis), x None on failure."""
        h = self._highs
        lp = highspy.HighsLp()
        lp.num_col_, lp.num_row_ = len(cost), len(row_lo)
        lp.col_cost_, lp.col_lower_, lp.col_upper_ = cost, col_lo, col_hi
        lp.row_lower_, lp.row_upper_ = row_lo, row_hi
        lp.a_matrix_.format_ = highspy.MatrixFormat.kRowwise
        lp.a_matrix_.num_col_, lp.a_matrix_.num_row_ = len(cost), len(row_lo)
        lp.a_matrix_.start_, lp.a_matrix_.index_, lp.a_matrix_.value_ = start, index, value
        status = h.passModel(lp)
        if status == highspy.HighsStatus.kError:
            return None, None
        if basis is not None:
            h.setBasis(basis)
        h.run()
        if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
            return None, None
        return np.array(h.getSolution().col_value), h.getBasis()

    def _matrix(self, vals):
        """The stored pattern with ``vals`` (in the triplets' order) as a CSR matrix."""
        return sp.csr_matrix(
            (vals[self._order], self._index, self._start), shape=(self._rows, self.nv)
        )

    def _build_pattern(self):
        """The LP's rows (inequalities, then equalities) and their fixed sparsity pattern,
        from one branch's triplets: the order that puts them row-wise."""
        p = self.params
        n = p.horizon_steps
        rows, cols = self._triplet_index(n)
        order = np.lexsort((cols, rows))
        if np.any((np.diff(rows[order]) == 0) & (np.diff(cols[order]) == 0)):
            raise AssertionError("the re-plan LP's pattern has a repeated entry")
        self._rows = int(rows.max()) + 1
        self._order = order
        self._index = cols[order].astype(np.int32)
        self._start = np.searchsorted(rows[order], np.arange(self._rows + 1)).astype(np.int32)
        lo = np.array([-np.inf if b[0] is None else b[0] for b in self.bounds])
        hi = np.array([np.inf if b[1] is None else b[1] for b in self.bounds])
        lo[0], hi[0] = -np.inf, np.inf  # the start's angle may be outside the set point's limits
        if p.near_margin is not None:
            lo[self.im + 1] = p.near_margin
        self._col_lo, self._col_hi = lo, hi
        self._highs = _new_solver()

    def __deepcopy__(self, memo):
        # The LP's structure is read only: shared.  The solver holds the last model passed
        # to it and is not safe to call from two threads: each copy gets its own.
        new = copy.copy(self)
        new._highs = _new_solver()
        return new

    def _triplet_index(self, n):
        """Rows and columns of one branch's triplets (inequality families, then the
        equalities), as :meth:`_branch` orders their values."""
        ig, iv, ia, im, iw, io, isf = self.ig, self.iv, self.ia, self.im, self.iw, self.io, self.isf
        k, ka = np.arange(n + 1), np.arange(n)
        acc_cols = np.append(ia + ka, io)  # the last row's acceleration column is a dummy
        z = np.zeros(n + 1, dtype=int)
        fam = [
            [im + k, ig + k, acc_cols, iv + k],
            [im + k, ig + k, acc_cols, iv + k],
            [iw + z, im + k],
            [iw + z, isf + z],
        ]
        vfam = []
        for i in range(3):
            cols = [ig + ka, ia + ka, io + 0 * ka] + ([iv + ka] if i == 1 else [])
            vfam += [cols, cols]
        rows, cols = [], []
        for f, columns in enumerate(fam):
            rows += [f * (n + 1) + k] * len(columns)
            cols += columns
        off = len(fam) * (n + 1)
        for f, columns in enumerate(vfam):
            rows += [off + f * n + ka] * len(columns)
            cols += columns
        off += len(vfam) * n
        er, ec, _ = self._eq
        rows += [off + np.array([0, 1, 2, 3]), off + er]
        cols += [np.array([ig, iv, ia, iv + n]), ec]
        return np.concatenate(rows), np.concatenate(cols)

    def _branch(self, motor_state, force_N, committed_acceleration, nominal, nominal_speed):
        """One branch's matrix values (in :meth:`_triplet_index`'s order), row bounds and
        column bounds."""
        p, tb = self.params, self.table
        n = p.horizon_steps
        ms = np.asarray(motor_state, dtype=float)
        g0, v0 = float(ms[1]), float(ms[4])
        gn = np.full(n + 1, g0) if nominal is None else np.clip(nominal, self.lo, self.hi)
        c = tb.centres_rad
        slope = tb.at("zmp_per_motor_rad", gn)
        zs = tb.at("zmp_static", gn) - slope[:, 1] * gn
        offset = slope[0, 0] * (ms[0] - c[0]) + slope[0, 2] * (ms[2] - c[2])
        k_acc = tb.at("zmp_per_motor_rad_s2", gn)[:, 1]
        force_N = np.broadcast_to(np.asarray(force_N, dtype=float), (n + 1,))
        z_push = tb.at("zmp_per_N", gn) * force_N
        # ZMP_k = zs_k + slope_k g_k + k_acc_k a_k + const_k (a_n = 0: the final rest).
        # The speed term, gamma_dot^T (-alpha_2) gamma_dot, to first order about the nominal
        # speeds (the trunk's own; the ankle and swing hip's speeds are small).
        q = tb.at("zmp_per_speed_squared", gn)[:, 4]
        vn = np.zeros(n + 1) if nominal_speed is None else np.asarray(nominal_speed, float)
        const = zs + offset + z_push - q * vn * vn
        qv = 2.0 * q * vn
        k = np.arange(n + 1)
        k_acc_rows = np.append(k_acc[:n], 0.0)
        ones = np.ones(n + 1)
        floor = 0.0 if p.margin_floor is None else p.margin_floor
        # m_k <= 1 - ZMP_k and m_k <= 1 + ZMP_k; m <= m_k (step 0's ZMP is the measured
        # state's and the committed acceleration's: not the plan's to improve, so it is left
        # out of the worst margin); floor - m <= shortfall (one row, repeated).
        vals = [ones, slope[:, 1], k_acc_rows, qv, ones, -slope[:, 1], -k_acc_rows, -qv]
        vals += [ones, np.where(k == 0, 0.0, -1.0), -ones, -ones]
        bound = [1.0 - const, 1.0 + const, np.where(k == 0, 2.0, 0.0), np.full(n + 1, -floor)]
        u0 = tb.at("holding_V", gn[:n])
        u_g = tb.at("volts_per_motor_rad", gn[:n])
        u_acc = tb.at("volts_per_motor_rad_s2", gn[:n])
        u_f = tb.at("volts_per_N", gn[:n]) * force_N[:n, None]
        speed = np.full(n, tb.trunk_volts_per_motor_rad_s)
        lim = p.voltage_limit_V
        minus = -np.ones(n)
        for i in range(3):
            base = u0[:, i] - u_g[:, i] * gn[:n] + u_f[:, i]
            extra = [speed] if i == 1 else []
            vals += [u_g[:, i], u_acc[:, i], minus] + extra
            vals += [-u_g[:, i], -u_acc[:, i], minus] + [-e for e in extra]
            bound += [lim - base, lim + base]
        _, _, eq_vals = self._eq
        vals += [np.array([1.0, 1.0, 1.0, 1.0 if p.terminal_rest else 0.0]), eq_vals]
        b_ub = np.concatenate(bound)
        b_eq = np.concatenate(([g0, v0, committed_acceleration, 0.0], np.zeros(2 * n)))
        row_lo = np.concatenate((np.full(len(b_ub), -np.inf), b_eq))
        row_hi = np.concatenate((b_ub, b_eq))
        return np.concatenate(vals), row_lo, row_hi, self._col_lo, self._col_hi


def _new_solver() -> highspy.Highs:
    """A HiGHS instance without console output."""
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    return h


@dataclass(frozen=True)
class ReplanRecord:
    """What one re-plan saw and decided."""

    time_s: float
    force_N: float  # the estimate it planned with
    margin: float  # the plan's worst ZMP margin (nan: the solver failed, the plan kept)
    overload_V: float


class ReplanningLoop:
    """The estimator and the planner between inner-loop samples: :meth:`sample` at every
    sample (the measured ZMP and motor state before that instant's updates) returns the
    trunk reference (angle, speed, acceleration) the inner loop reads at that sample."""

    def __init__(
        self,
        params: SingleSupportParams,
        sensors: ForceSensorParams,
        replan: ReplanParams,
        rest_motor_state,
    ):
        self.replan = replan
        self.estimator = PushForceEstimator(params, sensors, replan.sample_period_s)
        self.planner = TrunkReplanner(params, replan)
        self.est_state = self.estimator.initial_state(rest_motor_state)
        g0 = float(np.asarray(rest_motor_state)[1])
        n = replan.horizon_steps
        self.current = hold_plan(0.0, replan.step_s, g0, n)  # the plan being applied
        self.next = self.current  # the plan that takes effect at the next re-plan
        self.count = 0
        self.records: list[ReplanRecord] = []
        self.force_N = 0.0
        self.last_reference = (g0, 0.0, 0.0)  # what the last sample returned

    def __deepcopy__(self, memo):
        # The estimator and the plans are not changed by a sample: shared.  The planner's
        # solver is (it holds each re-plan's model): a copy of its own, so that copies (a
        # Drake context and its clone) re-plan independently, also from two threads.
        new = copy.copy(self)
        new.planner = copy.deepcopy(self.planner, memo)
        new.est_state = self.est_state.copy()
        new.records = list(self.records)
        return new

    def sample(self, time_s: float, zmp: float, motor_state) -> tuple:
        """One inner-loop sample; returns the reference the inner loop reads now."""
        R = self.replan.replan_samples
        j = self.count % R
        if j == 0:
            # The plan solved at the last re-plan takes effect now (its step 1).
            self.current = self.next
        ref = self._reference(self.current, 1 if self.count >= R else 0, j)
        self.last_reference = ref
        self.est_state = self.estimator.update(self.est_state, motor_state)
        self.force_N = self.estimator.force_N(self.est_state, zmp)
        if j == 0:
            self._replan(time_s, motor_state)
        self.count += 1
        return ref

    def _reference(self, plan: TrunkPlan, step: int, j: int) -> tuple:
        g, v, a = plan.step(step)
        tau = j * self.replan.sample_period_s
        return g + v * tau + 0.5 * a * tau * tau, v + a * tau, a

    def _replan(self, time_s, motor_state):
        step = 1 if self.count >= self.replan.replan_samples else 0
        committed = self.current.step(step)[2]
        prev = self.current.trunk_motor_rad
        nominal = np.append(prev[step:], np.full(step, prev[-1]))
        speeds = self.current.trunk_speed_motor_rad_s
        nominal_speed = np.append(speeds[step:], np.zeros(step))
        rp = self.replan
        # The estimate's slope over the last step, and the push it predicts now.
        slope = (self.force_N - self.records[-1].force_N) / rp.step_s if self.records else 0.0
        now = self.force_N + slope * rp.lag_s
        t = np.arange(rp.horizon_steps + 1) * rp.step_s
        if rp.predictor == "hold":
            force = np.full(len(t), now)
        elif rp.predictor == "linear":
            force = now + slope * t
        else:
            force = np.vstack(
                (np.full(len(t), now), now + max(slope, 0.0) * t, np.where(t > 0, 0.0, now))
            )
        start = np.array(motor_state, dtype=float)
        if rp.plan_from == "reference":
            g, v, _ = self.current.step(step)
            start[1], start[4] = g, v
        plan = self.planner.plan(
            time_s, start, force, committed, nominal, nominal_speed, warm_start=self.current
        )
        if plan is None:
            # Keep the plan being applied, one step on.
            self.records.append(ReplanRecord(float(time_s), self.force_N, math.nan, math.nan))
            g = np.append(prev[step:], np.full(step, prev[-1]))
            v = np.append(self.current.trunk_speed_motor_rad_s[step:], np.zeros(step))
            a = np.append(self.current.trunk_acceleration_motor_rad_s2[step:], np.zeros(step))
            plan = TrunkPlan(float(time_s), self.current.step_s, g, v, a, math.nan, math.nan)
        else:
            self.records.append(
                ReplanRecord(float(time_s), self.force_N, plan.margin, plan.overload_V)
            )
        self.next = plan


@dataclass(frozen=True)
class ReplanRun:
    """One push under the re-planning loop."""

    impulse_N_s: float
    rotated: bool
    rotation_time_s: float  # nan when the foot stayed flat
    max_abs_true_zmp: float
    log: np.ndarray  # the compiled loop's log rows (LOG_ROWS, k), one column per sample
    records: tuple  # ReplanRecord per re-plan
    # The estimate at every logged sample (on a run to its end, not the last: the loop ends
    # before it would read it).
    force_estimate_N: np.ndarray


def run_replanning(
    fast,
    push,
    duration_s: float,
    replan: ReplanParams | None = None,
    *,
    stop_on_rotation: bool = True,
) -> ReplanRun:
    """``push`` (a ``TrunkPush``) on the compiled cascade ``fast``
    (:class:`~biped_zmp.simulation.single_support_fast.FastSingleSupport`, ZMP loop open)
    with the re-planning loop's plan as the inner loop's trunk reference, for
    ``duration_s``: run in chunks of one plan step, logged at every inner-loop sample (the
    estimator's input), stopped at the first rotation with ``stop_on_rotation``."""
    replan = ReplanParams() if replan is None else replan
    T = float(fast.config.inner_loop.sample_period_s)
    if fast.config.closed_loop:
        fail("fast", "the compiled cascade with the ZMP loop open (closed_loop=False)", "closed")
    if abs(replan.sample_period_s - T) > 1e-15:
        fail("ReplanParams.sample_period_s", f"the inner loop's {T} s", replan.sample_period_s)
    check_number("duration_s", duration_s, 0.0, 100.0, lo_open=True, unit="s")
    cfg = fast.config
    sensors = ForceSensorParams(foot=cfg.params.foot) if cfg.sensors is None else cfg.sensors
    rest = fast.initial_motor_state()
    loop = ReplanningLoop(cfg.params, sensors, replan, rest)
    R, h = replan.replan_samples, replan.step_s
    total = int(round(duration_s / T))
    program = np.zeros((3, total // R + 2))
    state = np.zeros(fast.resume_state_size())
    chunks, estimates, status = [], [], 0
    zmp, motors, m = 0.0, rest, 0
    while m < total:
        # The sample that opens the chunk: its reference is the program's entry there.
        program[:, m // R] = loop.sample(m * T, zmp, motors)
        estimates.append(loop.force_N)
        end = min(m + R, total)
        rows, status = fast.run_chunk(
            push,
            end * T,
            state,
            trunk_program=(h, program),
            stop_on_rotation=stop_on_rotation,
            log_period_s=T,
        )
        chunks.append(rows)
        for c in range(rows.shape[1]):
            j = int(round(rows[0, c] / T))
            if j == end:
                zmp, motors = rows[2, c], rows[3:9, c]  # the next chunk's first sample
            elif j > m:
                loop.sample(rows[0, c], rows[2, c], rows[3:9, c])
                estimates.append(loop.force_N)
        if status:
            break
        m = end
    log = np.hstack(chunks)
    rotated = bool(state[RESUME_MODE_STATE + 2] > 0)
    return ReplanRun(
        float(push.impulse_N_s),
        rotated,
        float(state[RESUME_MODE_STATE + 3]) if rotated else math.nan,
        float(np.max(np.abs(log[1]))),
        log,
        tuple(loop.records),
        np.array(estimates[: log.shape[1]]),
    )
