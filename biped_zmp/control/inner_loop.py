"""Inner loop: the variable-structure (sliding-mode) motor controller, eqs. 4-8, section 8.

Control law (eqs. 4-8 with the section-8 prototype values)::

    e      = gamma - gamma_r                                    [motor rad]
    phi_i  = lambda_i e_i + e_i_dot                             [motor rad/s]  (eq. 8)
    U_hat  = Psi_hat gamma_r_ddot + Phi_hat gamma_r_dot
             + Upsilon_hat gamma_r_dot^2 + Delta_hat            [V]            (eq. 5)
    v_i    = sat(phi_i / s_a,i)  (= phi_i/|phi_i| outside the boundary layer)   (eq. 7)
    U      = U_hat - E_RK k_l phi - E_RK k_s v(phi)             [V]            (eqs. 4, 6)
    U_out  = clip(U, -U_max, U_max), held for one sample (zero-order hold)

with E_RK = diag(0.22, 0.22), k_l = diag(37.5, 22.5), k_s = diag(10, 10),
s_a = (20, 20), Lambda = diag(15, 25) and a 0.9 ms sample.  The controller reads only the
estimated model (:class:`~biped_zmp.paper.estimated_model.EstimatedMotorModel`); U_hat's matrices
are evaluated at the *reference* configuration gamma_r (a pure feedforward, "U_hat(reference)";
eq. 5 does not print the argument; at the sub-motor-rad errors seen here the choice changes
U_hat by a few mV, against a +-U_max chatter).

The 0.9 ms question (PAPER.md section 8, last note) and the amplifier limit
---------------------------------------------------------------------------
Numbers from ``analysis/inner_loop_sampling.py`` (printed gains, printed model as the plant,
trunk tracking ``270 + 50 sin(t)`` motor rad, ankle held at 50).

* **The linear sampled loop diverges.**  Inside the boundary layer the speed gain is
  ``E_RK (k_l + k_s/s_a) = (8.36, 5.06) V s/rad``; with ``Psi_hat(centre) =
  [[7.21e-4, 3.40e-4], [3.40e-4, 1.12e-3]] V s^2/rad`` the continuous speed-loop rates are
  ``eig(Psi^-1 (K + Phi)) = (4.2e3, 1.47e4) rad/s``, ``Ts x rate = (3.8, 13.2)``.  The
  zero-order-hold closed loop has spectral radius **11.9** (eigenvalue -11.9: a
  sign-alternating mode at the Nyquist frequency 556 Hz); without saturation the speed error
  grows 1e-3 -> 20 -> 1e8 rad/s in 2, 6, 10 samples.
* **A larger inertia would fix it, but is implausible.**  The loop becomes stable when the
  whole Psi is scaled by **6.6** (6.7 at +200 motor rad), i.e. rotor + gear inertia
  1.8e-5 kg m^2 instead of 2.6e-6, a mechanical time constant J R/(k_t k_e) of 180 ms for
  the 4 ohm, 0.02 N m/A motor instead of 26 ms; equivalently the gains divided by 6.6, or a
  sample period of 0.149 ms instead of 0.9 ms.
* **Armature dynamics do not fix it.**  A first-order armature lag L/R (back-EMF moved into
  the circuit) lowers the spectral radius (10.4 at 0.1 ms, 1.9 at 1 ms) but it stays above 1
  for every L/R up to 10 ms (1.20).
* **The amplifier's voltage limit does.**  With ``|U| <= U_max`` the loop cannot diverge:
  the unstable mode grows until U saturates and then settles into a bounded quasi-sliding
  band, U switching between +-U_max at nearly every sample (period-2 chatter at 556 Hz,
  96-99 % of ankle samples saturated).  The band scales with U_max (ankle e_dot about
  ``Ts/2 |Psi^-1 (-1, 1)| U_max = 0.95 rad/s per volt``); tracking stays good because the
  position integrates the alternating speed error:

  ======  ==============  ===============  ===============  ==============  =========
  U_max   rms e_2 / 50    max|e| ank/trk   max|e_dot|       max|phi|        i_rms (A)
  (V)     (%)             (motor rad)      (rad/s)          (rad/s)         ank/trk
  ======  ==============  ===============  ===============  ==============  =========
  6       0.13            0.27 / 0.10      12.8 / 8.9       10.9 / 8.5      1.5 / 1.3
  12      0.32            0.60 / 0.22      25.8 / 17.4      21.6 / 15.6     2.9 / 2.8
  24      0.78            1.26 / 0.48      39.3 / 25.2      42.7 / 29.8     5.9 / 5.7
  48      1.71            2.48 / 0.96      60.3 / 45.9      85.2 / 58.4     11.8 / 11.6
  ======  ==============  ===============  ===============  ==============  =========

  (i_rms: armature current of the lead's motor, (U - k_e gamma_dot)/R with R = 4 ohm.)
  ``|phi|`` stays inside the printed boundary layer s_a = 20 for U_max <= 10 V (18.0 / 13.2);
  at 12 V the trunk stays inside (15.6) and the ankle leaves it on 6 % of the samples, by at
  most 8 % (21.6); at 18 V and above both leave it on 20-60 % of the samples.

**Decision: keep every printed value; the amplifier saturates at U_max = 12 V**
(:data:`DEFAULT_VOLTAGE_LIMIT_V`).  Reasons: (1) the saturation reading is the only one of the
three that makes the printed gains work at 0.9 ms without changing a printed number; (2) the
motor constants fit a 12 V motor (k_e = 0.02 V s/rad: no-load speed 600 rad/s = 5700 rpm
and 3 A stall current at 12 V; 24 V would mean 11500 rpm at the gearhead input); (3) the
printed boundary layer s_a = 20 rad/s is about the chatter band a 12 V limit produces
(max |phi| 21.6 / 15.6), as if it had been sized to the band on the hardware, whereas 24 V
would need s_a of about 43; (4) the paper's own description (joint errors attracted to a
"quasi-sliding band" that one state leaves under a large disturbance and returns to) is that
of a chattering saturated loop, not of a linear one.

Caveats the reading implies: the command is a +-U_max square wave at 556 Hz nearly all the
time, so (inductance neglected) the armature carries about U_max/R RMS whatever the task:
2.9 A (ankle) and 2.8 A (trunk) at 12 V, 30-35 W of copper loss per motor; a real armature
inductance only partly filters it (an L/R of 0.1 ms is small against the 0.9 ms
half-period).  The band is
inversely proportional to the inertia the motor actually sees: with half the printed inertia
the 12 V band doubles (ankle max |phi| 44), with twice the inertia it halves (10.1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pydrake.math as drake_math
from pydrake.common.containers import namedview
from pydrake.systems.framework import LeafSystem_
from pydrake.systems.primitives import Adder, ConstantVectorSource, Multiplexer, Sine
from pydrake.systems.scalar_conversion import TemplateSystem

from biped_zmp.paper.estimated_model import EstimatedMotorModel, _require

#: Layout of the ``motor_reference`` port [motor rad, motor rad/s, motor rad/s^2].
MotorReference = namedview("MotorReference", [
    "gamma_r1_rad", "gamma_r2_rad", "gamma_r1_dot_rad_per_s", "gamma_r2_dot_rad_per_s",
    "gamma_r1_ddot_rad_per_s2", "gamma_r2_ddot_rad_per_s2"])

#: Layout of the ``sliding_variables`` port: phi_i = lambda_i e_i + e_i_dot [motor rad/s].
SlidingVariables = namedview("SlidingVariables", ["phi1_rad_per_s", "phi2_rad_per_s"])

#: The amplifier voltage limit chosen by ``analysis/inner_loop_sampling.py`` (see above).
DEFAULT_VOLTAGE_LIMIT_V = 12.0


def _finite(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class SlidingModeGains:
    """Gains of the sliding-mode inner loop (section 8 prototype values by default).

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
    sample_period_s: float = 0.9e-3
    voltage_limit_V: float = DEFAULT_VOLTAGE_LIMIT_V

    def __post_init__(self):
        for name in ("e_rk", "k_l", "k_s", "s_a", "lam"):
            value = getattr(self, name)
            ok = (isinstance(value, (tuple, list)) and len(value) == 2
                  and all(_finite(v) and v > 0 for v in value))
            _require(ok, f"SlidingModeGains.{name}", "two finite numbers > 0", value)
        _require(_finite(self.sample_period_s) and self.sample_period_s > 0,
                 "SlidingModeGains.sample_period_s", "a finite number of seconds > 0",
                 self.sample_period_s)
        v = self.voltage_limit_V
        _require(isinstance(v, (int, float)) and not isinstance(v, bool)
                 and not math.isnan(v) and v > 0, "SlidingModeGains.voltage_limit_V",
                 "a number of volts > 0 (math.inf for no saturation)", v)

    def linear_speed_gain_V_s_per_rad(self) -> tuple[float, float]:
        """Gain on phi inside the boundary layer, ``E_RK (k_l + k_s / s_a)`` [V s/rad]."""
        return tuple(e * (kl + ks / sa) for e, kl, ks, sa in
                     zip(self.e_rk, self.k_l, self.k_s, self.s_a))


