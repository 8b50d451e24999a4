"""The paper's cascade as one Drake diagram (Caballero et al. 2004, sec. 8, Figs. 12 and 20).

::

    platform, foot loads --> BipedPlant --load cells--> ForceSensorZmpEstimator --zmp-->
      ZmpHinfController (+ K_FF ankle speed, centre/end scheduling) --trunk reference-->
      SlidingModeController (0.9 ms) --U [V]--> BipedPlant

The ankle motor follows its own reference (centre, or the E5 sinusoid); the trunk follows the
outer loop.  With ``closed_loop=False`` the outer loop holds the trunk set point (the paper's
open-loop comparisons: inner loop on, ZMP loop off).  The run monitors
(:mod:`biped_zmp.simulation.monitors`) and the sensor chain with its faults
(:mod:`biped_zmp.simulation.sensor_chain`) are part of every diagram.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.common import RandomDistribution, RandomGenerator
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Gain,
    LogVectorOutput,
    MatrixGain,
    Multiplexer,
    RandomSource,
)

from biped_zmp.controllers.inner_loop import SlidingModeController, SlidingModeGains
from biped_zmp.controllers.zmp_controller import (
    ZmpControllerParams,
    ZmpHinfController,
)
from biped_zmp.design.chain import paper_regulator
from biped_zmp.model.disturbances import (
    AnkleReferenceSource,
    FootLoad,
    FootLoadSource,
    PlatformMotionSource,
    PlatformProfile,
    PlatformSinusoid,
    PlatformStep,
    check_ankle_amplitude,
    check_frequency,
    check_load_position,
    check_start_time,
)
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import BipedPlant, prototype_scalars
from biped_zmp.model.prototype import add_prototype, resting_point
from biped_zmp.model.sensor_faults import FAULT_RESPONSES, LoadCellFault
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator
from biped_zmp.model.smart import smart_linkage
from biped_zmp.paper.equations import ERROR_SIGN
from biped_zmp.simulation.cascade_log import SIGNAL_FIELDS, CascadeLog, LoggedSignal
from biped_zmp.simulation.monitors import (
    TippingParams,
    add_monitors,
    configure_witness_isolation,
    initialize_and_advance,
)
from biped_zmp.simulation.sensor_chain import wire_sensor_chain
from biped_zmp.util.validation import check_choice, check_int, check_number, fail, range_text

__all__ = [
    "MAX_DURATION_S",
    "MAX_LOG_PERIOD_S",
    "MAX_FORCE_NOISE_STD_N",
    "MAX_ABS_K_FF",
    "TRUNK_SET_POINT_MARGIN_MOTOR_RAD",
    "check_duration",
    "check_loop_config",
    "smart_travel_motor_rad",
    "SIGNAL_FIELDS",
    "CascadeConfig",
    "CascadeDiagram",
    "CascadeLog",
    "CascadeSystems",
    "CascadeParts",
    "add_cascade",
    "add_cascade_loggers",
    "connect_outer_loop",
    "default_regulator",
    "default_outer_loop_params",
    "outer_loop_controller",
    "connect_motor_references",
    "build_cascade_diagram",
    "simulate_cascade",
]

#: Longest simulated run [s]: a run of 600 s takes about 10 minutes of wall time; longer
#: ones are refused rather than left to look hung.
MAX_DURATION_S = 600.0
#: Longest logging period [s] (the slowest dynamics of interest are about 1 Hz).
MAX_LOG_PERIOD_S = 0.1
#: Largest standard deviation of the white load-cell noise [N].
MAX_FORCE_NOISE_STD_N = 100.0
#: Largest |K_FF| of the ankle-to-trunk speed feedforward (Caballero et al. 2004, sec. 9).
MAX_ABS_K_FF = 10.0
#: The default outer loop's anti-windup margin inside the trunk end stops [motor rad].
TRUNK_SET_POINT_MARGIN_MOTOR_RAD = 10.0


def check_duration(name: str, value) -> float:
    """A run duration [s] in (0, MAX_DURATION_S]."""
    return check_number(name, value, 0.0, MAX_DURATION_S, lo_open=True, unit="s")


def check_loop_config(prefix: str, config) -> None:
    """The checks every run configuration shares (:class:`CascadeConfig` and
    :class:`biped_zmp.simulation.single_support.SingleSupportConfig`): the ZMP reference
    inside the foot, the log period, the inner loop's gains, the outer loop's parameters and
    the force sensors; ``prefix`` names the class in the messages (``"CascadeConfig."``)."""
    check_number(
        prefix + "zmp_reference",
        config.zmp_reference,
        -1.0,
        1.0,
        lo_open=True,
        hi_open=True,
        allowed="(-1, 1) (normalised ZMP, +-1 = foot edge)",
    )
    check_number(
        prefix + "log_period_s",
        config.log_period_s,
        0.0,
        MAX_LOG_PERIOD_S,
        lo_open=True,
        unit="s",
    )
    if not isinstance(config.inner_loop, SlidingModeGains):
        fail(prefix + "inner_loop", "a SlidingModeGains", type(config.inner_loop).__name__)
    if config.outer_loop is not None and not isinstance(config.outer_loop, ZmpControllerParams):
        fail(
            prefix + "outer_loop",
            "a ZmpControllerParams or None",
            type(config.outer_loop).__name__,
        )
    if config.sensors is not None and not isinstance(config.sensors, ForceSensorParams):
        fail(prefix + "sensors", "a ForceSensorParams or None", type(config.sensors).__name__)


def smart_travel_motor_rad(prototype: PrototypeParams) -> dict:
    """``{"ankle": (lo, hi), "trunk": (lo, hi)}``: the open motor-angle interval between each
    SMART's toggle positions [motor rad], where an initial motor angle must lie."""
    return {
        "ankle": tuple(smart_linkage(prototype.ankle_smart).toggle_motor_angles),
        "trunk": tuple(smart_linkage(prototype.trunk_smart).toggle_motor_angles),
    }


