"""The compiled loop's set-up: its arguments built from a :class:`CascadeConfig` as the Drake
diagram builds its systems (the resting point, the sensor filter's initial state, the
discretised regulators, kept for the last few controllers, and the sources' tables)."""

from __future__ import annotations

import control
import numpy as np

from biped_zmp.controllers.inner_loop import (
    estimated_model_constants,
    sliding_mode_constants,
)
from biped_zmp.model import core
from biped_zmp.model.plant import plant_constants
from biped_zmp.model.prototype import resting_point
from biped_zmp.model.sensors import ForceSensorParams, sensor_constants
from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.simulation.cascade import (
    CascadeConfig,
    default_outer_loop_params,
    outer_loop_controller,
)
from biped_zmp.simulation.kernel_sources import faults_table, loads_table, profiles_table
from biped_zmp.simulation.monitors import TippingParams
from biped_zmp.util.memo import BoundedMemo
from biped_zmp.util.validation import fail

__all__ = ["regulator_key", "estimator_initial_state", "kernel_inputs"]


# The outer loop's construction (regulator discretisation, about 8 ms) for the last few
# controllers: the copies of a campaign share one controller, which never sees the sample.
_CONTROLLERS: list = []
_CONTROLLERS_KEPT = 8


def _controller(config: CascadeConfig, trunk0: float, proto):
    """The controller of ``config``'s outer loop; the initial set point only sets the run's
    initial state and region, not the controller.  ``proto``: the prototype's
    :class:`_PrototypeSetUp`."""
    # Keyed by the parameters themselves (those a prototype implies when none are given: a
    # campaign's copies differ in their prototype, rarely in these).
    params = config.outer_loop if config.outer_loop is not None else proto.outer
    key = (
        repr(params),
        config.closed_loop,
        config.k_ff,
        regulator_key(config.regulator_centre),
        regulator_key(config.regulator_end),
        tuple(regulator_key(r) for r in config.regulators or ()),
    )
    for entry in _CONTROLLERS:
        if entry[0] == key:
            return entry[2]
    value = outer_loop_controller(config, trunk0)
    # The entry holds the regulators, so that an identity key keeps its object's id.
    held = (config.regulator_centre, config.regulator_end, config.regulators)
    _CONTROLLERS.insert(0, (key, held, value))
    del _CONTROLLERS[_CONTROLLERS_KEPT:]
    return value


def regulator_key(regulator):
    """A regulator by its numbers (a campaign builds a new but equal object per run): a
    python-control state-space or transfer function by the bytes of its matrices or
    coefficients and its sample time; anything else by identity."""
    if regulator is None:
        return None
    if isinstance(regulator, control.StateSpace):
        mats = (regulator.A, regulator.B, regulator.C, regulator.D)
        return ("ss", regulator.dt) + tuple((m.shape, np.asarray(m, float).tobytes()) for m in mats)
    if isinstance(regulator, control.TransferFunction):
        coefs = [np.asarray(c, float).tobytes() for c in regulator.num_array.ravel()]
        coefs += [np.asarray(c, float).tobytes() for c in regulator.den_array.ravel()]
        return ("tf", regulator.dt, regulator.num_array.shape) + tuple(coefs)
    return ("object", id(regulator))


def _estimated_model_constants():
    # The paper's estimated motor model has no parameters (Caballero et al. 2004, sec. 6):
    # built once (its construction checks every number: 1 ms of a 10 ms set-up).
    if not _ESTIMATED:
        _ESTIMATED.append(estimated_model_constants(EstimatedMotorModel()))
    return _ESTIMATED[0]


_ESTIMATED: list = []
_STEADY: dict = {}


def _filter_steady_state(sensors: ForceSensorParams) -> np.ndarray:
    """One cell filter's state at steady state for a unit input: ``A x + B = 0``."""
    # Kept by the filter's polynomial, all its state space reads (a campaign's sensors differ
    # per sample only in the foot's mass and inertia).
    key = tuple(float(c) for c in sensors.filter_denominator)
    steady = _STEADY.get(key)
    if steady is None:
        A, B, _ = sensors.filter_state_space()
        steady = _STEADY[key] = np.linalg.solve(A, -B)
    return steady


class _PrototypeSetUp:
    """A prototype's resting points by initial motor angles, its plant constants and its
    default outer-loop parameters, built when first asked for.  Kept by the object (held
    here, so that its id keys no other; frozen, so the same numbers): copies that share a
    prototype object (a sweep's points, a batch run again) build them once, and a campaign's
    sample, one object per run, builds each once (the plant's own memo keeps 16)."""

    __slots__ = ("prototype", "rests", "_plant", "_outer")

    def __init__(self, prototype):
        self.prototype = prototype
        self.rests = {}
        self._plant = None
        self._outer = None

    def rest(self, g1, g2):
        """``resting_point`` at the initial motor angles (0.4 ms, most of it scipy's fsolve),
        keyed by the angles' bits."""
        key = tuple(None if v is None else float(v).hex() for v in (g1, g2))
        rest = self.rests.get(key)
        if rest is None:
            rest = self.rests[key] = resting_point(self.prototype, g1, g2)
        return rest

    @property
    def plant(self):
        if self._plant is None:
            self._plant = plant_constants(self.prototype)
        return self._plant

    @property
    def outer(self):
        if self._outer is None:
            self._outer = default_outer_loop_params(self.prototype)
        return self._outer


