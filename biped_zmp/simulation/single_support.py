"""The cascade in single support, and the trunk-impulse study (Caballero et al. 2004, sec. 4).

::

    trunk push --> SingleSupportPlant --load cells--> ForceSensorZmpEstimator --zmp-->
      ZmpHinfController --trunk reference--> SlidingModeController x 2 (0.9 ms) --U--> plant

The outer loop's regulator is designed by :func:`biped_zmp.design.chain.design_regulator`
(eq. 14, then stochastic balanced truncation as eq. 16) on this plant's linearisation, trunk
motor to measured ZMP at the upright posture.  :func:`impulse_study` finds the largest trunk
impulse that the robot takes without foot rotation, open loop (inner loop only) and closed
loop.  Choices and measured numbers: ``docs/single_support.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import lru_cache

import control as ct
import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Linearize,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
)
from scipy.linalg import expm

from biped_zmp.controllers.inner_loop import SlidingModeController, SlidingModeGains
from biped_zmp.controllers.zmp_controller import ZmpControllerParams, ZmpHinfController
from biped_zmp.design.chain import ReducedRegulatorDesign, design_regulator
from biped_zmp.design.weights import MixedSensitivityWeights, PerformanceWeightParameters
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator
from biped_zmp.model.single_support import FLAT, SingleSupportModel, SingleSupportPlant
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.paper import equations as pm
from biped_zmp.paper.estimated_model import MotorTerms
from biped_zmp.simulation.cascade import connect_motor_references
from biped_zmp.simulation.monitors import (
    RunOutcome,
    configure_witness_isolation,
    initialize_and_advance,
)
from biped_zmp.util.validation import (
    check_choice,
    check_non_negative,
    check_number,
    check_positive,
    fail,
)

__all__ = [
    "INNER_LOOP_GAIN_SCALE",
    "single_support_inner_loop_gains",
    "ServoModel",
    "servo_model",
    "design_plant",
    "design_single_support_regulator",
    "inner_loop_spectral_radius",
    "TrunkPush",
    "TrunkPushSource",
    "RotationStop",
    "SingleSupportConfig",
    "SingleSupportDiagram",
    "SingleSupportLog",
    "build_single_support_diagram",
    "ImpulseRun",
    "ImpulseThreshold",
    "ImpulseStudy",
    "run_impulse",
    "largest_survived_impulse",
    "impulse_study",
    "impulse_study_figure",
]

#: E_RK of the single-support inner loop as a fraction of the printed 0.22 (sec. 8).  With
#: the printed gains the rigid robot's 0.9 ms loop has spectral radius 7.0: any push starts a
#: +-12 V limit cycle, which the ankle motor's 0.1 ZMP per volt puts straight into the ZMP;
#: at 0.15 it is 0.987, the fastest mode -0.22 (``docs/single_support.md``).
INNER_LOOP_GAIN_SCALE = 0.15


def single_support_inner_loop_gains(scale: float = INNER_LOOP_GAIN_SCALE) -> SlidingModeGains:
    """The printed sliding-mode gains with E_RK multiplied by ``scale`` (both channels)."""
    check_positive("scale", scale)
    printed = SlidingModeGains()
    return dataclasses.replace(printed, e_rk=tuple(scale * e for e in printed.e_rk))


# ------------------------------------------------------------------------ linear models
@dataclass(frozen=True)
class ServoModel:
    """The flat-foot robot at rest with ideal position servos on the motors.

    True ZMP (normalised) = ``zmp_per_motor_rad . dgamma + zmp_per_motor_rad_s2 . gamma_ddot``
    to first order (the speed term vanishes at rest); ``voltage_model`` is Drake's
    linearisation with the foot coordinate removed (states gamma, gamma_dot; input U).
    """

    motor_angles_rad: tuple
    zmp_per_motor_rad: np.ndarray  # (3) [1 / motor rad]
    zmp_per_motor_rad_s2: np.ndarray  # (3) [1 / (motor rad/s^2)]
    zmp_per_motor_rad_s: np.ndarray  # (3), zero up to rounding
    voltage_model: ct.StateSpace

    def trunk_zero_rad_s(self) -> float:
        """The real zero pair +-sqrt(-k0/k2) of the trunk motor's servo model [rad/s]."""
        ratio = -self.zmp_per_motor_rad[1] / self.zmp_per_motor_rad_s2[1]
        return math.sqrt(ratio) if ratio > 0 else math.nan