def default_regulator():
    """The regulator the cascade uses unless told otherwise: the paper's eq. 16 for the
    unscaled plant, ``(Du/De) C_red(s)`` (Caballero et al. 2004, sec. 7, eqs. 11 and 16),
    mapping the ZMP error to the trunk position set point [motor rad]."""
    return paper_regulator("eq16")


def connect_motor_references(builder, ankle_reference_port, outer, smc) -> None:
    """Route the ankle reference (pos, speed, acc) and the outer loop's trunk reference to the
    sliding-mode controller's ``motor_reference`` (MotorReference layout), and the ankle's
    reference speed to the outer loop's feedforward input.  C++ primitives only."""
    ankle_speed = builder.AddSystem(MatrixGain(np.array([[0.0, 1.0, 0.0]])))
    builder.Connect(ankle_reference_port, ankle_speed.get_input_port())
    builder.Connect(ankle_speed.get_output_port(), outer.GetInputPort("ankle_reference_speed"))
    # [ankle (pos, speed, acc), trunk (pos, speed, acc)] -> MotorReference layout.
    mux = builder.AddSystem(Multiplexer([3, 3]))
    builder.Connect(ankle_reference_port, mux.get_input_port(0))
    builder.Connect(outer.GetOutputPort("trunk_motor_reference"), mux.get_input_port(1))
    permute = np.zeros((6, 6))
    for row, col in enumerate((0, 3, 1, 4, 2, 5)):
        permute[row, col] = 1.0
    reorder = builder.AddSystem(MatrixGain(permute))
    builder.Connect(mux.get_output_port(), reorder.get_input_port())
    builder.Connect(reorder.get_output_port(), smc.GetInputPort("motor_reference"))


def default_outer_loop_params(prototype: PrototypeParams, **overrides) -> ZmpControllerParams:
    """The outer-loop parameters the cascade uses unless ``CascadeConfig.outer_loop`` is given.

    The set point must stay inside the true prototype's end stops (which lie inside the SMART
    toggles, asymmetric about the centre): anti-windup 10 motor rad before them.  A
    backward-differenced speed would turn every error step into a one-sample acceleration
    spike of ~1e5 motor rad/s^2 (130 V of inner-loop feedforward), so the inner loop gets the
    set point's position and speed only.  The 12 V motor's no-load speed is 12 / 0.039 = 308
    motor rad/s: the speed set point is limited below it so the inner loop can follow.
    """
    K = prototype_scalars(prototype)
    margin = TRUNK_SET_POINT_MARGIN_MOTOR_RAD
    values = dict(
        trunk_min_motor_rad=K.stop_lo[1] + margin,
        trunk_max_motor_rad=K.stop_hi[1] - margin,
        trunk_centre_motor_rad=prototype.trunk_smart.motor_angle_centre_rad,
        error_sign=ERROR_SIGN,
        acceleration_output="zero",
        speed_limit_motor_rad_per_s=250.0,
    )
    values.update(overrides)
    return ZmpControllerParams(**values)


