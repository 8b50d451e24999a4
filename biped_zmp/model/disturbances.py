"""Disturbance sources of the experiments (Caballero et al. 2004, secs. 8-9): platform tilt,
foot loads, ankle reference motion.

Each is a small LeafSystem whose output is a closed-form function of time, so there is no
state to integrate and scalar conversion is not needed (sources sit outside the linearized
sub-diagram).
"""

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import LeafSystem
from pydrake.trajectories import PiecewisePolynomial

from biped_zmp.model.params import FootParams
from biped_zmp.util.validation import check_number, fail, is_number, range_text, require

__all__ = [
    "MAX_TILT_RAD",
    "MAX_RISE_TIME_S",
    "MAX_FREQUENCY_HZ",
    "MAX_LOAD_MASS_KG",
    "MAX_EVENT_TIME_S",
    "MAX_ANKLE_AMPLITUDE_MOTOR_RAD",
    "check_tilt",
    "check_rise_time",
    "check_frequency",
    "check_start_time",
    "check_load_mass",
    "check_load_position",
    "check_ankle_amplitude",
    "PlatformStep",
    "PlatformSinusoid",
    "sinusoid_with_fade_in",
    "platform_step_value",
    "PlatformProfile",
    "FootLoad",
    "LOAD_PLACEMENT_SHAPES",
    "MAX_PLACEMENT_S",
    "foot_load_fraction",
    "check_placement",
    "PlatformMotionSource",
    "FootLoadSource",
    "AnkleReferenceSource",
]

# The allowed ranges of every disturbance field: the dataclasses below, the scenario files
# (biped_zmp.experiments.scenarios) and the command line all check against these.
#: Largest |platform tilt| of a step, sinusoid or profile [rad] (about 29 degrees).
MAX_TILT_RAD = 0.5
#: Longest rise time of a platform step [s].
MAX_RISE_TIME_S = 10.0
#: Highest frequency of the sinusoidal disturbances [Hz].
MAX_FREQUENCY_HZ = 20.0
#: Heaviest single mass placed on the foot [kg].
MAX_LOAD_MASS_KG = 20.0
#: Latest time of a disturbance event (start, place, remove, profile sample) [s].
MAX_EVENT_TIME_S = 1e4
#: Largest |ankle reference sinusoid| [motor rad] (the SMART travel is narrower still).
MAX_ANKLE_AMPLITUDE_MOTOR_RAD = 300.0
#: How a foot load's mass comes onto (and off) the foot over ``placement_s``: at once, at a
#: constant rate, or along a half cosine (zero rate at both ends).  The index is the shape
#: code :func:`foot_load_fraction` takes.
LOAD_PLACEMENT_SHAPES = ("step", "ramp", "cosine")
#: Longest placement of a foot load [s]: a hand sets a mass down in some tenths of a second.
MAX_PLACEMENT_S = 5.0


def check_tilt(name: str, value) -> float:
    """A platform tilt [rad] in [-MAX_TILT_RAD, MAX_TILT_RAD]."""
    return check_number(name, value, -MAX_TILT_RAD, MAX_TILT_RAD, unit="rad")


def check_rise_time(name: str, value) -> float:
    """A rise time [s] in (0, MAX_RISE_TIME_S]."""
    return check_number(
        name,
        value,
        0.0,
        MAX_RISE_TIME_S,
        lo_open=True,
        allowed=f"a finite number > 0 and <= {MAX_RISE_TIME_S:g} s",
    )


def check_frequency(name: str, value) -> float:
    """A disturbance frequency [Hz] in (0, MAX_FREQUENCY_HZ]."""
    return check_number(name, value, 0.0, MAX_FREQUENCY_HZ, lo_open=True, unit="Hz")


def check_start_time(name: str, value, duration_s: float | None = None) -> float:
    """An event time [s] in [0, MAX_EVENT_TIME_S], or in [0, duration_s) inside a run of
    ``duration_s``."""
    if duration_s is None:
        return check_number(name, value, 0.0, MAX_EVENT_TIME_S, unit="s")
    return check_number(
        name, value, 0.0, duration_s, hi_open=True, allowed=f"[0, duration_s = {duration_s}) s"
    )


def check_load_mass(name: str, value) -> float:
    """A mass on the foot [kg] in (0, MAX_LOAD_MASS_KG]."""
    return check_number(name, value, 0.0, MAX_LOAD_MASS_KG, lo_open=True, unit="kg")