def servo_model(params: SingleSupportParams | None = None, motor_angles_rad=None) -> ServoModel:
    """Drake ``Linearize`` of the flat-foot plant at rest, reduced to the servo form.

    ``gamma_ddot = A_m x + B_m U`` gives ``U = B_m^-1 (gamma_ddot - A_m x)``; substituted in
    the true ZMP's ``C x + D U`` this is a map from (gamma, gamma_dot, gamma_ddot).
    """
    params = SingleSupportParams() if params is None else params
    plant = SingleSupportPlant(params, mode=FLAT)
    context = plant.CreateDefaultContext()
    x = plant.model.rest_state(motor_angles_rad)
    context.SetContinuousState(x)
    plant.get_motor_voltage_input_port().FixValue(context, plant.model.holding_voltage(x))
    plant.get_trunk_external_force_input_port().FixValue(context, [0.0, 0.0])
    lin = Linearize(
        plant,
        context,
        input_port_index=plant.get_motor_voltage_input_port().get_index(),
        output_port_index=plant.GetOutputPort("true_zmp").get_index(),
    )
    keep = [1, 2, 3, 5, 6, 7]  # the flat mode's foot rows are zero
    A = np.asarray(lin.A())[np.ix_(keep, keep)]
    B = np.asarray(lin.B())[keep]
    C = np.asarray(lin.C())[:, keep]
    D = np.asarray(lin.D())
    per_acc = (D @ np.linalg.inv(B[3:]))[0]
    per_pos = C[0, :3] - per_acc @ A[3:, :3]
    per_vel = C[0, 3:] - per_acc @ A[3:, 3:]
    sys = ct.ss(
        A,
        B,
        C,
        D,
        inputs=[f"motor_voltage_V[{i}]" for i in range(3)],
        outputs=["true_zmp"],
        name="single_support_voltage_model",
    )
    return ServoModel(tuple(float(v) for v in x[1:4]), per_pos, per_acc, per_vel, sys)


def design_plant(
    params: SingleSupportParams | None = None, sensors: ForceSensorParams | None = None
) -> ct.TransferFunction:
    """Trunk motor angle [motor rad] -> measured ZMP at the upright posture (servo model).

    ``(k2 s^2 + k0) F(s)`` with F the force-sensor filter (unity DC gain; the measured ZMP is
    F times the true one to first order, both cells having the same filter) -- eq. 9's form.
    """
    params = SingleSupportParams() if params is None else params
    sensors = ForceSensorParams(foot=params.foot) if sensors is None else sensors
    servo = servo_model(params)
    den = np.asarray(sensors.filter_denominator, dtype=float)
    k0, k2 = float(servo.zmp_per_motor_rad[1]), float(servo.zmp_per_motor_rad_s2[1])
    return ct.tf(
        [k2 * den[-1], 0.0, k0 * den[-1]],
        den,
        inputs="trunk_motor_angle",
        outputs="zmp",
        name="G_single_support",
    )


@lru_cache(maxsize=8)
def design_single_support_regulator(
    params: SingleSupportParams | None = None, bandwidth_rad_s: float | None = None
) -> ReducedRegulatorDesign:
    """The outer-loop regulator for single support: the package's design chain on
    :func:`design_plant`, scaled by eq. 11's Du/De.

    Weights: eq. 10 (W_G), eq. 12 (W_u) and eq. 13's W_P with its bandwidth moved with the
    plant's right-half-plane zero (``bandwidth_rad_s`` default ``4 / 4.505`` times the zero,
    the ratio of eq. 13 to eq. 9).
    """
    params = SingleSupportParams() if params is None else params
    plant = design_plant(params)
    if bandwidth_rad_s is None:
        zero = servo_model(params).trunk_zero_rad_s()
        bandwidth_rad_s = pm.W_B_RAD_S / math.sqrt(-pm.G_P_NUM[-1] / pm.G_P_NUM[0]) * zero
    check_positive("bandwidth_rad_s", bandwidth_rad_s)
    weights = MixedSensitivityWeights.from_parameters(
        performance=PerformanceWeightParameters(bandwidth_rad_s=float(bandwidth_rad_s))
    )
    scaled = ct.ss(
        pm.DU_OVER_DE * plant, inputs=["trunk_motor_angle_scaled"], outputs=["zmp_scaled"]
    )
    return design_regulator(plant=scaled, weights=weights)