@dataclass
class CascadeConfig:
    """Everything one closed-loop (or open-loop) run is made of."""

    prototype: PrototypeParams = field(default_factory=PrototypeParams)
    sensors: ForceSensorParams | None = None  # None: defaults on the prototype's foot
    inner_loop: SlidingModeGains = field(default_factory=SlidingModeGains)
    outer_loop: ZmpControllerParams | None = None  # None: defaults + the reading's error sign
    regulator_centre: object = None  # python-control SISO; None: default_regulator()
    regulator_end: object = None  # None: no scheduling
    # One regulator per |trunk offset| region, the centre's first (python-control SISO or
    # DiscreteRegulator), switched at outer_loop's region_thresholds_motor_rad; None: the two
    # above.  biped_zmp.controllers.schedule.load_regulator_schedule reads them from a file.
    regulators: tuple | None = None
    closed_loop: bool = True
    k_ff: float | None = None  # None: the outer loop's (paper.equations.K_FF, sec. 9)
    zmp_reference: float = 0.0
    platform_profiles: list = field(default_factory=list)
    foot_loads: list = field(default_factory=list)
    ankle_amplitude_rad: float = 0.0
    ankle_frequency_hz: float = 0.5
    ankle_start_time_s: float = 1.0
    initial_ankle_motor_rad: float | None = None  # None: the ankle SMART centre
    initial_trunk_motor_rad: float | None = None  # None: the trunk SMART centre
    force_noise_std_N: float = 0.0
    noise_seed: int = 0
    log_period_s: float = 0.005
    # Load-cell faults, the estimator's plausibility checks and the run monitors.
    faults: list = field(default_factory=list)  # biped_zmp.model.sensor_faults.LoadCellFault
    fault_response: str = "none"  # what the controller does on a flagged fault: "none", "hold"
    # Add the SensorPlausibilityMonitor (flags logged as "sensor_flags"); None: only when
    # there are faults or a fault response (it costs about 10 % of a step otherwise).
    sensor_plausibility: bool | None = None
    tipping: object = True  # biped_zmp.simulation.monitors.TippingParams, True (defaults) or False
    numerical_guard: bool = True  # stop at the first NaN/inf in an output

    def __post_init__(self):
        n = "CascadeConfig."
        if not isinstance(self.prototype, PrototypeParams):
            fail(n + "prototype", "a PrototypeParams", type(self.prototype).__name__)
        check_loop_config(n, self)
        check_number(
            n + "force_noise_std_N", self.force_noise_std_N, 0.0, MAX_FORCE_NOISE_STD_N, unit="N"
        )
        if self.k_ff is not None:
            check_number(
                n + "k_ff",
                self.k_ff,
                -MAX_ABS_K_FF,
                MAX_ABS_K_FF,
                allowed=f"{range_text(-MAX_ABS_K_FF, MAX_ABS_K_FF)} or None",
            )
        for name in ("platform_profiles", "foot_loads"):
            if not isinstance(getattr(self, name), (list, tuple)):
                fail(n + name, "a list", getattr(self, name))
        for i, ld in enumerate(self.foot_loads):
            if not isinstance(ld, FootLoad):
                fail(f"{n}foot_loads[{i}]", "a FootLoad", type(ld).__name__)
            check_load_position(
                f"{n}foot_loads[{i}].position_m", ld.position_m, self.prototype.foot
            )
        if self.regulators is not None:
            if self.regulator_centre is not None or self.regulator_end is not None:
                fail(
                    n + "regulators",
                    "None when regulator_centre or regulator_end is given (one or the other)",
                    f"{len(self.regulators)} regulators",
                )
            if not isinstance(self.regulators, (list, tuple)) or not self.regulators:
                fail(n + "regulators", "None or a non-empty list of regulators", self.regulators)
            self.regulators = tuple(self.regulators)
        for i, prof in enumerate(self.platform_profiles):
            if not isinstance(prof, (PlatformStep, PlatformSinusoid, PlatformProfile)):
                fail(
                    f"{n}platform_profiles[{i}]",
                    "a PlatformStep, PlatformSinusoid or PlatformProfile",
                    type(prof).__name__,
                )
        check_ankle_amplitude(n + "ankle_amplitude_rad", self.ankle_amplitude_rad)
        check_frequency(n + "ankle_frequency_hz", self.ankle_frequency_hz)
        check_start_time(n + "ankle_start_time_s", self.ankle_start_time_s)
        travel = smart_travel_motor_rad(self.prototype)
        for joint in ("ankle", "trunk"):
            name = f"initial_{joint}_motor_rad"
            value = getattr(self, name)
            if value is not None:
                lo, hi = travel[joint]
                check_number(
                    n + name,
                    value,
                    lo,
                    hi,
                    lo_open=True,
                    hi_open=True,
                    allowed=f"({lo:.1f}, {hi:.1f}) motor rad (inside the {joint} "
                    "SMART's travel), or None (its centre)",
                )
        check_int(
            n + "noise_seed", self.noise_seed, 0, 2**31 - 1, allowed="an integer in [0, 2^31)"
        )
        if not isinstance(self.faults, list):
            fail(n + "faults", "a list of biped_zmp.model.sensor_faults.LoadCellFault", self.faults)
        for i, f in enumerate(self.faults):
            if not isinstance(f, LoadCellFault):
                fail(f"{n}faults[{i}]", "a biped_zmp.model.sensor_faults.LoadCellFault", f)
            f.validate(f"{n}faults[{i}]")
        check_choice(n + "fault_response", self.fault_response, FAULT_RESPONSES)
        if not isinstance(self.tipping, (TippingParams, bool)):
            fail(n + "tipping", "a TippingParams, True or False", self.tipping)
        for name in ("sensor_plausibility", "numerical_guard", "closed_loop"):
            value = getattr(self, name)
            if name == "sensor_plausibility" and value is None:
                continue
            if not isinstance(value, (bool, np.bool_)):
                fail(n + name, "True or False", value)


