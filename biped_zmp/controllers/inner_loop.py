"""Inner loop: the variable-structure (sliding-mode) motor controller (Caballero et al. 2004,
sec. 8, eqs. 4-8).

:class:`SlidingModeController` is the sampled law with the printed gains, a zero-order-held
output and the amplifier's 12 V saturation; :func:`add_sinusoidal_motor_reference` feeds it a
motor sinusoid; :func:`build_inner_loop_study` closes it around the estimated motor-space plant
(:class:`~biped_zmp.model.motor_space_plant.MotorSpacePlant`) and :func:`sampled_loop` is its
linear sampled analysis.  The law, and why the printed gains need the voltage limit at the
0.9 ms sample time, are in ``docs/inner_loop.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from pydrake.common.containers import namedview
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem_
from pydrake.systems.primitives import (
    Adder,
    ConstantVectorSource,
    FirstOrderTaylorApproximation,
    LogVectorOutput,
    Multiplexer,
    Sine,
)
from scipy.linalg import expm

from biped_zmp.model.motor_space_plant import MotorSpacePlant, MotorState
from biped_zmp.model.params import AMPLIFIER_VOLTAGE_LIMIT_V
from biped_zmp.paper.equations import SAMPLE_PERIOD_S
from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.scalar import DRAKE_MATH, FLOAT_MATH, NUMPY_MATH, backend_name, rebind
from biped_zmp.util.validation import check_positive, fail, is_number, require

__all__ = [
    "MotorReference",
    "DEFAULT_VOLTAGE_LIMIT_V",
    "SlidingModeGains",
    "SlidingModeConstants",
    "EstimatedModelConstants",
    "sliding_mode_constants",
    "estimated_model_constants",
    "estimated_motor_terms",
    "ankle_motor_trig",
    "estimated_motor_terms_at",
    "sliding_mode_law",
    "CORE_FUNCTIONS",
    "SlidingModeController",
    "SlidingModeController_",
    "add_sinusoidal_motor_reference",
    "InnerLoopStudy",
    "build_inner_loop_study",
    "tracking_metrics",
    "SampledLoop",
    "sampled_loop",
]

# The float backend of the law's core (other backends rebind these names,
# biped_zmp.util.scalar.rebind).
sin, cos = FLOAT_MATH["sin"], FLOAT_MATH["cos"]
fmin, fmax = FLOAT_MATH["fmin"], FLOAT_MATH["fmax"]
_INF = math.inf

#: Layout of the ``motor_reference`` port [motor rad, motor rad/s, motor rad/s^2].
MotorReference = namedview(
    "MotorReference",
    [
        "gamma_r1_rad",
        "gamma_r2_rad",
        "gamma_r1_dot_rad_per_s",
        "gamma_r2_dot_rad_per_s",
        "gamma_r1_ddot_rad_per_s2",
        "gamma_r2_ddot_rad_per_s2",
    ],
)

#: The amplifier voltage limit (``docs/inner_loop.md``).
DEFAULT_VOLTAGE_LIMIT_V = AMPLIFIER_VOLTAGE_LIMIT_V


def _finite(x) -> bool:
    return is_number(x) and math.isfinite(x)


@dataclass(frozen=True)
class SlidingModeGains:
    """Gains of the sliding-mode inner loop (the printed sec. 8 values by default).

    Parameters
    ----------
    e_rk : (float, float)
        Diagonal of E_RK [V s/rad]; multiplies both ``k_l phi`` and ``k_s v``.
    k_l : (float, float)
        Diagonal of k_l [-]; ``E_RK k_l`` is the linear gain on phi [V s/rad].
    k_s : (float, float)
        Diagonal of k_s [rad/s]; ``E_RK k_s`` is the switching amplitude [V].
    s_a : (float, float)
        Boundary-layer half-widths on phi [motor rad/s] (printed "[2020]").
    lam : (float, float)
        Lambda's diagonal [1/s]: phi_i = lam_i e_i + e_i_dot.
    sample_period_s : float
        Controller sample period, 0.9e-3 s.
    voltage_limit_V : float
        Output saturation |U_i| <= U_max [V] (the amplifier's); ``math.inf`` for none.
    """

    e_rk: tuple[float, float] = (0.22, 0.22)  # V s/rad
    k_l: tuple[float, float] = (37.5, 22.5)  # dimensionless
    k_s: tuple[float, float] = (10.0, 10.0)  # rad/s
    s_a: tuple[float, float] = (20.0, 20.0)  # motor rad/s
    lam: tuple[float, float] = (15.0, 25.0)  # 1/s
    sample_period_s: float = SAMPLE_PERIOD_S
    voltage_limit_V: float = DEFAULT_VOLTAGE_LIMIT_V

    def __post_init__(self):
        for name in ("e_rk", "k_l", "k_s", "s_a", "lam"):
            value = getattr(self, name)
            # k_s = 0 is the law without its switching term K_s v(s) (eq. 6): the
            # counterfactual that tells the sliding-mode attraction from the linear K_l s.
            zero_ok = name == "k_s"
            ok = (
                isinstance(value, (tuple, list))
                and len(value) == 2
                and all(_finite(v) and (v > 0 or (zero_ok and v == 0)) for v in value)
            )
            allowed = "two finite numbers >= 0" if name == "k_s" else "two finite numbers > 0"
            require(ok, f"SlidingModeGains.{name}", allowed, value)
        check_positive("SlidingModeGains.sample_period_s", self.sample_period_s, unit="s")
        v = self.voltage_limit_V
        require(
            is_number(v) and not math.isnan(v) and v > 0,
            "SlidingModeGains.voltage_limit_V",
            "a number of volts > 0 (math.inf for no saturation)",
            v,
        )

    def linear_speed_gain_V_s_per_rad(self) -> tuple[float, float]:
        """Gain on phi inside the boundary layer, ``E_RK (k_l + k_s / s_a)`` [V s/rad]."""
        return tuple(
            e * (kl + ks / sa) for e, kl, ks, sa in zip(self.e_rk, self.k_l, self.k_s, self.s_a)
        )


# --------------------------------------------------------------------------- the float core
class SlidingModeConstants(NamedTuple):
    """:class:`SlidingModeGains` as the law's core uses them."""

    lam1: float  # Lambda [1/s]
    lam2: float
    kl1: float  # E_RK k_l [V s/rad]
    kl2: float
    ks1: float  # E_RK k_s [V]
    ks2: float
    inv_sa1: float  # 1 / s_a [s/motor rad]
    inv_sa2: float
    umax: float  # output limit [V], inf for none


class EstimatedModelConstants(NamedTuple):
    """:class:`~biped_zmp.paper.estimated_model.EstimatedMotorModel` as
    :func:`estimated_motor_terms` uses it."""

    k: float  # R/k_t [V/(N m)]
    n: float  # gear ratio
    centre1: float  # motor centres [motor rad]
    centre2: float
    a1: float  # joint amplitudes [rad]
    a2: float
    m11: float  # reflected link inertia [kg m^2]
    m12: float
    m21: float
    m22: float
    jr: float  # k times the rotor inertia
    damping: float  # Phi_hat's diagonal [V s/rad]
    ku: float  # k / n^2
    u11: float  # Upsilon_hat's mass matrix [kg m^2]
    u12: float
    u21: float
    u22: float
    gt1: float  # gravity torques / n
    gt2: float
    j11: float  # gravity Jacobian
    j12: float
    j21: float
    j22: float


def sliding_mode_constants(gains: SlidingModeGains) -> SlidingModeConstants:
    """The law's constants from ``gains`` (the products its per-sample arithmetic uses)."""
    g = gains
    return SlidingModeConstants(
        float(g.lam[0]),
        float(g.lam[1]),
        float(g.e_rk[0] * g.k_l[0]),
        float(g.e_rk[1] * g.k_l[1]),
        float(g.e_rk[0] * g.k_s[0]),
        float(g.e_rk[1] * g.k_s[1]),
        1.0 / g.s_a[0],
        1.0 / g.s_a[1],
        float(g.voltage_limit_V),
    )


def estimated_model_constants(model: EstimatedMotorModel) -> EstimatedModelConstants:
    """:func:`estimated_motor_terms`'s constants of an ``EstimatedMotorModel``."""
    if type(model) is not EstimatedMotorModel:
        fail(
            "model",
            "an EstimatedMotorModel (the compiled law reads its fields)",
            type(model).__name__,
        )
    k, n = model.torque_to_voltage_V_per_N_m, model.gear_ratio
    (m11, m12), (m21, m22) = model.reflected_link_inertia_kg_m2
    (u11, u12), (u21, u22) = model.quadratic_mass_matrix_kg_m2
    (j11, j12), (j21, j22) = model.gravity_jacobian
    return EstimatedModelConstants(
        float(k),
        float(n),
        float(model.motor_centre_rad[0]),
        float(model.motor_centre_rad[1]),
        float(model.joint_amplitude_rad[0]),
        float(model.joint_amplitude_rad[1]),
        float(m11),
        float(m12),
        float(m21),
        float(m22),
        float(k * model.rotor_inertia_kg_m2),
        float(model.damping_V_s_per_rad),
        float(k / (n * n)),
        float(u11),
        float(u12),
        float(u21),
        float(u22),
        float(model.gravity_torque_N_m[0] / n),
        float(model.gravity_torque_N_m[1] / n),
        float(j11),
        float(j12),
        float(j21),
        float(j22),
    )


def estimated_motor_terms(E, gamma1, gamma2):
    """The 14 entries of Psi_hat, Phi_hat, Upsilon_hat and Delta_hat (the order of
    :class:`~biped_zmp.paper.estimated_model.MotorTerms`), operation for operation
    :meth:`EstimatedMotorModel.motor_terms`, as a tuple."""
    s1, c1, g1 = ankle_motor_trig(E, gamma1)
    return estimated_motor_terms_at(E, s1, c1, g1, gamma2)


def ankle_motor_trig(E, gamma1):
    """What :func:`estimated_motor_terms` takes from the ankle's motor angle alone: the sine
    and cosine of its joint coordinate and its gravity term (a caller whose ankle reference
    holds still computes them once)."""
    x1 = (gamma1 - E.centre1) / E.n
    s1 = sin(x1)
    c1 = cos(x1)
    g1 = E.gt1 * sin(E.a1 * s1)
    return s1, c1, g1


def estimated_motor_terms_at(E, s1, c1, g1, gamma2):
    """:func:`estimated_motor_terms` from :func:`ankle_motor_trig`'s ``(s1, c1, g1)``."""
    x2 = (gamma2 - E.centre2) / E.n
    s2 = sin(x2)
    c2 = cos(x2)
    k = E.k
    psi11 = k * c1 * E.m11 * c1 + E.jr
    psi12 = k * c1 * E.m12 * c2
    psi21 = k * c2 * E.m21 * c1
    psi22 = k * c2 * E.m22 * c2 + E.jr
    d = E.damping
    l1 = E.a1 * c1  # left diag(c1/6, c2/2)
    l2 = E.a2 * c2
    r1 = E.a1 * s1  # right diag(s1/6, s2/2)
    r2 = E.a2 * s2
    ups11 = E.ku * l1 * E.u11 * r1
    ups12 = E.ku * l1 * E.u12 * r2
    ups21 = E.ku * l2 * E.u21 * r1
    ups22 = E.ku * l2 * E.u22 * r2
    # Link angles theta_1 = q_1, theta_2 = q_1 + q_2 (no platform tilt; g1 = G_1 sin q_1).
    q1 = E.a1 * s1
    q2 = E.a2 * s2
    g2 = E.gt2 * sin(q1 + q2)
    delta1 = -k * c1 * (E.j11 * g1 + E.j12 * g2)
    delta2 = -k * c2 * (E.j21 * g1 + E.j22 * g2)
    return (psi11, psi12, psi21, psi22, d, 0.0, 0.0, d, ups11, ups12, ups21, ups22, delta1, delta2)


def sliding_mode_law(G, terms, gr1, gr2, gr1d, gr2d, gr1dd, gr2dd, g1, g2, g1d, g2d):
    """Eqs. 4-8 for one sample: ``(u1, u2, phi1, phi2)``, u saturated at ``G.umax``.

    ``terms``: the estimated model's 14 entries at the reference (MotorTerms order);
    ``gr*``: the reference and its two derivatives, ``g*``: the motor state.
    """
    (
        psi11,
        psi12,
        psi21,
        psi22,
        phi11,
        phi12,
        phi21,
        phi22,
        ups11,
        ups12,
        ups21,
        ups22,
        delta1,
        delta2,
    ) = terms
    uh1 = (
        psi11 * gr1dd
        + psi12 * gr2dd
        + phi11 * gr1d
        + phi12 * gr2d
        + ups11 * gr1d * gr1d
        + ups12 * gr2d * gr2d
        + delta1
    )
    uh2 = (
        psi21 * gr1dd
        + psi22 * gr2dd
        + phi21 * gr1d
        + phi22 * gr2d
        + ups21 * gr1d * gr1d
        + ups22 * gr2d * gr2d
        + delta2
    )
    phi1 = G.lam1 * (g1 - gr1) + (g1d - gr1d)
    phi2 = G.lam2 * (g2 - gr2) + (g2d - gr2d)
    v1 = fmax(-1.0, fmin(1.0, phi1 * G.inv_sa1))
    v2 = fmax(-1.0, fmin(1.0, phi2 * G.inv_sa2))
    u1 = uh1 - G.kl1 * phi1 - G.ks1 * v1
    u2 = uh2 - G.kl2 * phi2 - G.ks2 * v2
    lim = G.umax
    if lim != _INF:
        u1 = fmax(-lim, fmin(lim, u1))
        u2 = fmax(-lim, fmin(lim, u2))
    return u1, u2, phi1, phi2


#: The law's core functions, for :func:`biped_zmp.util.scalar.rebind`.
CORE_FUNCTIONS = (
    ankle_motor_trig,
    estimated_motor_terms_at,
    estimated_motor_terms,
    sliding_mode_law,
)
_MATH = {"float": FLOAT_MATH, "numpy": NUMPY_MATH, "drake": DRAKE_MATH}
_BACKENDS = {kind: rebind(CORE_FUNCTIONS, names) for kind, names in _MATH.items()}
# What SlidingModeController.control picks for floats, bound once for the per-sample update.
_FLOAT_SIN, _FLOAT_COS = FLOAT_MATH["sin"], FLOAT_MATH["cos"]
_FLOAT_LAW = _BACKENDS["float"].sliding_mode_law


@template_system("SlidingModeController_", __name__)
def SlidingModeController_(T):
    """Scalar-type template of :class:`SlidingModeController`."""

    class Impl(LeafSystem_[T]):
        """Sampled sliding-mode motor controller (eqs. 4-8) with a held, saturated output.

        .. pydrake_system::

            name: SlidingModeController
            input_ports:
            - motor_reference
            - motor_state
            output_ports:
            - motor_voltage_V
            - sliding_variables

        Parameters
        ----------
        gains : SlidingModeGains, optional
            Default: the printed sec. 8 values and :data:`DEFAULT_VOLTAGE_LIMIT_V`.
        model : EstimatedMotorModel-like, optional
            The estimated model used for U_hat (default: the printed estimate).

        Notes
        -----
        * ``motor_reference`` (6), layout :data:`MotorReference`: gamma_r, gamma_r_dot,
          gamma_r_ddot for both motors.
        * ``motor_state`` (4), layout :data:`~biped_zmp.model.motor_space_plant.MotorState`.
        * ``motor_voltage_V`` (2) [V]: U saturated at ``gains.voltage_limit_V``, computed at
          each sample ``t_k = k Ts`` (first at t = 0) and held until the next (discrete
          state, zero-order hold).
        * ``sliding_variables`` (2) [motor rad/s]: phi as computed at the last sample.

        Both outputs come from discrete state (``DeclareStateOutputPort``, whose only
        prerequisite is that state group), so the system has no direct feedthrough and can
        close a loop around a plant.  Both are zero before the first sample.
        """

        def _construct(
            self,
            gains: SlidingModeGains | None = None,
            model: EstimatedMotorModel | None = None,
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            self._gains = SlidingModeGains() if gains is None else gains
            require(
                isinstance(self._gains, SlidingModeGains),
                "SlidingModeController.gains",
                "a SlidingModeGains",
                type(self._gains).__name__,
            )
            self._model = EstimatedMotorModel() if model is None else model
            require(
                hasattr(self._model, "motor_terms"),
                "SlidingModeController.model",
                "an object with motor_terms(gamma1, gamma2, sin, cos)",
                self._model,
            )
            g = self._gains
            self._core = sliding_mode_constants(g)

            self._ref_port = self.DeclareVectorInputPort("motor_reference", 6)
            self._state_port = self.DeclareVectorInputPort("motor_state", 4)
            self._u_index = self.DeclareDiscreteState(2)
            self._phi_index = self.DeclareDiscreteState(2)
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=g.sample_period_s, offset_sec=0.0, update=self._update
            )
            self._u_port = self.DeclareStateOutputPort("motor_voltage_V", self._u_index)
            self._phi_port = self.DeclareStateOutputPort("sliding_variables", self._phi_index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, gains=other._gains, model=other._model, converter=converter)

        # ---------------------------------------------------------------- accessors
        def get_motor_reference_input_port(self):
            """Input port ``motor_reference`` (6), layout :data:`MotorReference`."""
            return self._ref_port

        def get_motor_state_input_port(self):
            """Input port ``motor_state`` (4), layout
            :data:`~biped_zmp.model.motor_space_plant.MotorState`."""
            return self._state_port

        def get_motor_voltage_output_port(self):
            """Output port ``motor_voltage_V`` (2) [V], held and saturated."""
            return self._u_port

        def get_sliding_variables_output_port(self):
            """Output port ``sliding_variables`` (2), phi_1, phi_2 [motor rad/s]."""
            return self._phi_port

        @property
        def gains(self) -> SlidingModeGains:
            """The controller's gains."""
            return self._gains

        @property
        def model(self):
            """The estimated model used for U_hat."""
            return self._model

        # -------------------------------------------------------------------- law
        def control(self, reference, state):
            """Eqs. 4-8 for one sample: returns ``(u1, u2, phi1, phi2)`` (u saturated)."""
            gr1, gr2, gr1d, gr2d, gr1dd, gr2dd = reference
            g1, g2, g1d, g2d = state
            # Floats, AutoDiffXd / Expression, or float arrays (the batched path, one entry per
            # copy: biped_zmp.simulation.batch).
            kind = backend_name(g1)
            math_names = _MATH[kind]
            t = self._model.motor_terms(gr1, gr2, math_names["sin"], math_names["cos"])
            return _BACKENDS[kind].sliding_mode_law(
                self._core, t, gr1, gr2, gr1d, gr2d, gr1dd, gr2dd, g1, g2, g1d, g2d
            )

        def _update(self, context, discrete_state):
            """One sample of eqs. 4-8: the held voltage and the sliding variables."""
            if T is float:
                # Python floats: the same law, several times cheaper than on numpy scalars.
                gr1, gr2, gr1d, gr2d, gr1dd, gr2dd = self._ref_port.Eval(context).tolist()
                g1, g2, g1d, g2d = self._state_port.Eval(context).tolist()
                t = self._model.motor_terms(gr1, gr2, _FLOAT_SIN, _FLOAT_COS)
                u1, u2, phi1, phi2 = _FLOAT_LAW(
                    self._core, t, gr1, gr2, gr1d, gr2d, gr1dd, gr2dd, g1, g2, g1d, g2d
                )
                discrete_state.get_mutable_value(self._u_index)[:] = (u1, u2)
                discrete_state.get_mutable_value(self._phi_index)[:] = (phi1, phi2)
                return
            reference = MotorReference(self._ref_port.Eval(context))
            state = MotorState(self._state_port.Eval(context))
            u1, u2, phi1, phi2 = self.control(reference, state)
            discrete_state.get_mutable_vector(self._u_index).SetFromVector(np.array([u1, u2]))
            discrete_state.get_mutable_vector(self._phi_index).SetFromVector(np.array([phi1, phi2]))

    return Impl


SlidingModeController = SlidingModeController_[None]  # the float instantiation


def add_sinusoidal_motor_reference(
    builder, *, centre_rad, amplitude_rad, frequency_rad_per_s, phase_rad=(0.0, 0.0)
):
    """Add a ``motor_reference`` source ``centre + amplitude sin(w t + phase)`` (C++ only).

    Built from pydrake ``Sine`` (value and its two exact derivatives), a ``Multiplexer``
    and an ``Adder`` with a constant offset; returns the 6-vector output port (layout
    :data:`MotorReference`).
    """
    sine = builder.AddNamedSystem(
        "motor_reference_sine",
        Sine(
            np.asarray(amplitude_rad, dtype=float),
            np.asarray(frequency_rad_per_s, dtype=float),
            np.asarray(phase_rad, dtype=float),
        ),
    )
    mux = builder.AddNamedSystem("motor_reference_mux", Multiplexer([2, 2, 2]))
    for i in range(3):
        builder.Connect(sine.get_output_port(i), mux.get_input_port(i))
    offset = builder.AddNamedSystem(
        "motor_reference_centre",
        ConstantVectorSource(np.array([centre_rad[0], centre_rad[1], 0.0, 0.0, 0.0, 0.0])),
    )
    adder = builder.AddNamedSystem("motor_reference", Adder(2, 6))
    builder.Connect(mux.get_output_port(0), adder.get_input_port(0))
    builder.Connect(offset.get_output_port(0), adder.get_input_port(1))
    return adder.get_output_port(0)


# ------------------------------------------------- the loop on the estimated plant
@dataclass
class InnerLoopStudy:
    """Handles returned by :func:`build_inner_loop_study`."""

    diagram: object
    plant: object
    controller: object
    state_log: object  # motor_state, sampled every controller period
    reference_log: object  # motor_reference (6)
    command_log: object  # motor_voltage_V (2), as held
    sliding_log: object  # sliding_variables (2), as sampled

    def simulate(self, duration_s: float, step_s: float | None = None) -> Simulator:
        """Run from the default context for ``duration_s`` and return the simulator.

        Integration is fixed-step third-order Runge-Kutta with one step per controller
        sample by default (``step_s``); ``docs/inner_loop.md`` says why that is accurate.
        """
        simulator = Simulator(self.diagram)
        step = self.controller.gains.sample_period_s if step_s is None else step_s
        integrator = ResetIntegratorFromFlags(simulator, "runge_kutta3", step)
        integrator.set_fixed_step_mode(True)
        simulator.set_target_realtime_rate(0.0)
        simulator.Initialize()
        simulator.AdvanceTo(duration_s)
        return simulator

    def logs(self, simulator) -> dict:
        """The four logs as numpy arrays: ``t`` [s], ``x`` (4, n), ``r`` (6, n), ``u`` (2, n),
        ``phi`` (2, n).

        All are sampled at ``t_k = k Ts``.  Drake publishes before the discrete update due at
        the same instant, so ``x[:, k]`` and ``r[:, k]`` are the values at ``t_k`` while
        ``u[:, k]`` and ``phi[:, k]`` were computed at ``t_(k-1)`` from ``x[:, k-1]`` and
        ``r[:, k-1]`` (``u[:, k]`` is the voltage held over ``[t_(k-1), t_k)``).
        """
        ctx = simulator.get_context()
        out = {}
        for key, log in (
            ("x", self.state_log),
            ("r", self.reference_log),
            ("u", self.command_log),
            ("phi", self.sliding_log),
        ):
            data = log.FindLog(ctx)
            out["t"] = data.sample_times()
            out[key] = data.data()
        return out


def build_inner_loop_study(
    *,
    gains=None,
    controller_model=None,
    plant_model=None,
    plant_voltage_limit_V: float | None = None,
    amplitude_rad=(0.0, 50.0),
    frequency_rad_per_s=(1.0, 1.0),
    centre_rad=None,
    initial_state=None,
) -> InnerLoopStudy:
    """Sliding-mode inner loop on the estimated :class:`MotorSpacePlant`, tracking a motor
    sinusoid.

    Reference ``gamma_r,i(t) = centre_i + amplitude_i sin(frequency_i t)`` with its exact
    derivatives (pydrake ``Sine`` primitive).

    Parameters
    ----------
    gains : SlidingModeGains, optional
        Controller gains (default: the paper's, with the chosen voltage limit).
    controller_model, plant_model : EstimatedMotorModel-like, optional
        What the controller believes, and what the plant integrates (both default to the
        printed estimate).
    plant_voltage_limit_V : float, optional
        Amplifier saturation in the plant; defaults to ``gains.voltage_limit_V``.
    amplitude_rad, frequency_rad_per_s, centre_rad : pairs
        The reference [motor rad], [rad/s] and its centre (default the crank centres).
    initial_state : 4, optional
        Plant initial state (default: on the reference at t = 0).
    """
    gains = SlidingModeGains() if gains is None else gains
    controller_model = EstimatedMotorModel() if controller_model is None else controller_model
    plant_model = controller_model if plant_model is None else plant_model
    if plant_voltage_limit_V is None:
        plant_voltage_limit_V = gains.voltage_limit_V
    if centre_rad is None:
        centre_rad = tuple(controller_model.motor_centre_rad)
    if initial_state is None:
        initial_state = (
            centre_rad[0],
            centre_rad[1],
            amplitude_rad[0] * frequency_rad_per_s[0],
            amplitude_rad[1] * frequency_rad_per_s[1],
        )

    builder = DiagramBuilder()
    plant = builder.AddNamedSystem(
        "motor_space_plant",
        MotorSpacePlant(
            model=plant_model, voltage_limit_V=plant_voltage_limit_V, initial_state=initial_state
        ),
    )
    controller = builder.AddNamedSystem(
        "sliding_mode_controller", SlidingModeController(gains=gains, model=controller_model)
    )
    reference = add_sinusoidal_motor_reference(
        builder,
        centre_rad=centre_rad,
        amplitude_rad=amplitude_rad,
        frequency_rad_per_s=frequency_rad_per_s,
    )
    builder.Connect(reference, controller.get_motor_reference_input_port())
    builder.Connect(plant.get_motor_state_output_port(), controller.get_motor_state_input_port())
    builder.Connect(
        controller.get_motor_voltage_output_port(), plant.get_motor_voltage_input_port()
    )
    ts = gains.sample_period_s
    state_log = LogVectorOutput(plant.get_motor_state_output_port(), builder, ts)
    reference_log = LogVectorOutput(reference, builder, ts)
    command_log = LogVectorOutput(controller.get_motor_voltage_output_port(), builder, ts)
    sliding_log = LogVectorOutput(controller.get_sliding_variables_output_port(), builder, ts)
    diagram = builder.Build()
    diagram.set_name("inner_loop_study")
    return InnerLoopStudy(
        diagram, plant, controller, state_log, reference_log, command_log, sliding_log
    )


def tracking_metrics(
    logs: dict, *, t_start_s: float, boundary_layer_rad_per_s, voltage_limit_V: float
) -> dict:
    """Summary of an inner-loop run after ``t_start_s`` (logs from :meth:`InnerLoopStudy.logs`).

    Returns per-joint numpy pairs: ``rms_e`` [motor rad], ``max_abs_e`` [motor rad],
    ``max_abs_e_dot`` [motor rad/s], ``max_abs_phi`` [motor rad/s], ``frac_phi_outside``
    (fraction of samples with ``|phi_i| > s_a,i``), ``frac_saturated`` (fraction of samples
    with ``|U_i|`` at the limit), and ``mean_e`` [motor rad].
    """
    t, x, r, u, phi = logs["t"], logs["x"], logs["r"], logs["u"], logs["phi"]
    m = t > t_start_s
    e = x[:2, m] - r[:2, m]
    ed = x[2:, m] - r[2:4, m]
    p = phi[:, m]
    sa = np.asarray(boundary_layer_rad_per_s, dtype=float)[:, None]
    if math.isinf(voltage_limit_V):
        sat = np.zeros(2)
    else:
        sat = np.mean(np.abs(u[:, m]) >= voltage_limit_V * (1 - 1e-12), axis=1)
    return {
        "rms_e": np.sqrt(np.mean(e**2, axis=1)),
        "mean_e": np.mean(e, axis=1),
        "max_abs_e": np.max(np.abs(e), axis=1),
        "max_abs_e_dot": np.max(np.abs(ed), axis=1),
        "max_abs_phi": np.max(np.abs(p), axis=1),
        "frac_phi_outside": np.mean(np.abs(p) > sa, axis=1),
        "frac_saturated": sat,
    }


# ----------------------------------------------------------- linear sampled-loop analysis
@dataclass
class SampledLoop:
    """The linear sampled inner loop about an operating point (inside the boundary layer,
    unsaturated): ``x[k+1] = (Ad - Bd K) x[k]`` with x = (e, e_dot) [motor rad, rad/s]."""

    A: np.ndarray  # continuous plant, 4x4
    B: np.ndarray  # 4x2
    Ad: np.ndarray  # zero-order-hold discretisation at the sample period
    Bd: np.ndarray
    K: np.ndarray  # 2x4 linear feedback, U = -K x
    closed_loop: np.ndarray  # Ad - Bd K

    @property
    def spectral_radius(self) -> float:
        """Largest eigenvalue magnitude of the closed-loop transition matrix."""
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop))))