def inner_loop_spectral_radius(
    params: SingleSupportParams | None = None,
    gains: SlidingModeGains | None = None,
    swing_gains: SlidingModeGains | None = None,
) -> float:
    """Spectral radius of the linear sampled inner loop on the flat-foot robot at rest.

    The controllers' linear part inside the boundary layer,
    ``U = -E_RK (k_l + k_s / s_a) (Lambda e + e_dot)``, zero-order held at the sample period,
    on the three motors coupled through the robot (``servo_model``'s voltage model).
    """
    gains = single_support_inner_loop_gains() if gains is None else gains
    swing_gains = gains if swing_gains is None else swing_gains
    sys = servo_model(params).voltage_model
    A, B = np.asarray(sys.A), np.asarray(sys.B)
    kv = gains.linear_speed_gain_V_s_per_rad() + swing_gains.linear_speed_gain_V_s_per_rad()[:1]
    lam = tuple(gains.lam) + tuple(swing_gains.lam[:1])
    K = np.hstack([np.diag(kv) @ np.diag(lam), np.diag(kv)])
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A, B
    phi = expm(aug * gains.sample_period_s)
    closed = phi[:n, :n] - phi[:n, n:] @ K
    return float(np.max(np.abs(np.linalg.eigvals(closed))))


class _Feedforward:
    """U_hat of eq. 5 for two motors of the single-support robot (``motor_terms`` as
    :class:`~biped_zmp.paper.estimated_model.EstimatedMotorModel`): the rigid model's
    inertia and damping at the upright posture, and its holding voltage to first order
    about it.  A channel index of None is an unused channel (all terms zero)."""

    def __init__(self, model: SingleSupportModel, channels):
        self.channels = tuple(channels)
        x = model.rest_state()
        out = model.evaluate(FLAT, x, (0.0, 0.0, 0.0), (0.0, 0.0), want_forces=False)
        volts = np.array([1.0 / k for k in model.kt_over_R])
        psi = volts[:, None] * np.array(out["mass_matrix"], dtype=float)
        phi = [model.ke[i] + volts[i] * model.b[i] for i in range(3)]
        u0 = model.holding_voltage(x)
        grad = np.zeros((3, 3))
        for j in range(3):
            step = np.zeros(8)
            step[1 + j] = 1.0
            grad[:, j] = 0.5 * (model.holding_voltage(x + step) - model.holding_voltage(x - step))
        self._centre = x[1:4].copy()
        self._psi, self._phi, self._u0, self._grad = psi, phi, u0, grad

    def motor_terms(self, gamma1, gamma2, sin=None, cos=None) -> MotorTerms:
        """Eq. 3's terms for the two channels at the reference ``(gamma1, gamma2)``."""
        c = self.channels
        d = [0.0, 0.0, 0.0]
        for value, i in zip((gamma1, gamma2), c):
            if i is not None:
                d[i] = value - self._centre[i]

        def entry(matrix, a, b):
            return 0.0 if c[a] is None or c[b] is None else float(matrix[c[a], c[b]])

        def delta(a):
            if c[a] is None:
                return 0.0
            return float(self._u0[c[a]]) + sum(float(self._grad[c[a], k]) * d[k] for k in range(3))

        phi = [0.0 if i is None else self._phi[i] for i in c]
        return MotorTerms(
            entry(self._psi, 0, 0),
            entry(self._psi, 0, 1),
            entry(self._psi, 1, 0),
            entry(self._psi, 1, 1),
            phi[0],
            0.0,
            0.0,
            phi[1],
            0.0,
            0.0,
            0.0,
            0.0,
            delta(0),
            delta(1),
        )