# What the set-up reads from the prototype alone, for the last few prototype objects, kept
# by the object's id (hashing a frozen prototype costs 0.1 ms; the entry holds the object,
# so that its id keys no other while it is kept).
_prototype_set_up = BoundedMemo(_PrototypeSetUp, limit=256, key=id)


def _foot_geometry_bits(foot) -> tuple:
    # sensor_constants reads only the foot's edges and cell positions (a campaign's samples
    # differ in the foot's mass and inertia); their bits, so that a -0.0 keys apart from a 0.0
    return tuple(
        float(v).hex()
        for v in (
            foot.rear_edge_position_m,
            foot.front_edge_position_m,
            foot.rear_cell_position_m,
            foot.front_cell_position_m,
        )
    )


def _default_sensor_chain(foot) -> tuple:
    sensors = ForceSensorParams(foot=foot)
    return sensor_constants(sensors), _filter_steady_state(sensors)


# The default sensors' constants by the foot's geometry: building ForceSensorParams (its
# filter's roots) costs 0.1 ms per run.
_default_sensors = BoundedMemo(_default_sensor_chain, limit=64, key=_foot_geometry_bits)


def _sensor_chain(config: CascadeConfig) -> tuple:
    """``(sensor_constants, one cell filter's steady state)`` of ``config``'s sensors."""
    if config.sensors is not None:
        return sensor_constants(config.sensors), _filter_steady_state(config.sensors)
    return _default_sensors(config.prototype.foot)


def _estimator_state(S, steady, forces) -> np.ndarray:
    x0 = []
    for f in forces:
        x0.extend((steady * f).tolist())
    x0.append(core.sensor_zmp(S, *core.sensor_calibrated(S, forces[0], forces[1]), 0.0)[0])
    return np.array(x0, dtype=float)


def estimator_initial_state(sensors: ForceSensorParams, cell_forces_N) -> np.ndarray:
    """The force-sensor estimator's initial state on ``cell_forces_N`` (rear, front) [N]:
    each cell's filter at steady state and the held ZMP of the calibrated loads, the numbers
    :class:`ForceSensorZmpEstimator` starts from (the same operations), without building the
    Drake system."""
    forces = tuple(float(v) for v in cell_forces_N)
    return _estimator_state(sensor_constants(sensors), _filter_steady_state(sensors), forces)


def kernel_inputs(config: CascadeConfig) -> dict:
    """The compiled loop's arguments for ``config`` (built as the Drake diagram builds its
    systems), without the duration and the log."""
    if config.fault_response != "none":
        # The fallback gate acts on the plausibility monitor's flags, which the kernel does
        # not compute.
        fail(
            "CascadeConfig.fault_response",
            "'none' on the kernel (use the Drake diagram for 'hold')",
            config.fault_response,
        )
    proto = _prototype_set_up(config.prototype)
    rest = proto.rest(config.initial_ankle_motor_rad, config.initial_trunk_motor_rad)
    S, steady = _sensor_chain(config)
    forces = tuple(float(v) for v in rest.cell_forces_N)
    x_est = _estimator_state(S, steady, forces)
    outer = _controller(config, rest.trunk_motor_rad, proto)
    params = outer.params
    tipping = config.tipping
    if tipping is True:
        tipping = TippingParams()
    foot = config.prototype.foot
    tip = (
        bool(tipping),
        float(tipping.zmp_limit) if tipping else 1.0,
        float(tipping.min_normal_load_N) if tipping else 0.0,
        float(foot.rear_cell_position_m),
        float(foot.front_cell_position_m),
        float(foot.centre_position_m),
        float(0.5 * foot.length_m),
    )
    g0 = float(rest.trunk_motor_rad)
    loop = (
        float(config.inner_loop.sample_period_s),
        float(params.error_sign),
        float(params.k_ff),
        float(config.zmp_reference),
        bool(params.zmp_loop_enabled),
        params.acceleration_output == "backward_difference",
    )
    if abs(params.sample_period_s - config.inner_loop.sample_period_s) > 1e-15:
        fail(
            "ZmpControllerParams.sample_period_s",
            f"the inner loop's {config.inner_loop.sample_period_s} s on the kernel",
            params.sample_period_s,
        )
    profiles, spline = profiles_table(config.platform_profiles)
    faults, fault_noise = faults_table(config.faults, config.inner_loop.sample_period_s)
    return dict(
        P=proto.plant,
        S=S,
        G=sliding_mode_constants(config.inner_loop),
        E=_estimated_model_constants(),
        O=outer.law_constants(),
        n_reg=int(outer.law_constants().n),
        loop=loop,
        profiles=profiles,
        spline=spline,
        loads=loads_table(config.foot_loads),
        faults=faults,
        fault_noise=fault_noise,
        ankle=(
            float(rest.ankle_motor_rad),
            float(config.ankle_amplitude_rad),
            float(config.ankle_frequency_hz),
            float(config.ankle_start_time_s),
        ),
        X0=np.concatenate([rest.plant_state, x_est]).astype(float),
        trunk0=g0,
        active0=int(outer.initial_region(g0)),
        noise_std=float(config.force_noise_std_N),
        seed=int(config.noise_seed),
        tipping=tip,
        guard=bool(config.numerical_guard),
    )