def check_load_position(name: str, value, foot: FootParams | None = None) -> float:
    """A position along the foot [m], between its rear and front edges."""
    foot = FootParams() if foot is None else foot
    lo, hi = foot.rear_edge_position_m, foot.front_edge_position_m
    return check_number(
        name, value, lo, hi, allowed=f"{range_text(lo, hi, unit='m')} (on the foot)"
    )


def check_ankle_amplitude(name: str, value) -> float:
    """An ankle sinusoid amplitude [motor rad] within +-MAX_ANKLE_AMPLITUDE_MOTOR_RAD."""
    return check_number(
        name, value, -MAX_ANKLE_AMPLITUDE_MOTOR_RAD, MAX_ANKLE_AMPLITUDE_MOTOR_RAD, unit="motor rad"
    )


@dataclass
class PlatformStep:
    """A step of the platform tilt, smoothed by a cosine ramp of ``rise_time_s``.

    A true step of position needs infinite acceleration; the ramp's acceleration peak
    ``pi^2 A / (2 T^2)`` is what excites the ZMP transient of Fig. 23.
    """

    amplitude_rad: float = 0.0
    start_time_s: float = 1.0
    rise_time_s: float = 0.2

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "PlatformStep", duration_s: float | None = None) -> None:
        """Raise ValueError naming the first field (``path.field``) outside its range;
        inside a run of ``duration_s`` the step starts before its end."""
        check_tilt(f"{path}.amplitude_rad", self.amplitude_rad)
        check_start_time(f"{path}.start_time_s", self.start_time_s, duration_s)
        check_rise_time(f"{path}.rise_time_s", self.rise_time_s)

    def __call__(self, t: float):
        return platform_step_value(t, self.amplitude_rad, self.start_time_s, self.rise_time_s)


def platform_step_value(t, amplitude, start_time_s, rise_time_s):
    """Value, rate and acceleration of a cosine ramp of ``amplitude`` from ``start_time_s``
    over ``rise_time_s``, then constant (plain floats and ``math``: the compiled kernel
    runs this same function)."""
    tau = (t - start_time_s) / rise_time_s
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    if tau >= 1.0:
        return amplitude, 0.0, 0.0
    w = math.pi / rise_time_s
    a = amplitude
    return (
        0.5 * a * (1 - math.cos(math.pi * tau)),
        0.5 * a * w * math.sin(math.pi * tau),
        0.5 * a * w * w * math.cos(math.pi * tau),
    )


@dataclass
class PlatformSinusoid:
    """``A sin(2 pi f (t - t0))`` for ``t >= t0`` (faded in over one period to avoid a jerk)."""

    amplitude_rad: float = 0.0
    frequency_hz: float = 0.5
    start_time_s: float = 1.0

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "PlatformSinusoid", duration_s: float | None = None) -> None:
        """Raise ValueError naming the first field (``path.field``) outside its range."""
        check_tilt(f"{path}.amplitude_rad", self.amplitude_rad)
        check_frequency(f"{path}.frequency_hz", self.frequency_hz)
        check_start_time(f"{path}.start_time_s", self.start_time_s, duration_s)

    def __call__(self, t: float):
        return sinusoid_with_fade_in(t, self.amplitude_rad, self.frequency_hz, self.start_time_s)


def sinusoid_with_fade_in(t, amplitude, frequency_hz, start_time_s):
    """Value, rate and acceleration of ``A e(t) sin(w tau)`` with a smooth one-period fade-in
    ``e = (1 - cos(pi tau / T)) / 2`` (T = one period), then plain sinusoid (plain floats and
    ``math``: the compiled kernel runs this same function)."""
    tau = t - start_time_s
    if tau <= 0.0:
        return 0.0, 0.0, 0.0
    w = 2 * math.pi * frequency_hz
    period = 1.0 / frequency_hz
    s, c = math.sin(w * tau), math.cos(w * tau)
    if tau >= period:
        return amplitude * s, amplitude * w * c, -amplitude * w * w * s
    v = math.pi / period
    e = 0.5 * (1 - math.cos(v * tau))
    ed = 0.5 * v * math.sin(v * tau)
    edd = 0.5 * v * v * math.cos(v * tau)
    return (
        amplitude * e * s,
        amplitude * (ed * s + e * w * c),
        amplitude * (edd * s + 2 * ed * w * c - e * w * w * s),
    )