# --------------------------------------------------------------------------- sources
@dataclass(frozen=True)
class TrunkPush:
    """A short horizontal force pulse on the trunk's push point.

    ``impulse_N_s`` is the integral of the force (positive pushes toward the toes);
    ``shape`` "half_sine" (force ``pi P / (2 T) sin(pi (t - t0) / T)``) or "rectangular".
    """

    impulse_N_s: float = 0.0
    start_time_s: float = 0.3
    duration_s: float = 0.1
    shape: str = "half_sine"

    def __post_init__(self):
        check_number("TrunkPush.impulse_N_s", self.impulse_N_s, -1000.0, 1000.0, unit="N s")
        check_non_negative("TrunkPush.start_time_s", self.start_time_s, unit="s")
        check_number("TrunkPush.duration_s", self.duration_s, 1e-3, 10.0, unit="s")
        check_choice("TrunkPush.shape", self.shape, ("half_sine", "rectangular"))

    @property
    def peak_force_N(self) -> float:
        """Largest |force| of the pulse [N]."""
        scale = math.pi / 2.0 if self.shape == "half_sine" else 1.0
        return scale * abs(self.impulse_N_s) / self.duration_s

    def force_N(self, t: float) -> float:
        """Forward force at time ``t`` [N]."""
        tau = (t - self.start_time_s) / self.duration_s
        if not 0.0 <= tau <= 1.0:
            return 0.0
        if self.shape == "rectangular":
            return self.impulse_N_s / self.duration_s
        return 0.5 * math.pi * self.impulse_N_s / self.duration_s * math.sin(math.pi * tau)


class TrunkPushSource(LeafSystem):
    """Output ``trunk_external_force_N`` (2): the :class:`TrunkPush` force (forward, 0)."""

    def __init__(self, push: TrunkPush):
        super().__init__()
        self.push = push
        self.DeclareVectorOutputPort(
            "trunk_external_force_N",
            2,
            self._calc_force,
            prerequisites_of_calc={self.time_ticket()},
        )

    def _calc_force(self, context, output):
        """trunk_external_force_N: the pulse at the context's time."""
        output.SetFromVector([self.push.force_N(context.get_time()), 0.0])


class RotationStop(LeafSystem):
    """Ends the run at the first step that starts with the foot rotating (input ``mode``).

    The message starts ``"tipped: toe_edge"`` or ``"tipped: heel_edge"``, so that
    :func:`biped_zmp.simulation.monitors.outcome_from_status` reports a tipped run.
    """

    def __init__(self):
        super().__init__()
        self._mode = self.DeclareVectorInputPort("mode", 1)
        self.last_trigger = None
        self.DeclarePerStepPublishEvent(self._check)

    def _check(self, context):
        """Per step: terminate when the plant's mode is not FLAT."""
        mode = self._mode.Eval(context)[0]
        if mode == FLAT:
            return EventStatus.DidNothing()
        cause = "toe_edge" if mode > 0 else "heel_edge"
        t = context.get_time()
        message = f"tipped: {cause}: the foot rotates at t = {t:.6f} s"
        self.last_trigger = {"cause": cause, "time_s": t, "message": message}
        return EventStatus.ReachedTermination(self, message)


# --------------------------------------------------------------------------- diagram
@dataclass
class SingleSupportConfig:
    """One single-support run."""

    params: SingleSupportParams = field(default_factory=SingleSupportParams)
    sensors: ForceSensorParams | None = None  # None: defaults on the robot's foot
    inner_loop: SlidingModeGains = field(default_factory=single_support_inner_loop_gains)
    closed_loop: bool = True
    regulator: object = None  # None: design_single_support_regulator(params), unscaled
    outer_loop: ZmpControllerParams | None = None  # None: package defaults on this robot
    push: TrunkPush = field(default_factory=TrunkPush)
    zmp_reference: float = 0.0
    log_period_s: float = 0.005
    stop_on_rotation: bool = False

    def __post_init__(self):
        n = "SingleSupportConfig."
        if not isinstance(self.params, SingleSupportParams):
            fail(n + "params", "a SingleSupportParams", type(self.params).__name__)
        if not isinstance(self.inner_loop, SlidingModeGains):
            fail(n + "inner_loop", "a SlidingModeGains", type(self.inner_loop).__name__)
        if not isinstance(self.push, TrunkPush):
            fail(n + "push", "a TrunkPush", type(self.push).__name__)
        check_number(
            n + "zmp_reference",
            self.zmp_reference,
            -1.0,
            1.0,
            lo_open=True,
            hi_open=True,
            allowed="(-1, 1) (normalised ZMP, +-1 = foot edge)",
        )
        check_positive(n + "log_period_s", self.log_period_s, unit="s")