@dataclass
class CascadeDiagram:
    """A built cascade and handles to its parts and logs."""

    diagram: object
    plant: object
    estimator: object
    inner_loop: object
    outer_loop: object
    loggers: dict
    config: CascadeConfig
    initial_state: np.ndarray
    monitors: object = None  # biped_zmp.simulation.monitors.MonitorHandles
    sensor_chain: object = None  # biped_zmp.simulation.sensor_chain.SensorChain
    systems: object = None  # CascadeSystems (None for a diagram not built by add_cascade)

    def simulate(
        self,
        duration_s: float,
        *,
        integrator: str = "fixed_rk3",
        accuracy: float = 1e-6,
        realtime_rate: float = 0.0,
    ):
        """Run from the initial condition for ``duration_s``; return a :class:`CascadeLog`.

        ``integrator``:

        * ``"fixed_rk3"`` (default): third-order Runge-Kutta with one fixed step per inner-loop
          sample (0.9 ms), so every step ends on a sample instant.  The plant's fastest mode is
          about 104 rad/s (h w = 0.09).  About 2 times real time, 5 times faster than error
          control; ``tests/test_cascade.py`` bounds its difference from the error-controlled
          reference.
        * ``"error_controlled"``: Drake's RK3 with ``accuracy`` (the reference path).  The
          saturated inner loop's 556 Hz chatter forces several steps per sample.

        The run stops early when a monitor fires (tipping, NaN); the reason is in
        ``log.outcome`` (:class:`biped_zmp.simulation.monitors.RunOutcome`).
        """
        check_duration("duration_s", duration_s)
        check_choice("integrator", integrator, ("fixed_rk3", "error_controlled"))
        simulator = Simulator(self.diagram)
        self.plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()).SetContinuousState(
            self.initial_state
        )
        if self.systems is not None:
            self.systems.seed_noise(simulator.get_mutable_context(), self.config.noise_seed)
        simulator.set_target_realtime_rate(realtime_rate)
        if integrator == "fixed_rk3":
            ResetIntegratorFromFlags(
                simulator, "runge_kutta3", self.config.inner_loop.sample_period_s
            )
            simulator.get_mutable_integrator().set_fixed_step_mode(True)
        else:
            simulator.get_mutable_integrator().set_target_accuracy(accuracy)
        if (
            self.monitors is not None
            and self.monitors.tipping is not None
            and integrator == "fixed_rk3"
        ):
            # Isolate tipping crossings inside the fixed 0.9 ms step (to ~1e-7 s).
            configure_witness_isolation(simulator, 1e-4)
        outcome = initialize_and_advance(simulator, duration_s)
        log = CascadeLog.from_context(self, simulator.get_context())
        log.outcome = outcome
        return log