def sampled_loop(
    gains: SlidingModeGains | None = None,
    plant_model=None,
    gamma0=None,
    electrical_time_constant_s: float = 0.0,
    back_emf_V_s_per_rad: float = 0.02,
) -> SampledLoop:
    """Linearise eq. 3 (``plant_model``) at rest at ``gamma0`` and close the sampled loop.

    The plant's linearisation comes from Drake's ``FirstOrderTaylorApproximation`` of a
    :class:`~biped_zmp.model.motor_space_plant.MotorSpacePlant` (no saturation).  The controller is
    its linear part inside the boundary layer: ``U = -E_RK (k_l + k_s/s_a) (Lambda e + e_dot)``
    (U_hat is a feedforward and does not change stability).

    With ``electrical_time_constant_s`` = L/R > 0 the armature circuit is added: the motor
    torque in volts ``w = R i`` obeys ``(L/R) dw/dt = U - k_e gamma_dot - w`` and replaces U in
    eq. 3, whose damping keeps only the friction part ``Phi - k_e``
    (``back_emf_V_s_per_rad`` = k_e, the prototype motor's 0.02 V s/rad).  The state is then
    ``(e, e_dot, w)``.
    """
    gains = SlidingModeGains() if gains is None else gains
    plant_model = EstimatedMotorModel() if plant_model is None else plant_model
    if gamma0 is None:
        gamma0 = plant_model.motor_centre_rad
    plant = MotorSpacePlant(model=plant_model, voltage_limit_V=math.inf)
    ctx = plant.CreateDefaultContext()
    ctx.SetContinuousState([gamma0[0], gamma0[1], 0.0, 0.0])
    t = plant_model.motor_terms(float(gamma0[0]), float(gamma0[1]))
    plant.get_motor_voltage_input_port().FixValue(ctx, [t.delta1, t.delta2])
    lin = FirstOrderTaylorApproximation(plant, ctx)
    A, B = np.array(lin.A()), np.array(lin.B())
    kv = np.diag(gains.linear_speed_gain_V_s_per_rad())
    K = np.hstack([kv @ np.diag(gains.lam), kv])
    if electrical_time_constant_s > 0:
        tau, ke = electrical_time_constant_s, back_emf_V_s_per_rad
        b_acc = B[2:, :]  # Psi^-1
        A6 = np.zeros((6, 6))
        A6[:4, :4] = A
        A6[2:4, 2:4] += b_acc * ke  # back-EMF moves from Phi into the armature circuit
        A6[2:4, 4:6] = b_acc
        A6[4:6, 2:4] = -ke / tau * np.eye(2)
        A6[4:6, 4:6] = -np.eye(2) / tau
        A = A6
        B = np.vstack([np.zeros((4, 2)), np.eye(2) / tau])
        K = np.hstack([K, np.zeros((2, 2))])
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n] = A
    aug[:n, n:] = B
    phi = expm(aug * gains.sample_period_s)
    Ad, Bd = phi[:n, :n], phi[:n, n:]
    return SampledLoop(A, B, Ad, Bd, K, Ad - Bd @ K)