def _outer_loop_params(model: SingleSupportModel, config: SingleSupportConfig):
    if config.outer_loop is not None:
        return dataclasses.replace(config.outer_loop, zmp_loop_enabled=config.closed_loop)
    centre = model.params.trunk_smart.motor_angle_centre_rad
    # Anti-windup 10 motor rad inside the trunk's end stops, the speed set point below the
    # 12 V motor's no-load speed, no acceleration feedforward (as the double-support cascade).
    return ZmpControllerParams(
        trunk_min_motor_rad=model.stop_lo[1] + 10.0,
        trunk_max_motor_rad=model.stop_hi[1] - 10.0,
        trunk_centre_motor_rad=centre,
        initial_trunk_motor_rad=centre,
        error_sign=pm.ERROR_SIGN,
        acceleration_output="zero",
        k_ff=0.0,
        speed_limit_motor_rad_per_s=250.0,
        zmp_loop_enabled=config.closed_loop,
    )


@dataclass
class SingleSupportLog:
    """Logged signals of one run (numpy arrays, one column per sample)."""

    t: np.ndarray
    signals: dict
    outcome: RunOutcome | None = None
    #: The plant's final ``[mode, time_of_last_switch_s, switch_count,
    #: time_of_first_switch_s]`` (exact event times, not the log's grid).
    mode_state: np.ndarray | None = None

    def __getitem__(self, name):
        return self.signals[name]


@dataclass
class SingleSupportDiagram:
    """A built single-support cascade and handles to its parts."""

    diagram: object
    plant: SingleSupportPlant
    estimator: ForceSensorZmpEstimator
    inner_loops: tuple
    outer_loop: ZmpHinfController
    loggers: dict
    config: SingleSupportConfig

    def simulate(self, duration_s: float) -> SingleSupportLog:
        """Fixed-step RK3 (one step per 0.9 ms sample) with the contact events isolated
        inside the step; stops early on a fall, or on rotation with ``stop_on_rotation``."""
        check_positive("duration_s", duration_s)
        simulator = Simulator(self.diagram)
        ResetIntegratorFromFlags(simulator, "runge_kutta3", self.config.inner_loop.sample_period_s)
        simulator.get_mutable_integrator().set_fixed_step_mode(True)
        configure_witness_isolation(simulator, 1e-4)
        outcome = initialize_and_advance(simulator, duration_s)
        context = simulator.get_context()
        signals, t = {}, None
        for name, logger in self.loggers.items():
            log = logger.FindLog(context)
            t = log.sample_times().copy() if t is None else t
            signals[name] = log.data().copy()
        mode_state = (
            self.plant.GetMyContextFromRoot(context)
            .get_discrete_state(self.plant.mode_state_index())
            .CopyToVector()
        )
        return SingleSupportLog(t=t, signals=signals, outcome=outcome, mode_state=mode_state)