def outer_loop_controller(
    config: CascadeConfig, initial_trunk_motor_rad: float
) -> ZmpHinfController:
    """The outer loop of ``config``: its parameters (or the defaults), started at
    ``initial_trunk_motor_rad``, with the configured regulators (``regulators``, else the
    centre/end pair; closed loop without one: :func:`default_regulator`)."""
    params = (
        default_outer_loop_params(config.prototype)
        if config.outer_loop is None
        else config.outer_loop
    )
    changes = dict(
        initial_trunk_motor_rad=initial_trunk_motor_rad, zmp_loop_enabled=config.closed_loop
    )
    if config.k_ff is not None:
        changes["k_ff"] = float(config.k_ff)
    params = dataclasses.replace(params, **changes)
    if config.regulators is not None:
        return ZmpHinfController(params=params, regulators=list(config.regulators))
    regulator = config.regulator_centre
    if regulator is None and config.closed_loop:
        regulator = default_regulator()
    return ZmpHinfController(regulator, config.regulator_end, params)


@dataclass(frozen=True)
class CascadeParts:
    """Building blocks that replace the reference ones in the one cascade assembly
    (:func:`add_cascade`, :func:`build_cascade_diagram`); ``None`` keeps the reference part.

    ``estimator(ForceSensorZmpEstimator) -> system`` with the same named ports (then the
    load cells drive it directly: no sensor chain, faults or noise); ``inner_loop(
    SlidingModeController) -> system`` likewise; ``sources(config, ankle_motor_rad) ->
    (platform_motion, foot_loads, ankle_reference)``.  ``name`` names the built diagram;
    ``monitors`` adds the run monitors.  :mod:`biped_zmp.simulation.cxx` gives the C++ parts.
    """

    estimator: object = None
    inner_loop: object = None
    sources: object = None
    name: str = "biped_zmp_cascade"
    monitors: bool = True


@dataclass
class CascadeSystems:
    """What :func:`add_cascade` added to the builder.

    ``outer_loop`` is None when the cascade was added without it: connect a LeafSystem of
    your own with :func:`connect_outer_loop`.  ``sources`` holds the named disturbance and
    reference sources (``platform_motion``, ``foot_loads``, ``ankle_reference``,
    ``zmp_reference``, and ``force_noise`` when there is noise).
    """

    plant: object  # biped_zmp.model.plant.BipedPlant
    estimator: object  # biped_zmp.model.sensors.ForceSensorZmpEstimator
    inner_loop: object  # SlidingModeController
    outer_loop: object  # ZmpHinfController, or None
    sources: dict
    sensor_chain: object  # biped_zmp.simulation.sensor_chain.SensorChain, or None
    rest: object  # biped_zmp.model.prototype.RestingPoint: the initial state
    config: CascadeConfig

    @property
    def zmp_output_port(self):
        """The ZMP the outer loop reads (the estimator's, through the sensor chain if any)."""
        if self.sensor_chain is None:
            return self.estimator.GetOutputPort("zmp")
        return self.sensor_chain.zmp_port

    def set_rest_state(self, root_context) -> None:
        """Put the plant at its resting state in a context of the built diagram, and seed the
        load-cell noise with ``config.noise_seed`` (:meth:`seed_noise`)."""
        self.plant.GetMyMutableContextFromRoot(root_context).SetContinuousState(
            self.rest.plant_state
        )
        self.seed_noise(root_context, self.config.noise_seed)

    def seed_noise(self, root_context, noise_seed: int) -> None:
        """Draw the load-cell noise from ``noise_seed``.  A RandomSource's default context
        takes its seed from a process-wide counter, so without this a run would depend on what
        ran before it and ``CascadeConfig.noise_seed`` would do nothing."""
        noise = self.sources.get("force_noise")
        if noise is not None:
            noise.SetRandomContext(
                noise.GetMyMutableContextFromRoot(root_context), RandomGenerator(int(noise_seed))
            )