@dataclass
class PlatformProfile:
    """An arbitrary tilt profile through given (time, tilt) samples, cubic with continuous
    acceleration (Drake ``PiecewisePolynomial``)."""

    times_s: list[float] = field(default_factory=lambda: [0.0, 1.0])
    tilts_rad: list[float] = field(default_factory=lambda: [0.0, 0.0])

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "PlatformProfile", duration_s: float | None = None) -> None:
        """Raise ValueError naming the first field (``path.field``) outside its range.
        (Samples may lie past a run's end: the profile is then cut there.)"""
        n = f"{path}."
        for name in ("times_s", "tilts_rad"):
            value = getattr(self, name)
            if isinstance(value, np.ndarray) and value.ndim == 1:
                setattr(self, name, value.tolist())
            elif not isinstance(value, (list, tuple)):
                fail(n + name, "a list of numbers", value)
        if len(self.times_s) < 2 or len(self.times_s) != len(self.tilts_rad):
            fail(
                n + "times_s",
                f"a list of >= 2 times, as long as tilts_rad ({len(self.tilts_rad)} values)",
                self.times_s,
            )
        for i, v in enumerate(self.times_s):
            check_start_time(f"{n}times_s[{i}]", v)
            if i and not v > self.times_s[i - 1]:
                fail(
                    f"{n}times_s[{i}]",
                    f"> times_s[{i - 1}] = {self.times_s[i - 1]} (strictly increasing)",
                    v,
                )
        for i, v in enumerate(self.tilts_rad):
            check_tilt(f"{n}tilts_rad[{i}]", v)

    def _spline(self):
        """(trajectory, first and second derivative, last time, last tilt), built from the
        current samples on first use (a YAML loader sets the fields after construction)."""
        key = (tuple(self.times_s), tuple(self.tilts_rad))
        cached = self.__dict__.get("_spline_cache")
        if cached is None or cached[0] != key:
            t = np.asarray(self.times_s, dtype=float)
            y = np.asarray(self.tilts_rad, dtype=float)
            traj = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
                t, y.reshape(1, -1), np.zeros((1, 1)), np.zeros((1, 1))
            )
            cached = (key, (traj, traj.derivative(1), traj.derivative(2), t[-1], y[-1]))
            self.__dict__["_spline_cache"] = cached
        return cached[1]

    @property
    def _traj(self):
        return self._spline()[0]

    @property
    def _d1(self):
        return self._spline()[1]

    @property
    def _d2(self):
        return self._spline()[2]

    @property
    def _t_end(self):
        return self._spline()[3]

    @property
    def _y_end(self):
        return self._spline()[4]

    def __call__(self, t: float):
        if t >= self._t_end:
            return self._y_end, 0.0, 0.0
        t = max(t, 0.0)
        return (self._traj.value(t)[0, 0], self._d1.value(t)[0, 0], self._d2.value(t)[0, 0])