def build_single_support_diagram(config: SingleSupportConfig | None = None) -> SingleSupportDiagram:
    """Plant, estimator, two sliding-mode controllers (ankle + trunk, swing hip), the ZMP
    loop (off when ``config.closed_loop`` is False) and the trunk push.

    Logged: ``true_zmp``, ``zmp``, ``foot_angle``, ``mode``, ``motor_state``,
    ``motor_voltage_V``, ``trunk_motor_reference``, ``push_force_N``, ``load_cell_forces``.
    """
    config = SingleSupportConfig() if config is None else config
    params = config.params
    sensors = ForceSensorParams(foot=params.foot) if config.sensors is None else config.sensors
    builder = DiagramBuilder()
    plant = builder.AddNamedSystem("single_support_plant", SingleSupportPlant(params))
    model = plant.model
    x0 = model.rest_state()
    rest = model.evaluate(FLAT, x0, model.holding_voltage(x0), (0.0, 0.0))
    estimator = builder.AddNamedSystem(
        "force_sensor_zmp_estimator",
        ForceSensorZmpEstimator(
            sensors, initial_cell_forces_N=tuple(float(v) for v in rest["cells"])
        ),
    )
    builder.Connect(
        plant.GetOutputPort("load_cell_forces"), estimator.get_load_cell_forces_input_port()
    )
    noise = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
    builder.Connect(noise.get_output_port(), estimator.get_force_noise_input_port())

    # Inner loop: (ankle, trunk) on one two-channel controller, the swing hip on the first
    # channel of a second one whose other channel sees zero state and reference.
    centres = params.motor_centres_rad
    smc = builder.AddNamedSystem(
        "sliding_mode_controller",
        SlidingModeController(config.inner_loop, _Feedforward(model, (0, 1))),
    )
    smc_swing = builder.AddNamedSystem(
        "sliding_mode_controller_swing",
        SlidingModeController(config.inner_loop, _Feedforward(model, (2, None))),
    )
    pick = np.zeros((4, 6))
    pick[0, 0] = pick[1, 1] = pick[2, 3] = pick[3, 4] = 1.0
    pick_swing = np.zeros((4, 6))
    pick_swing[0, 2] = pick_swing[2, 5] = 1.0
    for controller, matrix in ((smc, pick), (smc_swing, pick_swing)):
        gain = builder.AddSystem(MatrixGain(matrix))
        builder.Connect(plant.GetOutputPort("motor_state"), gain.get_input_port())
        builder.Connect(gain.get_output_port(), controller.GetInputPort("motor_state"))
    mux = builder.AddSystem(Multiplexer([2, 2]))
    builder.Connect(smc.GetOutputPort("motor_voltage_V"), mux.get_input_port(0))
    builder.Connect(smc_swing.GetOutputPort("motor_voltage_V"), mux.get_input_port(1))
    volts = builder.AddSystem(MatrixGain(np.eye(3, 4)))
    builder.Connect(mux.get_output_port(), volts.get_input_port())
    builder.Connect(volts.get_output_port(), plant.get_motor_voltage_input_port())
    swing_ref = builder.AddNamedSystem(
        "swing_reference", ConstantVectorSource(np.array([centres[2], 0.0, 0.0, 0.0, 0.0, 0.0]))
    )
    builder.Connect(swing_ref.get_output_port(), smc_swing.GetInputPort("motor_reference"))

    # Outer loop on the trunk; the ankle holds its centre.
    regulator = None
    if config.closed_loop:
        regulator = (
            design_single_support_regulator(params).reduced_unscaled
            if config.regulator is None
            else config.regulator
        )
    outer = builder.AddNamedSystem(
        "zmp_hinf_controller", ZmpHinfController(regulator, None, _outer_loop_params(model, config))
    )
    ankle = builder.AddNamedSystem(
        "ankle_reference", ConstantVectorSource(np.array([centres[0], 0.0, 0.0]))
    )
    connect_motor_references(builder, ankle.get_output_port(), outer, smc)
    zmp_ref = builder.AddNamedSystem("zmp_reference", ConstantVectorSource([config.zmp_reference]))
    builder.Connect(estimator.GetOutputPort("zmp"), outer.GetInputPort("zmp"))
    builder.Connect(zmp_ref.get_output_port(), outer.GetInputPort("zmp_reference"))

    push = builder.AddNamedSystem("trunk_push", TrunkPushSource(config.push))
    builder.Connect(push.get_output_port(), plant.get_trunk_external_force_input_port())
    if config.stop_on_rotation:
        stop = builder.AddNamedSystem("rotation_stop", RotationStop())
        builder.Connect(plant.GetOutputPort("mode"), stop.get_input_port())

    loggers = {}
    for name, port in (
        ("true_zmp", plant.GetOutputPort("true_zmp")),
        ("zmp", estimator.GetOutputPort("zmp")),
        ("foot_angle", plant.GetOutputPort("foot_angle")),
        ("mode", plant.GetOutputPort("mode")),
        ("motor_state", plant.GetOutputPort("motor_state")),
        ("load_cell_forces", plant.GetOutputPort("load_cell_forces")),
        ("motor_voltage_V", volts.get_output_port()),
        ("trunk_motor_reference", outer.GetOutputPort("trunk_motor_reference")),
        ("push_force_N", push.get_output_port()),
    ):
        logger = LogVectorOutput(port, builder, config.log_period_s)
        logger.set_name(f"log_{name}")
        loggers[name] = logger
    diagram = builder.Build()
    diagram.set_name("single_support_cascade")
    return SingleSupportDiagram(
        diagram=diagram,
        plant=plant,
        estimator=estimator,
        inner_loops=(smc, smc_swing),
        outer_loop=outer,
        loggers=loggers,
        config=config,
    )


# ----------------------------------------------------------------------- the study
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