def connect_outer_loop(builder, systems: CascadeSystems, outer) -> None:
    """Connect an outer loop to a cascade added with ``outer_loop=False``.

    ``outer`` needs the input ports ``zmp`` (1), ``zmp_reference`` (1) and
    ``ankle_reference_speed`` (1), and the output port ``trunk_motor_reference`` (3:
    :data:`biped_zmp.controllers.zmp_controller.TRUNK_REFERENCE_LAYOUT`), as
    :class:`~biped_zmp.controllers.zmp_controller.ZmpHinfController` has.
    """
    builder.Connect(systems.zmp_output_port, outer.GetInputPort("zmp"))
    builder.Connect(
        systems.sources["zmp_reference"].get_output_port(), outer.GetInputPort("zmp_reference")
    )
    connect_motor_references(
        builder, systems.sources["ankle_reference"].get_output_port(), outer, systems.inner_loop
    )


def add_cascade(
    builder: DiagramBuilder,
    config: CascadeConfig | None = None,
    *,
    outer_loop: bool = True,
    parts: CascadeParts | None = None,
) -> CascadeSystems:
    """Add the cascade of ``config`` to ``builder`` and return its systems (shaped like
    pydrake's ``AddMultibodyPlant``).

    Adds the plant and its force-sensor estimator
    (:func:`biped_zmp.model.prototype.add_prototype`), the sliding-mode inner loop, the
    disturbance sources, the sensor chain (faults, plausibility) and the load-cell noise, and
    connects them.  With ``outer_loop`` (default) the ZMP outer loop of ``config`` is added
    and connected too; with ``outer_loop=False`` the sliding-mode controller's
    ``motor_reference`` input is left for the caller (:func:`connect_outer_loop` connects a
    LeafSystem of your own).  ``parts`` replaces building blocks (:class:`CascadeParts`).
    Nothing is logged, exported or monitored: :func:`build_cascade_diagram` adds those.
    """
    config = CascadeConfig() if config is None else config
    if not isinstance(config, CascadeConfig):
        fail("config", "a CascadeConfig or None", type(config).__name__)
    parts = CascadeParts() if parts is None else parts
    if parts.estimator is None:
        # The load cells reach the estimator through the sensor chain (faults, plausibility).
        proto = add_prototype(
            builder,
            config.prototype,
            config.sensors,
            ankle_motor_rad=config.initial_ankle_motor_rad,
            trunk_motor_rad=config.initial_trunk_motor_rad,
            connect_load_cells=False,
        )
        plant, estimator, rest = proto.plant, proto.estimator, proto.rest
    else:
        plant, estimator, rest = _replaced_prototype(builder, config, parts)
    if parts.inner_loop is None:
        smc = builder.AddNamedSystem(
            "sliding_mode_controller", SlidingModeController(config.inner_loop)
        )
    else:
        smc = builder.AddSystem(parts.inner_loop(SlidingModeController(config.inner_loop)))
    outer = None
    if outer_loop:
        outer = builder.AddNamedSystem(
            "zmp_hinf_controller", outer_loop_controller(config, rest.trunk_motor_rad)
        )
    if parts.sources is None:
        made = (
            PlatformMotionSource(config.platform_profiles),
            FootLoadSource(config.foot_loads),
            AnkleReferenceSource(
                rest.ankle_motor_rad,
                config.ankle_amplitude_rad,
                config.ankle_frequency_hz,
                config.ankle_start_time_s,
            ),
        )
    else:
        made = parts.sources(config, rest.ankle_motor_rad)
    platform, loads, ankle = (
        builder.AddNamedSystem(name, system)
        for name, system in zip(("platform_motion", "foot_loads", "ankle_reference"), made)
    )
    zmp_ref = builder.AddNamedSystem("zmp_reference", ConstantVectorSource([config.zmp_reference]))
    sources = {
        "platform_motion": platform,
        "foot_loads": loads,
        "ankle_reference": ankle,
        "zmp_reference": zmp_ref,
    }

    builder.Connect(platform.get_output_port(), plant.get_platform_motion_input_port())
    builder.Connect(loads.get_output_port(), plant.get_foot_loads_input_port())
    builder.Connect(smc.GetOutputPort("motor_voltage_V"), plant.get_motor_voltage_input_port())
    builder.Connect(plant.GetOutputPort("motor_state"), smc.GetInputPort("motor_state"))
    period = config.inner_loop.sample_period_s
    if parts.estimator is None:
        plausibility = config.sensor_plausibility
        if plausibility is None:
            plausibility = bool(config.faults) or config.fault_response != "none"
        chain = wire_sensor_chain(
            builder,
            plant,
            estimator,
            zmp_ref.get_output_port(),
            faults=config.faults,
            fault_response=config.fault_response,
            plausibility=plausibility,
            sample_period_s=period,
        )
    else:
        chain = None
        builder.Connect(
            plant.GetOutputPort("load_cell_forces"), estimator.GetInputPort("load_cell_forces")
        )
    if config.force_noise_std_N > 0:
        noise = builder.AddNamedSystem(
            "force_noise",
            RandomSource(RandomDistribution.kGaussian, 2, sampling_interval_sec=period),
        )
        scale = builder.AddSystem(Gain(config.force_noise_std_N, 2))
        builder.Connect(noise.get_output_port(), scale.get_input_port())
        builder.Connect(scale.get_output_port(), estimator.GetInputPort("force_noise"))
        sources["force_noise"] = noise
    else:
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(2)))
        builder.Connect(zero.get_output_port(), estimator.GetInputPort("force_noise"))
    systems = CascadeSystems(
        plant=plant,
        estimator=estimator,
        inner_loop=smc,
        outer_loop=outer,
        sources=sources,
        sensor_chain=chain,
        rest=rest,
        config=config,
    )
    if outer is not None:
        connect_outer_loop(builder, systems, outer)
    return systems