@TemplateSystem.define("SlidingModeController_")
def SlidingModeController_(T):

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
            Default: the paper's section-8 values and :data:`DEFAULT_VOLTAGE_LIMIT_V`.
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

        def _construct(self, gains: SlidingModeGains | None = None,
                       model: EstimatedMotorModel | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            self._gains = SlidingModeGains() if gains is None else gains
            _require(isinstance(self._gains, SlidingModeGains), "SlidingModeController.gains",
                     "a SlidingModeGains", type(self._gains).__name__)
            self._model = EstimatedMotorModel() if model is None else model
            _require(hasattr(self._model, "motor_terms"), "SlidingModeController.model",
                     "an object with motor_terms(gamma1, gamma2, sin, cos)", self._model)
            g = self._gains
            # Precomputed scalars for the per-sample callback.
            self._lam1, self._lam2 = float(g.lam[0]), float(g.lam[1])
            self._kl1 = float(g.e_rk[0] * g.k_l[0])
            self._kl2 = float(g.e_rk[1] * g.k_l[1])
            self._ks1 = float(g.e_rk[0] * g.k_s[0])
            self._ks2 = float(g.e_rk[1] * g.k_s[1])
            self._inv_sa1, self._inv_sa2 = 1.0 / g.s_a[0], 1.0 / g.s_a[1]
            self._umax = float(g.voltage_limit_V)
            if T == float:
                self._sin, self._cos = math.sin, math.cos
                self._min, self._max = min, max
            else:
                self._sin, self._cos = drake_math.sin, drake_math.cos
                self._min, self._max = drake_math.min, drake_math.max

            self._ref_port = self.DeclareVectorInputPort("motor_reference", 6)
            self._state_port = self.DeclareVectorInputPort("motor_state", 4)
            self._u_index = self.DeclareDiscreteState(2)
            self._phi_index = self.DeclareDiscreteState(2)
            self.DeclarePeriodicDiscreteUpdateEvent(
                period_sec=g.sample_period_s, offset_sec=0.0, update=self._update)
            self._u_port = self.DeclareStateOutputPort("motor_voltage_V", self._u_index)
            self._phi_port = self.DeclareStateOutputPort("sliding_variables", self._phi_index)

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, gains=other._gains, model=other._model, converter=converter)

        # ---------------------------------------------------------------- accessors
        def get_motor_reference_input_port(self):
            return self._ref_port

        def get_motor_state_input_port(self):
            return self._state_port

        def get_motor_voltage_output_port(self):
            return self._u_port

        def get_sliding_variables_output_port(self):
            return self._phi_port

        @property
        def gains(self) -> SlidingModeGains:
            return self._gains

        @property
        def model(self):
            return self._model

        # -------------------------------------------------------------------- law
        def control(self, reference, state):
            """Eqs. 4-8 for one sample: returns ``(u1, u2, phi1, phi2)`` (u saturated)."""
            gr1, gr2, gr1d, gr2d, gr1dd, gr2dd = reference
            g1, g2, g1d, g2d = state
            if isinstance(g1, np.ndarray):  # the batched path: one entry per copy
                sin, cos, mn, mx = np.sin, np.cos, np.minimum, np.maximum
            else:
                sin, cos, mn, mx = self._sin, self._cos, self._min, self._max
            t = self._model.motor_terms(gr1, gr2, sin, cos)
            uh1 = (t.psi11 * gr1dd + t.psi12 * gr2dd + t.phi11 * gr1d + t.phi12 * gr2d
                   + t.ups11 * gr1d * gr1d + t.ups12 * gr2d * gr2d + t.delta1)
            uh2 = (t.psi21 * gr1dd + t.psi22 * gr2dd + t.phi21 * gr1d + t.phi22 * gr2d
                   + t.ups21 * gr1d * gr1d + t.ups22 * gr2d * gr2d + t.delta2)
            phi1 = self._lam1 * (g1 - gr1) + (g1d - gr1d)
            phi2 = self._lam2 * (g2 - gr2) + (g2d - gr2d)
            v1 = mx(-1.0, mn(1.0, phi1 * self._inv_sa1))
            v2 = mx(-1.0, mn(1.0, phi2 * self._inv_sa2))
            u1 = uh1 - self._kl1 * phi1 - self._ks1 * v1
            u2 = uh2 - self._kl2 * phi2 - self._ks2 * v2
            lim = self._umax
            if lim != math.inf:
                u1 = mx(-lim, mn(lim, u1))
                u2 = mx(-lim, mn(lim, u2))
            return u1, u2, phi1, phi2

        def _update(self, context, discrete_state):
            u1, u2, phi1, phi2 = self.control(self._ref_port.Eval(context),
                                              self._state_port.Eval(context))
            discrete_state.get_mutable_vector(self._u_index).SetFromVector(
                np.array([u1, u2]))
            discrete_state.get_mutable_vector(self._phi_index).SetFromVector(
                np.array([phi1, phi2]))

    return Impl