@dataclass
class FootLoad:
    """A calibrated mass placed on the foot at ``place_time_s`` and removed at
    ``remove_time_s`` (``inf``: never).  Sec. 8 places 0.5, 1 and 2 kg at front or rear.

    ``placement_s`` and ``placement_shape`` (:data:`LOAD_PLACEMENT_SHAPES`) say how the weight
    comes onto the foot: with ``"step"`` (the default) all of it at ``place_time_s``; with
    ``"ramp"`` or ``"cosine"`` the fraction on the foot rises from 0 at ``place_time_s`` to 1
    at ``place_time_s + placement_s`` (a hand letting go of the mass), and falls the same way
    from ``remove_time_s`` (:func:`foot_load_fraction`).

    ``position_m`` must lie on ``foot`` (default: the prototype's, edges at +-0.10 m);
    :class:`biped_zmp.simulation.cascade.CascadeConfig` checks it again on its own foot."""

    mass_kg: float = 1.0
    position_m: float = 0.09  # forward of the ankle along the foot
    place_time_s: float = 1.0
    remove_time_s: float = math.inf
    # Not a scenario-file field: the scenario checks the position on its prototype's foot.
    foot: FootParams | None = field(
        default=None, repr=False, compare=False, metadata={"yaml": False}
    )
    placement_s: float = 0.0
    placement_shape: str = "step"

    def __post_init__(self):
        self.validate()

    def validate(self, path: str = "FootLoad", duration_s: float | None = None, foot=None) -> None:
        """Raise ValueError naming the first field (``path.field``) outside its range: on
        ``foot`` (default: this load's own, else the prototype's), placed before the end of
        a run of ``duration_s``."""
        if self.foot is not None and not isinstance(self.foot, FootParams):
            fail(f"{path}.foot", "a FootParams or None", type(self.foot).__name__)
        check_load_mass(f"{path}.mass_kg", self.mass_kg)
        check_load_position(f"{path}.position_m", self.position_m, foot or self.foot)
        check_start_time(f"{path}.place_time_s", self.place_time_s, duration_s)
        check_placement(path, self.placement_shape, self.placement_s)
        if self.placement_s == 0.0:
            allowed = (
                f"a number in (place_time_s = {self.place_time_s:g}, "
                f"{MAX_EVENT_TIME_S:g}] s, or inf (never removed; .inf in YAML)"
            )
        else:
            allowed = (
                f"a number in [place_time_s + placement_s = "
                f"{self.place_time_s + self.placement_s:g}, {MAX_EVENT_TIME_S:g}] s, "
                "or inf (never removed; .inf in YAML)"
            )
        ok = is_number(self.remove_time_s) and (
            self.remove_time_s == math.inf
            or (
                self.place_time_s < self.remove_time_s <= MAX_EVENT_TIME_S
                and self.remove_time_s >= self.place_time_s + self.placement_s
            )
        )
        require(ok, f"{path}.remove_time_s", allowed, self.remove_time_s)

    @property
    def shape_code(self) -> int:
        """Index of ``placement_shape`` in :data:`LOAD_PLACEMENT_SHAPES`."""
        return LOAD_PLACEMENT_SHAPES.index(self.placement_shape)

    @property
    def off_time_s(self) -> float:
        """When the last of the mass has left the foot [s]."""
        return self.remove_time_s + self.placement_s

    def fraction_at(self, t: float) -> float:
        """Fraction of the mass on the foot at ``t`` (:func:`foot_load_fraction`)."""
        return foot_load_fraction(
            t, self.place_time_s, self.remove_time_s, self.placement_s, self.shape_code
        )


def check_placement(path: str, shape, placement_s) -> None:
    """``{path}.placement_shape`` one of :data:`LOAD_PLACEMENT_SHAPES` and
    ``{path}.placement_s`` 0 for a step, in (0, :data:`MAX_PLACEMENT_S`] s otherwise."""
    require(
        shape in LOAD_PLACEMENT_SHAPES,
        f"{path}.placement_shape",
        " or ".join(repr(x) for x in LOAD_PLACEMENT_SHAPES),
        shape,
    )
    if shape == "step":
        require(
            is_number(placement_s) and placement_s == 0.0,
            f"{path}.placement_s",
            "0 with placement_shape 'step' (give 'ramp' or 'cosine' for a gradual placement)",
            placement_s,
        )
    else:
        check_number(
            f"{path}.placement_s", placement_s, 0.0, MAX_PLACEMENT_S, lo_open=True, unit="s"
        )


def _rise(tau, shape_code):
    """0 -> 1 over tau in [0, 1]: linear (1) or half cosine (2)."""
    if tau <= 0.0:
        return 0.0
    if tau >= 1.0:
        return 1.0
    if shape_code == 1:
        return tau
    return 0.5 * (1.0 - math.cos(math.pi * tau))


def foot_load_fraction(t, place_time_s, remove_time_s, placement_s, shape_code):
    """Fraction (0..1) of a foot load's mass on the foot at ``t``.

    ``shape_code`` indexes :data:`LOAD_PLACEMENT_SHAPES`; with 0 (step) or ``placement_s``
    = 0 the mass is on for ``place_time_s <= t < remove_time_s``, as before.  Plain floats
    and ``math``: the compiled kernel runs this same function.
    """
    if shape_code == 0 or placement_s <= 0.0:
        return 1.0 if place_time_s <= t < remove_time_s else 0.0
    if t < place_time_s:
        return 0.0
    if t < remove_time_s:
        return _rise((t - place_time_s) / placement_s, shape_code)
    return 1.0 - _rise((t - remove_time_s) / placement_s, shape_code)