def _replaced_prototype(builder, config: CascadeConfig, parts: CascadeParts):
    """(plant, estimator, rest) with ``parts.estimator`` in place of the reference estimator
    (its filter started at the resting load-cell forces, as :func:`add_prototype` does)."""
    for name, value, allowed in (
        ("force_noise_std_N", config.force_noise_std_N, 0.0),
        ("faults", list(config.faults), []),
        ("fault_response", config.fault_response, "none"),
    ):
        if value != allowed:
            fail(
                f"CascadeConfig.{name}",
                f"{allowed!r} with a replaced estimator (it has no sensor chain or noise; "
                "use the reference diagram)",
                value,
            )
    p = config.prototype
    rest = resting_point(p, config.initial_ankle_motor_rad, config.initial_trunk_motor_rad)
    plant = builder.AddNamedSystem("biped_plant", BipedPlant(p))
    sensor_params = config.sensors or ForceSensorParams(foot=p.foot)
    reference = ForceSensorZmpEstimator(
        sensor_params, initial_cell_forces_N=tuple(rest.cell_forces_N)
    )
    return plant, builder.AddSystem(parts.estimator(reference)), rest


def add_cascade_loggers(
    builder: DiagramBuilder, systems: CascadeSystems, log_period_s: float | None = None
) -> dict:
    """Log the cascade's signals every ``log_period_s`` (default: the config's); returns
    ``{signal name: LoggedSignal}`` (the names of :data:`SIGNAL_FIELDS` and those of
    :meth:`SensorChain.logged <biped_zmp.simulation.sensor_chain.SensorChain.logged>`; the
    outer loop's only when it is the cascade's own).

    The signals are stacked by one ``Multiplexer`` (``log_signals_mux``) into one
    ``VectorLogSink`` (``log_signals``); each :class:`LoggedSignal` is its rows there, with
    the sink's ``FindLog(context)``.  The samples are the same numbers one sink per signal
    would log, at the same times."""
    period = systems.config.log_period_s if log_period_s is None else log_period_s
    check_number("log_period_s", period, 0.0, MAX_LOG_PERIOD_S, lo_open=True, unit="s")
    plant, estimator, smc, outer = (
        systems.plant,
        systems.estimator,
        systems.inner_loop,
        systems.outer_loop,
    )
    ports = [
        ("state", plant.GetOutputPort("state")),
        ("true_zmp", plant.GetOutputPort("true_zmp")),
        ("load_cell_forces", plant.GetOutputPort("load_cell_forces")),
        ("zmp", estimator.GetOutputPort("zmp")),
        ("contact_valid", estimator.GetOutputPort("contact_valid")),
        ("motor_voltage_V", smc.GetOutputPort("motor_voltage_V")),
        ("sliding_variables", smc.GetOutputPort("sliding_variables")),
    ]
    if outer is not None:
        ports += [
            ("trunk_motor_reference", outer.GetOutputPort("trunk_motor_reference")),
            ("active_regulator", outer.GetOutputPort("active_regulator")),
        ]
    ports += [
        (name, systems.sources[name].get_output_port())
        for name in ("platform_motion", "foot_loads", "ankle_reference")
    ]
    chain = systems.sensor_chain
    ports += chain.logged() if chain is not None else []
    sizes = [port.size() for _, port in ports]
    mux = builder.AddNamedSystem("log_signals_mux", Multiplexer(sizes))
    for i, (_, port) in enumerate(ports):
        builder.Connect(port, mux.get_input_port(i))
    sink = LogVectorOutput(mux.get_output_port(), builder, period)
    sink.set_name("log_signals")
    loggers, start = {}, 0
    for (name, _), size in zip(ports, sizes):
        loggers[name] = LoggedSignal(sink, slice(start, start + size))
        start += size
    return loggers