SlidingModeController = SlidingModeController_[None]  # the float instantiation


def add_sinusoidal_motor_reference(builder, *, centre_rad, amplitude_rad,
                                   frequency_rad_per_s, phase_rad=(0.0, 0.0)):
    """Add a ``motor_reference`` source ``centre + amplitude sin(w t + phase)`` (C++ only).

    Built from pydrake ``Sine`` (value and its two exact derivatives), a ``Multiplexer``
    and an ``Adder`` with a constant offset; returns the 6-vector output port (layout
    :data:`MotorReference`).
    """
    sine = builder.AddNamedSystem("motor_reference_sine", Sine(
        np.asarray(amplitude_rad, dtype=float), np.asarray(frequency_rad_per_s, dtype=float),
        np.asarray(phase_rad, dtype=float)))
    mux = builder.AddNamedSystem("motor_reference_mux", Multiplexer([2, 2, 2]))
    for i in range(3):
        builder.Connect(sine.get_output_port(i), mux.get_input_port(i))
    offset = builder.AddNamedSystem("motor_reference_centre", ConstantVectorSource(
        np.array([centre_rad[0], centre_rad[1], 0.0, 0.0, 0.0, 0.0])))
    adder = builder.AddNamedSystem("motor_reference", Adder(2, 6))
    builder.Connect(mux.get_output_port(0), adder.get_input_port(0))
    builder.Connect(offset.get_output_port(0), adder.get_input_port(1))
    return adder.get_output_port(0)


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
        return float(np.max(np.abs(np.linalg.eigvals(self.closed_loop))))


