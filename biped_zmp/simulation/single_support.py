"""The cascade in single support (Caballero et al. 2004, sec. 4).

::

    trunk push --> SingleSupportPlant --load cells--> ForceSensorZmpEstimator --zmp-->
      ZmpHinfController --set point--> TrunkReferenceShaper --trunk reference-->
      SlidingModeController x 2 (0.9 ms) --U--> plant

The regulator, the inner loop's gains and the set point's acceleration limit come from
:mod:`biped_zmp.design.single_support`; the impulse study that runs this diagram is
:mod:`biped_zmp.experiments.impulse_study`.  Choices and numbers: ``docs/single_support.md``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import (
    ConstantVectorSource,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
)

from biped_zmp.controllers.inner_loop import SlidingModeController, SlidingModeGains
from biped_zmp.controllers.trunk_reference_shaper import (
    TrunkReferenceShaper,
    TrunkReferenceShaperParams,
)
from biped_zmp.controllers.zmp_controller import ZmpControllerParams, ZmpHinfController
from biped_zmp.design.single_support import (
    TRUNK_ACCELERATION_ZMP_BUDGET,
    design_single_support_regulator,
    single_support_inner_loop_gains,
    trunk_acceleration_limit,
)
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator
from biped_zmp.model.single_support import FLAT, SingleSupportModel, SingleSupportPlant
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.paper import equations as pm
from biped_zmp.paper.estimated_model import MotorTerms
from biped_zmp.simulation.cascade import check_duration, check_loop_config
from biped_zmp.simulation.monitors import (
    RunOutcome,
    configure_witness_isolation,
    initialize_and_advance,
)
from biped_zmp.util.validation import (
    check_choice,
    check_non_negative,
    check_number,
    fail,
)

__all__ = [
    "TrunkPush",
    "TrunkPushSource",
    "RotationStop",
    "SingleSupportConfig",
    "SingleSupportDiagram",
    "SingleSupportLog",
    "build_single_support_diagram",
]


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

    def kernel_row(self) -> np.ndarray:
        """The terms as the compiled loop reads them (``single_support_kernel._terms``):
        psi (2x2), phi (2), the holding voltage's gradient on the two channels (2x2), the
        channels' centres (2) and holding voltages (2); zeros for an unused channel."""
        c = self.channels
        row = np.zeros(14)
        for a in range(2):
            if c[a] is None:
                continue
            row[4 + a] = self._phi[c[a]]
            row[10 + a] = self._centre[c[a]]
            row[12 + a] = self._u0[c[a]]
            for b in range(2):
                if c[b] is not None:
                    row[2 * a + b] = self._psi[c[a], c[b]]
                    row[6 + 2 * a + b] = self._grad[c[a], c[b]]
        return row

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
    # None: the printed gains with design.single_support's deadbeat E_RK scale for params
    # (resolved on construction).
    inner_loop: SlidingModeGains | None = None
    closed_loop: bool = True
    # Share of the half-foot the trunk set point's acceleration may move the ZMP by
    # (design.single_support.trunk_acceleration_limit); None: no shaper, the outer loop's set
    # point goes to the inner loop as it is (stops in one sample at a limit).
    trunk_acceleration_zmp_budget: float | None = TRUNK_ACCELERATION_ZMP_BUDGET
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
        if self.inner_loop is None:
            self.inner_loop = single_support_inner_loop_gains(self.params)
        if not isinstance(self.push, TrunkPush):
            fail(n + "push", "a TrunkPush", type(self.push).__name__)
        # The cascade's checks and limits (one set for both supports).
        check_loop_config(n, self)
        if self.trunk_acceleration_zmp_budget is not None:
            check_number(
                n + "trunk_acceleration_zmp_budget",
                self.trunk_acceleration_zmp_budget,
                0.0,
                1.0,
                lo_open=True,
                allowed="(0, 1] of the half-foot, or None (no shaper)",
            )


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


def _connect_references(builder, ankle_port, trunk_port, outer, smc) -> None:
    """[ankle, trunk] (pos, speed, acc) to the sliding-mode controller's ``motor_reference``
    (MotorReference layout: positions, speeds, accelerations) and the ankle's speed to the
    outer loop's feedforward input."""
    ankle_speed = builder.AddSystem(MatrixGain(np.array([[0.0, 1.0, 0.0]])))
    builder.Connect(ankle_port, ankle_speed.get_input_port())
    builder.Connect(ankle_speed.get_output_port(), outer.GetInputPort("ankle_reference_speed"))
    mux = builder.AddSystem(Multiplexer([3, 3]))
    builder.Connect(ankle_port, mux.get_input_port(0))
    builder.Connect(trunk_port, mux.get_input_port(1))
    permute = np.zeros((6, 6))
    for row, col in enumerate((0, 3, 1, 4, 2, 5)):
        permute[row, col] = 1.0
    reorder = builder.AddSystem(MatrixGain(permute))
    builder.Connect(mux.get_output_port(), reorder.get_input_port())
    builder.Connect(reorder.get_output_port(), smc.GetInputPort("motor_reference"))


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
        check_duration("duration_s", duration_s)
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


def build_single_support_diagram(
    config: SingleSupportConfig | None = None, trunk_reference=None
) -> SingleSupportDiagram:
    """Plant, estimator, two sliding-mode controllers (ankle + trunk, swing hip), the ZMP
    loop and its set-point shaper (both off when ``config.closed_loop`` is False) and the
    trunk push.  ``trunk_motor_reference`` is logged after the shaper.

    ``trunk_reference``: a system with inputs ``zmp`` (the measured ZMP) and ``motor_state``
    (the plant's) whose output ``trunk_motor_reference`` (angle, speed, acceleration) is the
    inner loop's trunk reference in place of the outer loop's (which must then be open).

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
    trunk_ref_port = outer.GetOutputPort("trunk_motor_reference")
    if config.closed_loop and config.trunk_acceleration_zmp_budget is not None:
        op = outer.params
        shaper = builder.AddNamedSystem(
            "trunk_reference_shaper",
            TrunkReferenceShaper(
                TrunkReferenceShaperParams(
                    acceleration_limit_motor_rad_s2=trunk_acceleration_limit(
                        params, config.trunk_acceleration_zmp_budget
                    ),
                    speed_limit_motor_rad_per_s=op.speed_limit_motor_rad_per_s,
                    min_motor_rad=op.trunk_min_motor_rad,
                    max_motor_rad=op.trunk_max_motor_rad,
                    initial_motor_rad=op.initial_trunk_motor_rad,
                    sample_period_s=op.sample_period_s,
                )
            ),
        )
        builder.Connect(trunk_ref_port, shaper.get_input_port())
        trunk_ref_port = shaper.get_output_port()
    if trunk_reference is not None:
        if config.closed_loop:
            fail("trunk_reference", "a run with the ZMP loop open (closed_loop=False)", "closed")
        planner = builder.AddNamedSystem("trunk_reference", trunk_reference)
        builder.Connect(estimator.GetOutputPort("zmp"), planner.GetInputPort("zmp"))
        builder.Connect(plant.GetOutputPort("motor_state"), planner.GetInputPort("motor_state"))
        trunk_ref_port = planner.GetOutputPort("trunk_motor_reference")
    _connect_references(builder, ankle.get_output_port(), trunk_ref_port, outer, smc)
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
        ("trunk_motor_reference", trunk_ref_port),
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