class PlatformMotionSource(LeafSystem):
    """Tilt, tilt rate and tilt acceleration of the platform as closed-form functions of time.

    .. pydrake_system::

        name: PlatformMotionSource
        output_ports:
        - platform_motion

    ``platform_motion`` (3): tilt [rad] (heel down positive), rate [rad/s], accel [rad/s^2].
    The tilts of all ``profiles`` add.
    """

    def __init__(self, profiles=()):
        super().__init__()
        self._profiles = list(profiles)
        # A level platform's zeros are computed once per context, not at every RK3 stage.
        self.DeclareVectorOutputPort(
            "platform_motion",
            3,
            self._calc_platform_motion,
            prerequisites_of_calc={self.time_ticket() if self._profiles else self.nothing_ticket()},
        )

    def value_at(self, t: float) -> np.ndarray:
        """Tilt, rate and acceleration at time ``t``: the sum of the profiles (the batched
        simulation calls this without a Drake context)."""
        total = np.zeros(3)
        for profile in self._profiles:
            total += profile(t)
        return total

    def _calc_platform_motion(self, context, output):
        """platform_motion: the sum of the profiles at the context time."""
        output.SetFromVector(self.value_at(context.get_time()))


class FootLoadSource(LeafSystem):
    """The masses on the foot at time t, in the plant's two load slots.

    .. pydrake_system::

        name: FootLoadSource
        output_ports:
        - foot_loads

    At most two loads may be on the foot at the same time (the plant has two slots).
    """

    def __init__(self, loads=()):
        super().__init__()
        self._loads = list(loads)
        for t in sorted({ld.place_time_s for ld in self._loads}):
            on = [ld for ld in self._loads if ld.place_time_s <= t < ld.off_time_s]
            require(
                len(on) <= 2,
                f"FootLoadSource.loads (loads on the foot at t = {t} s)",
                "at most 2 at a time",
                len(on),
            )
        # No loads: the zeros are computed once per context, not at every RK3 stage.
        self.DeclareVectorOutputPort(
            "foot_loads",
            4,
            self._calc_foot_loads,
            prerequisites_of_calc={self.time_ticket() if self._loads else self.nothing_ticket()},
        )

    def value_at(self, t: float) -> np.ndarray:
        """The loads on the foot at time ``t`` in the plant's two slots (mass, position,
        mass, position); a load being placed or removed counts with the fraction of its mass
        on the foot (:func:`foot_load_fraction`)."""
        value = np.zeros(4)
        slot = 0
        for ld in self._loads:
            fraction = ld.fraction_at(t)
            if fraction > 0.0:
                value[2 * slot] = fraction * ld.mass_kg
                value[2 * slot + 1] = ld.position_m
                slot += 1
        return value

    def _calc_foot_loads(self, context, output):
        """foot_loads: the loads on the foot at the context time, in the plant's two slots."""
        output.SetFromVector(self.value_at(context.get_time()))


class AnkleReferenceSource(LeafSystem):
    """Ankle motor reference: centre plus an optional sinusoid (experiment E5).

    .. pydrake_system::

        name: AnkleReferenceSource
        output_ports:
        - ankle_reference

    ``ankle_reference`` (3): position [motor rad], speed [motor rad/s], accel [motor rad/s^2].
    """

    def __init__(
        self,
        centre_rad: float,
        amplitude_rad: float = 0.0,
        frequency_hz: float = 0.5,
        start_time_s: float = 1.0,
    ):
        super().__init__()
        check_number("AnkleReferenceSource.centre_rad", centre_rad, unit="motor rad")
        check_ankle_amplitude("AnkleReferenceSource.amplitude_rad", amplitude_rad)
        check_frequency("AnkleReferenceSource.frequency_hz", frequency_hz)
        check_start_time("AnkleReferenceSource.start_time_s", start_time_s)
        self._args = (float(amplitude_rad), float(frequency_hz), float(start_time_s))
        self._centre = float(centre_rad)
        self.DeclareVectorOutputPort(
            "ankle_reference",
            3,
            self._calc_ankle_reference,
            prerequisites_of_calc={self.time_ticket()},
        )

    def value_at(self, t: float) -> np.ndarray:
        """Position, speed and acceleration at time ``t``: the centre plus the faded-in
        sinusoid."""
        y = sinusoid_with_fade_in(t, *self._args)
        return np.array([self._centre + y[0], y[1], y[2]])

    def _calc_ankle_reference(self, context, output):
        """ankle_reference: centre plus the faded-in sinusoid and its two derivatives."""
        output.SetFromVector(self.value_at(context.get_time()))