def run_impulse(
    impulse_N_s: float,
    closed_loop: bool,
    *,
    base: SingleSupportConfig | None = None,
    duration_s: float = 2.0,
    stop_on_rotation: bool = True,
) -> tuple[ImpulseRun, SingleSupportLog]:
    """Simulate one push (``base`` supplies everything but the impulse and the loop)."""
    base = SingleSupportConfig() if base is None else base
    config = dataclasses.replace(
        base,
        closed_loop=closed_loop,
        push=dataclasses.replace(base.push, impulse_N_s=impulse_N_s),
        stop_on_rotation=stop_on_rotation,
    )
    log = build_single_support_diagram(config).simulate(duration_s)
    rotated = bool(log.mode_state[2] > 0)
    t_rot = float(log.mode_state[3]) if rotated else math.nan
    run = ImpulseRun(
        float(impulse_N_s),
        bool(closed_loop),
        rotated,
        t_rot,
        float(np.max(np.abs(log["true_zmp"][0]))),
        float(np.max(np.abs(log["foot_angle"][0]))),
        log.outcome.status,
    )
    return run, log


def largest_survived_impulse(
    closed_loop: bool,
    grid_N_s,
    *,
    rel_tol: float = 0.02,
    base: SingleSupportConfig | None = None,
    duration_s: float = 2.0,
) -> ImpulseThreshold:
    """Scan ``grid_N_s`` (increasing, positive) up to the first rotation, then bisect the
    bracket until its relative width is below ``rel_tol``."""
    grid = [float(v) for v in grid_N_s]
    if not grid or any(b <= a for a, b in zip(grid, grid[1:])) or grid[0] <= 0.0:
        fail("grid_N_s", "an increasing sequence of impulses > 0 N s", grid_N_s)
    check_number("rel_tol", rel_tol, 0.0, 1.0, lo_open=True, hi_open=True)
    runs = []
    lo, hi = 0.0, None
    for value in grid:
        run, _ = run_impulse(value, closed_loop, base=base, duration_s=duration_s)
        runs.append(run)
        if run.rotated:
            hi = value
            break
        lo = value
    if hi is None:
        return ImpulseThreshold(closed_loop, lo, math.inf, tuple(runs))
    while (hi - lo) / hi > rel_tol:
        mid = 0.5 * (lo + hi)
        run, _ = run_impulse(mid, closed_loop, base=base, duration_s=duration_s)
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
) -> ImpulseStudy:
    """:func:`largest_survived_impulse` open loop (inner loop only) and closed loop."""
    base = SingleSupportConfig() if base is None else base
    thresholds = [
        largest_survived_impulse(
            closed, grid_N_s, rel_tol=rel_tol, base=base, duration_s=duration_s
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


def impulse_study_figure(
    study: ImpulseStudy, *, base: SingleSupportConfig | None = None, path=None
):
    """True ZMP and foot angle against time for the largest survived and the first failing
    impulse, open and closed loop (two columns).  Returns the matplotlib figure."""
    # Optional and heavy: only the figure needs it; a bare Figure leaves pyplot's state alone.
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 6))
    axes = fig.subplots(2, 2, sharex=True)
    for col, th in enumerate((study.open_loop, study.closed_loop)):
        for impulse, style in ((th.largest_survived_N_s, "-"), (th.first_failing_N_s, "--")):
            if not math.isfinite(impulse) or impulse <= 0.0:
                continue
            _, log = run_impulse(
                impulse,
                th.closed_loop,
                base=base,
                duration_s=study.duration_s,
                stop_on_rotation=False,
            )
            label = f"{impulse:.3g} N s"
            axes[0, col].plot(log.t, log["true_zmp"][0], style, label=label)
            axes[1, col].plot(log.t, log["foot_angle"][0], style, label=label)
        axes[0, col].set_title("closed loop" if th.closed_loop else "open loop (inner loop only)")
        axes[0, col].axhline(1.0, color="k", lw=0.5)
        axes[0, col].axhline(-1.0, color="k", lw=0.5)
        axes[0, col].set_ylabel("true ZMP [-]")
        axes[1, col].set_ylabel("foot angle [rad]")
        axes[1, col].set_xlabel("time [s]")
        axes[0, col].legend()
    fig.tight_layout()
    if path is not None:
        fig.savefig(path)
    return fig