def sampled_loop(gains: SlidingModeGains | None = None, plant_model=None,
                 gamma0=None, electrical_time_constant_s: float = 0.0,
                 back_emf_V_s_per_rad: float = 0.02) -> SampledLoop:
    """Linearise eq. 3 (``plant_model``) at rest at ``gamma0`` and close the sampled loop.

    The plant's linearisation comes from Drake's ``FirstOrderTaylorApproximation`` of a
    :class:`~biped_zmp.model.motor_space_plant.MotorSpacePlant` (no saturation).  The controller is
    its linear part inside the boundary layer: ``U = -E_RK (k_l + k_s/s_a) (Lambda e + e_dot)``
    (U_hat is a feedforward and does not change stability).

    With ``electrical_time_constant_s`` = L/R > 0 the armature circuit is added: the motor
    torque in volts ``w = R i`` obeys ``(L/R) dw/dt = U - k_e gamma_dot - w`` and replaces U in
    eq. 3, whose damping keeps only the friction part ``Phi - k_e``
    (``back_emf_V_s_per_rad`` = k_e, the lead's 0.02 V s/rad).  The state is then
    ``(e, e_dot, w)``.
    """
    from scipy.linalg import expm
    from pydrake.systems.primitives import FirstOrderTaylorApproximation
    from biped_zmp.model.motor_space_plant import MotorSpacePlant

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