def build_cascade_diagram(
    config: CascadeConfig | None = None, *, parts: CascadeParts | None = None
) -> CascadeDiagram:
    """The whole cascade as one sealed diagram: :func:`add_cascade`, its loggers
    (:func:`add_cascade_loggers`), exported outputs and the run monitors.

    Every input is driven by the configured sources.  Exported outputs (by name): ``zmp``,
    ``true_zmp``, ``contact_valid``, ``motor_state``, ``link_angles``, ``load_cell_forces``,
    ``motor_voltage_V``, ``sliding_variables``, ``trunk_motor_reference``.  Logged signals
    (``CascadeDiagram.loggers``): ``state``, ``true_zmp``, ``zmp``, ``contact_valid``,
    ``load_cell_forces``, ``motor_voltage_V``, ``sliding_variables``,
    ``trunk_motor_reference``, ``active_regulator``, ``platform_motion``, ``foot_loads``,
    ``ankle_reference``, and those of :meth:`SensorChain.logged
    <biped_zmp.simulation.sensor_chain.SensorChain.logged>`.  To replace the outer loop or
    add systems of your own, build with :func:`add_cascade` in your own builder; ``parts``
    replaces building blocks (:class:`CascadeParts`, e.g. the C++ ones of
    :func:`biped_zmp.simulation.cxx.build_cascade_diagram_cxx`).
    """
    config = CascadeConfig() if config is None else config
    parts = CascadeParts() if parts is None else parts
    builder = DiagramBuilder()
    systems = add_cascade(builder, config, parts=parts)
    plant, estimator, smc, outer = (
        systems.plant,
        systems.estimator,
        systems.inner_loop,
        systems.outer_loop,
    )
    loggers = add_cascade_loggers(builder, systems)
    for name, port in (
        ("zmp", estimator.GetOutputPort("zmp")),
        ("true_zmp", plant.GetOutputPort("true_zmp")),
        ("contact_valid", estimator.GetOutputPort("contact_valid")),
        ("motor_state", plant.GetOutputPort("motor_state")),
        ("link_angles", plant.GetOutputPort("link_angles")),
        ("load_cell_forces", plant.GetOutputPort("load_cell_forces")),
        ("motor_voltage_V", smc.GetOutputPort("motor_voltage_V")),
        ("sliding_variables", smc.GetOutputPort("sliding_variables")),
        ("trunk_motor_reference", outer.GetOutputPort("trunk_motor_reference")),
    ):
        builder.ExportOutput(port, name)
    monitors = None
    if parts.monitors:
        monitors = add_monitors(
            builder,
            plant,
            estimator,
            smc,
            outer,
            tipping=config.tipping,
            guard=config.numerical_guard,
            extra_guarded=systems.sensor_chain.guarded() if systems.sensor_chain else (),
        )
    diagram = builder.Build()
    diagram.set_name(parts.name)
    return CascadeDiagram(
        diagram=diagram,
        plant=plant,
        estimator=estimator,
        inner_loop=smc,
        outer_loop=outer,
        loggers=loggers,
        config=config,
        initial_state=systems.rest.plant_state,
        monitors=monitors,
        sensor_chain=systems.sensor_chain,
        systems=systems,
    )


def simulate_cascade(
    config: CascadeConfig | None = None, duration_s: float = 5.0, **simulate_options
) -> CascadeLog:
    """Build and run in one call (options as :meth:`CascadeDiagram.simulate`)."""
    return build_cascade_diagram(config).simulate(duration_s, **simulate_options)
