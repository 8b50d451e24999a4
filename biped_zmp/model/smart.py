"""SMART nonlinear actuator: the crank-rocker four-bar between a motor and a joint.

The SMART drive (Special Mechatronic Actuator for Robot joinTs; Caballero et al. 2004, sec. 3,
Figs. 1-2) is a DC motor with a gearhead driving the *crank* of a four-bar linkage whose
*rocker* is the robot joint.  :class:`SmartLinkage` is its exact closed-form kinematics on
float, AutoDiffXd, Expression or float-array motor angles, :class:`SmartLinkageSystem` the
stateless Drake system, and :func:`ankle_smart_params` / :func:`trunk_smart_params` the
prototype's two designs.  The fit of eq. 1 and the error of the estimated model's sine reading
live in :mod:`biped_zmp.model.smart_eq1` (re-exported here).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from pydrake.systems.framework import LeafSystem_
from scipy.optimize import brentq

from biped_zmp.model import core, smart_eq1
from biped_zmp.model.core import SmartConstants
from biped_zmp.model.smart_eq1 import Eq1Fit, SinApproximationError, eq1_transmission_ratio
from biped_zmp.paper.equations import GEAR_RATIO, JOINT_AMPLITUDE_RAD, MOTOR_CENTRE_RAD
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.memo import BoundedMemo
from biped_zmp.util.scalar import backend_name
from biped_zmp.util.validation import check_number, fail, require

__all__ = [
    "MAX_HALF_SWING_DEG",
    "SmartLinkageParams",
    "SmartLinkage",
    "smart_linkage",
    "end_stop_motor_angles",
    "end_stop_tables",
    "Eq1Fit",
    "SinApproximationError",
    "SmartLinkageSystem",
    "SmartLinkageSystem_",
    "ankle_smart_params",
    "trunk_smart_params",
    "design_time_ratio_one_params",
    "eq1_transmission_ratio",
    "PAPER_GEAR_RATIO",
    "ANKLE_MOTOR_ANGLE_CENTRE",
    "TRUNK_MOTOR_ANGLE_CENTRE",
    "ANKLE_SIN_AMPLITUDE",
    "TRUNK_SIN_AMPLITUDE",
]

#: The largest rocker half swing a linkage may have [deg] (the core's arcsine; a crank-rocker
#: of the paper's kind swings about 10-30 degrees each way).
MAX_HALF_SWING_DEG = 80.0

#: Gearhead ratio, motor rad per crank rad (the 1/236 of the estimated model, sec. 8).
PAPER_GEAR_RATIO = GEAR_RATIO
#: Motor-angle centres of the estimated model (sec. 8) [motor rad].
ANKLE_MOTOR_ANGLE_CENTRE, TRUNK_MOTOR_ANGLE_CENTRE = MOTOR_CENTRE_RAD
#: Per-joint multipliers a_i of the estimated model, q_i ~ a_i sin(...) [rad].
ANKLE_SIN_AMPLITUDE, TRUNK_SIN_AMPLITUDE = JOINT_AMPLITUDE_RAD

#: The float core by backend name (biped_zmp.util.scalar.backend_name).
_BACKENDS = {"float": core, "numpy": core.NUMPY, "drake": core.DRAKE}

_LENGTH_FIELDS = (
    "crank_length_m",
    "coupler_length_m",
    "rocker_length_m",
    "ground_length_m",
)


@dataclass(frozen=True)
class SmartLinkageParams:
    """Geometry and drive of one SMART crank-rocker linkage.

    Parameters
    ----------
    crank_length_m : float
        Crank ``a`` [m], the real link on the gearhead output; must be the
        strictly shortest link.
    coupler_length_m : float
        Coupler ("rod") ``b`` [m], real link from crank tip to rocker tip.
    rocker_length_m : float
        Rocker ``c`` [m], virtual side from the joint axis to the coupler pin.
    ground_length_m : float
        Ground ``d`` [m], virtual side from crank axis to joint axis.
    gear_ratio : float
        Gearhead ratio ``N`` [motor rad / crank rad], > 0. Default 236.
    motor_angle_centre_rad : float
        ``gamma_c`` [motor rad], motor angle at joint mid travel (``q = 0``).
    assembly_branch : int
        +1 or -1: which of the two closures of the loop (open / crossed) is
        used; the rocker tip is ``O4 + c R(branch * beta) (A - O4)/|A - O4|``
        with ``beta`` the angle at ``O4`` of the triangle ``O4 A B``.
    crank_half : int
        +1 or -1: which of the two crank arcs between the toggles is the
        working travel. +1: from the folded toggle (``|O2 B| = b - a``)
        counter-clockwise to the extended toggle (``|O2 B| = a + b``);
        -1: from the extended toggle counter-clockwise to the folded one.

    Raises
    ------
    ValueError
        Non-positive or non-finite length or gear ratio; a loop that cannot
        be assembled (longest side >= sum of the other three); a crank that is
        not the strictly shortest link; a non-Grashof linkage
        (``s + l >= p + q``, the crank cannot turn fully); a branch / half
        not in {+1, -1}. The message names the field(s) and the allowed range.
    """

    crank_length_m: float
    coupler_length_m: float
    rocker_length_m: float
    ground_length_m: float
    gear_ratio: float = PAPER_GEAR_RATIO  # motor rad per crank rad
    motor_angle_centre_rad: float = 0.0  # motor rad, q(gamma_c) = 0
    assembly_branch: int = 1  # +1 or -1
    crank_half: int = 1  # +1 or -1

    def __post_init__(self):
        for name in _LENGTH_FIELDS + ("gear_ratio",):
            check_number(
                f"SmartLinkageParams.{name}",
                getattr(self, name),
                0.0,
                lo_open=True,
                allowed="a finite number in (0, inf)",
            )
        check_number("SmartLinkageParams.motor_angle_centre_rad", self.motor_angle_centre_rad)
        for name in ("assembly_branch", "crank_half"):
            value = getattr(self, name)
            require(
                value in (1, -1),
                f"SmartLinkageParams.{name}",
                "+1 and -1 (the two branches)",
                value,
            )
        lengths = {n: float(getattr(self, n)) for n in _LENGTH_FIELDS}
        longest = max(lengths, key=lengths.get)
        rest = sum(v for n, v in lengths.items() if n != longest)
        if lengths[longest] >= rest:
            raise ValueError(
                f"the loop cannot be assembled: {longest} = "
                f"{lengths[longest]:.6g} must be less than the sum of the other "
                f"three lengths ({rest:.6g}); allowed range for {longest} is "
                f"(0, {rest:.6g})"
            )
        a = lengths["crank_length_m"]
        others = {n: v for n, v in lengths.items() if n != "crank_length_m"}
        shortest_other = min(others, key=others.get)
        if not a < others[shortest_other]:
            raise ValueError(
                f"crank_length_m = {a:.6g} must be the strictly shortest link "
                f"for a crank-rocker: allowed range is (0, "
                f"{others[shortest_other]:.6g}) (< {shortest_other})"
            )
        if longest == "crank_length_m":  # pragma: no cover - excluded above
            raise ValueError("crank_length_m must not be the longest link")
        p_q = sum(v for n, v in others.items() if n != longest)
        if not a + lengths[longest] < p_q:
            names = [n for n in others if n != longest]
            raise ValueError(
                "Grashof condition violated (crank cannot turn fully, the "
                "loop cannot be assembled for every crank angle): "
                f"crank_length_m + {longest} = {a + lengths[longest]:.6g} must "
                f"be < {names[0]} + {names[1]} = {p_q:.6g}; allowed range for "
                f"crank_length_m is (0, {p_q - lengths[longest]:.6g})"
            )

    @property
    def lengths(self) -> tuple[float, float, float, float]:
        """``(a, b, c, d)`` = (crank, coupler, rocker, ground) [m]."""
        return (
            float(self.crank_length_m),
            float(self.coupler_length_m),
            float(self.rocker_length_m),
            float(self.ground_length_m),
        )


class SmartLinkage:
    """Exact kinematics of a SMART crank-rocker (closed-form loop closure).

    Parameters
    ----------
    params : SmartLinkageParams
        Geometry, gear ratio, centre and branch.

    Notes
    -----
    All kinematic methods accept ``gamma`` as ``float``, ``AutoDiffXd``,
    ``symbolic.Expression`` or a float numpy array and return the same type; no branching on
    the value is done. ``motor_angle``, the fits and the checks are float-only.

    The transmission ratio ``tr = dgamma/dq`` is finite in mid travel and grows without bound
    at the two toggle positions (crank and coupler collinear), which bound the joint travel
    ``[-q0, q0]``.  Crank and coupler ("rod") are real links, the rocker and the ground side
    are virtual; all four lengths differ.

    Conventions:

    * ``gamma`` [motor rad]: motor-shaft angle. The gearhead ratio ``N`` (``gear_ratio``, 236)
      relates it to the crank angle, ``phi = phi_c + (gamma - gamma_c) / N`` [rad].
    * ``gamma_c`` (``motor_angle_centre_rad``) is the motor angle at which the joint is at mid
      travel, ``q(gamma_c) = 0``, and ``phi_c`` is the corresponding crank angle. (Because of
      the finite coupler the crank is then slightly off the middle of its own travel between
      toggles; the toggle motor angles are therefore not exactly symmetric about ``gamma_c``.)
    * ``q`` [rad]: rocker angle relative to the bisector of its two extreme (toggle)
      positions, sign chosen so that ``dq/dgamma > 0`` inside the working travel. Hence
      ``joint_travel == (-q0, q0)`` exactly.
    * The working travel is the open motor-angle interval between two consecutive toggles,
      ``(gamma_min, gamma_max)``; the crank travel between them is
      ``(gamma_max - gamma_min)/N``, equal to pi for the time-ratio-one designs of
      :func:`ankle_smart_params` and :func:`trunk_smart_params` (``a^2 + d^2 = b^2 + c^2``).

    Geometry: crank pivot ``O2`` at the origin, rocker pivot ``O4 = (d, 0)``; crank tip
    ``A = a (cos phi, sin phi)``, rocker tip ``B = O4 + c (cos psi, sin psi)``, loop closure
    ``|B - A| = b``, i.e.

        G(phi, psi) = a^2 + c^2 + d^2 - b^2 + 2 d c cos(psi) - 2 a d cos(phi)
                      - 2 a c cos(psi - phi) = 0.

    The closed-form solution and its implicit derivatives (``psi' = -G_phi/G_psi``,
    ``psi'' = -(G_phiphi + 2 G_phipsi psi' + G_psipsi psi'^2)/G_psi``) are the float core's
    (:func:`biped_zmp.model.core.smart_joint`, on the constants :attr:`core`) in the backend of
    ``gamma``'s type.  ``G_psi = 0`` (coupler and
    rocker collinear) never happens in a Grashof crank-rocker, so the kinematics are smooth
    for every crank angle.
    """

    def __init__(self, params: SmartLinkageParams):
        self._p = params
        a, b, c, d = params.lengths
        self._a, self._b, self._c, self._d = a, b, c, d
        self._N = float(params.gear_ratio)
        self._gc = float(params.motor_angle_centre_rad)
        self._sig = float(params.assembly_branch)
        # The lengths and branch alone (the rocker direction of the setup below).
        self._geometry = SmartConstants(
            a, b, c, d, self._N, self._gc, self._sig, 0.0, 1.0, 1.0, 0.0
        )
        # The rocker direction u(phi) for the chosen branch.
        phi_e = self._toggle_crank_angle(extended=True)
        phi_f = self._toggle_crank_angle(extended=False)
        if params.crank_half == 1:
            start = phi_f
            span = (phi_e - phi_f) % (2.0 * math.pi)
        else:
            start = phi_e
            span = (phi_f - phi_e) % (2.0 * math.pi)
        self._phi_start, self._phi_end = start, start + span
        us = self._rocker_dir_float(self._phi_start)
        ue = self._rocker_dir_float(self._phi_end)
        m = (us[0] + ue[0], us[1] + ue[1])
        nm = math.hypot(*m)
        self._umid = (m[0] / nm, m[1] / nm)
        # Sign so that q increases from start to end.
        cross_e = self._umid[0] * ue[1] - self._umid[1] * ue[0]
        self._s = 1.0 if cross_e > 0 else -1.0
        self._q0 = self._s * math.atan2(cross_e, self._umid[0] * ue[0] + self._umid[1] * ue[1])
        # The core takes the rocker's angle from its mid direction by an arcsine
        # (core._rocker_swing), which needs the swing well below 90 degrees.
        require(
            abs(self._q0) <= math.radians(MAX_HALF_SWING_DEG),
            "SmartLinkageParams.lengths (rocker half swing)",
            f"a linkage whose rocker half swing is at most {MAX_HALF_SWING_DEG:g} deg",
            f"{math.degrees(abs(self._q0)):.3f} deg",
        )
        # Crank angle at joint mid travel, q(phi_c) = 0.
        self._phi_c = brentq(
            self._q_of_phi_float, self._phi_start, self._phi_end, xtol=1e-15, rtol=1e-15
        )
        self._gamma_min = self._gc + self._N * (self._phi_start - self._phi_c)
        self._gamma_max = self._gc + self._N * (self._phi_end - self._phi_c)
        self._fit_cache = {}
        self._core = self._constants()

    def _constants(self) -> SmartConstants:
        return SmartConstants(
            self._a,
            self._b,
            self._c,
            self._d,
            self._N,
            self._gc,
            self._sig,
            self._phi_c,
            self._s,
            self._umid[0],
            self._umid[1],
        )

    @property
    def core(self) -> SmartConstants:
        """The kinematic constants of :mod:`biped_zmp.model.core` (floats, or arrays over the
        copies of a batch built attribute by attribute)."""
        held = self.__dict__.get("_core")
        return held if held is not None else self._constants()

    # ------------------------------------------------------------------ setup
    @property
    def params(self) -> SmartLinkageParams:
        """The linkage parameters."""
        return self._p

    def _rocker_dir_float(self, phi):
        """Unit vector (cos psi, sin psi) of the rocker for crank angle phi (float)."""
        return core.smart_rocker_direction(self._geometry, float(phi))

    def _toggle_crank_angle(self, extended: bool) -> float:
        """Crank angle of the extended (a + b) or folded (b - a) toggle."""
        a, b, c, d = self._a, self._b, self._c, self._d
        r = a + b if extended else b - a
        ca = (r * r + d * d - c * c) / (2.0 * r * d)
        alpha = math.acos(max(-1.0, min(1.0, ca)))
        best, best_err = None, math.inf
        for sgn in (1.0, -1.0):
            beta = sgn * alpha  # direction of O2 -> B
            phi = beta if extended else beta + math.pi
            ux, uy = self._rocker_dir_float(phi)
            bx, by = d + c * ux, c * uy
            err = math.hypot(bx - r * math.cos(beta), by - r * math.sin(beta))
            if err < best_err:
                best, best_err = phi, err
        return best

    def _q_of_phi_float(self, phi):
        ux, uy = self._rocker_dir_float(phi)
        mx, my = self._umid
        return self._s * math.atan2(mx * uy - my * ux, mx * ux + my * uy)

    # -------------------------------------------------------------- kinematics
    def crank_angle(self, gamma):
        """Crank angle ``phi = phi_c + (gamma - gamma_c)/N`` [rad]."""
        return core.smart_crank_angle(self.core, gamma)

    def joint_angle(self, gamma):
        """Joint angle ``q`` [rad] for motor angle ``gamma`` [motor rad]."""
        return _BACKENDS[backend_name(gamma)].smart_joint_angle(self.core, gamma)

    def joint_angle_derivatives(self, gamma):
        """``(q, dq/dgamma, d2q/dgamma2)`` in closed form.

        Parameters
        ----------
        gamma : float, AutoDiffXd or Expression
            Motor angle [motor rad].

        Returns
        -------
        q : scalar
            Joint angle [rad].
        dq_dgamma : scalar
            Velocity ratio ``A_v = 1/tr`` [rad / motor rad].
        d2q_dgamma2 : scalar
            [rad / motor rad^2].
        """
        return _BACKENDS[backend_name(gamma)].smart_joint(self.core, gamma)

    def velocity_ratio(self, gamma):
        """``A_v = dq/dgamma`` [rad / motor rad]."""
        return self.joint_angle_derivatives(gamma)[1]

    def transmission_ratio(self, gamma):
        """``tr = dgamma/dq`` [motor rad / rad]; ``inf`` exactly at a toggle."""
        v = self.velocity_ratio(gamma)
        if isinstance(v, float) and v == 0.0:
            return math.inf
        return 1.0 / v

    def joint_rate(self, gamma, gamma_dot):
        """``q_dot = (dq/dgamma) gamma_dot`` [rad/s]."""
        return self.velocity_ratio(gamma) * gamma_dot

    # ----------------------------------------------------------------- travel
    @property
    def toggle_motor_angles(self) -> tuple[float, float]:
        """``(gamma_min, gamma_max)`` [motor rad], the toggles bounding the travel."""
        return (self._gamma_min, self._gamma_max)

    @property
    def joint_travel(self) -> tuple[float, float]:
        """``(q_min, q_max) = (-q0, q0)`` [rad]."""
        return (-self._q0, self._q0)

    @property
    def half_travel(self) -> float:
        """``q0`` [rad], rocker half swing."""
        return self._q0

    @property
    def crank_travel(self) -> float:
        """Crank angle between the two toggles [rad] (pi for time ratio 1)."""
        return self._phi_end - self._phi_start

    @property
    def centre_crank_offset(self) -> float:
        """``phi_c`` minus the middle of the crank travel [rad]."""
        return self._phi_c - 0.5 * (self._phi_start + self._phi_end)

    def check_motor_angle(self, gamma) -> None:
        """Raise ValueError unless ``gamma_min < gamma < gamma_max``."""
        g = gamma.value() if hasattr(gamma, "value") else gamma
        g = float(g)
        if not (self._gamma_min < g < self._gamma_max):
            fail(
                "gamma",
                f"the open interval ({self._gamma_min:.6f}, {self._gamma_max:.6f}) "
                "motor rad of the SMART travel, between the toggles",
                g,
            )

    def motor_angle(self, q: float) -> float:
        """Invert ``q(gamma)`` inside the travel (float only).

        Raises
        ------
        ValueError
            If ``q`` is outside ``[-q0, q0]``; names ``q`` and the range.
        """
        q = float(q)
        if not (-self._q0 <= q <= self._q0):
            fail("q", f"[{-self._q0:.9f}, {self._q0:.9f}] rad, the joint travel", q)
        if q == self._q0:
            return self._gamma_max
        if q == -self._q0:
            return self._gamma_min
        return brentq(
            lambda g: self.joint_angle(g) - q,
            self._gamma_min,
            self._gamma_max,
            xtol=1e-12,
            rtol=4 * np.finfo(float).eps,
        )

    # ---------------------------------------------------------- approximations
    def fit_eq1(
        self,
        fit_fraction: float = 0.95,
        n_xi: int = 3,
        n_zeta: int = 4,
        regularization: float = 1e-5,
        n_samples: int = 801,
    ) -> Eq1Fit:
        """:func:`biped_zmp.model.smart_eq1.fit_eq1` of this linkage, cached per argument
        set."""
        key = (fit_fraction, n_xi, n_zeta, regularization, n_samples)
        if key not in self._fit_cache:
            self._fit_cache[key] = smart_eq1.fit_eq1(
                self, fit_fraction, n_xi, n_zeta, regularization, n_samples
            )
        return self._fit_cache[key]

    def eq1_transmission_ratio(self, q, fit: Eq1Fit | None = None):
        """Eq. 1 at joint angle ``q`` with ``fit`` (default :meth:`fit_eq1`)."""
        return eq1_transmission_ratio(q, fit if fit is not None else self.fit_eq1())

    def sin_approximation_error(
        self, amplitude_rad: float | None = None, n_samples: int = 4001
    ) -> SinApproximationError:
        """:func:`biped_zmp.model.smart_eq1.sin_approximation_error` of this linkage
        (``amplitude_rad`` default: the half travel ``q0``)."""
        return smart_eq1.sin_approximation_error(self, amplitude_rad, n_samples)


# ------------------------------------------------------------------ designs
# Linkages by their parameters: a run builds the same two linkages several times (the
# resting point, the constants, the end stops, the travel check), each a root search.
_LINKAGES = BoundedMemo(SmartLinkage, limit=512)


def smart_linkage(params: SmartLinkageParams) -> SmartLinkage:
    """The :class:`SmartLinkage` of ``params``, one object shared by equal parameters (a
    linkage is not changed after its set-up)."""
    return _LINKAGES(params)


def _centre_crank_velocity_ratio(q0, rho, d=1.0, **kw):
    c = d / math.sqrt(rho * rho + math.cos(q0) ** 2)
    params = SmartLinkageParams(c * math.sin(q0), rho * c, c, d, **kw)
    lk = SmartLinkage(params)
    return lk.velocity_ratio(lk.params.motor_angle_centre_rad) * lk.params.gear_ratio


@functools.cache
def design_time_ratio_one_params(
    half_swing_rad: float,
    centre_crank_velocity_ratio: float,
    ground_length_m: float,
    gear_ratio: float = PAPER_GEAR_RATIO,
    motor_angle_centre_rad: float = 0.0,
    assembly_branch: int = 1,
    crank_half: int = 1,
) -> SmartLinkageParams:
    """Crank-rocker with given half swing, time ratio 1 and centre ``dq/dphi``.

    A crank travel of exactly pi between the toggles (time ratio 1) requires
    the two toggle positions of the rocker tip to lie on one line through the
    crank axis; the chord between them then has length ``2a`` and is at
    distance ``c cos(q0)`` from the joint axis and ``b`` from the crank axis
    (midpoint), so

        a = c sin(q0),   d^2 = b^2 + c^2 cos^2(q0)   (=> a^2 + d^2 = b^2 + c^2).

    The remaining shape parameter ``rho = b/c`` is solved (brentq) so that
    ``dq/dphi`` at joint mid travel (``q = 0``) equals
    ``centre_crank_velocity_ratio``; ``ground_length_m`` sets the scale.

    Raises
    ------
    ValueError
        If no ``rho`` in [0.4, 50] reaches the requested centre ratio.
    """
    kw = dict(gear_ratio=gear_ratio, assembly_branch=assembly_branch, crank_half=crank_half)
    target = float(centre_crank_velocity_ratio)
    q0 = float(half_swing_rad)

    def resid(rho):
        return _centre_crank_velocity_ratio(q0, rho, **kw) - target

    grid = np.geomspace(0.4, 50.0, 60)
    vals = []
    for r in grid:
        try:
            vals.append(resid(r))
        except ValueError:
            vals.append(np.nan)
    vals = np.array(vals)
    bracket = None
    for i in range(len(grid) - 1):
        if np.isfinite(vals[i]) and np.isfinite(vals[i + 1]) and vals[i] * vals[i + 1] <= 0:
            bracket = (grid[i], grid[i + 1])
            break
    if bracket is None:
        rng = (np.nanmin(vals) + target, np.nanmax(vals) + target)
        fail(
            "centre_crank_velocity_ratio",
            f"about ({rng[0]:.6f}, {rng[1]:.6f}), reachable with half_swing_rad = {q0!r} and "
            "time ratio 1",
            target,
        )
    rho = brentq(resid, *bracket, xtol=1e-15, rtol=1e-15)
    d = float(ground_length_m)
    c = d / math.sqrt(rho * rho + math.cos(q0) ** 2)
    return SmartLinkageParams(
        crank_length_m=c * math.sin(q0),
        coupler_length_m=rho * c,
        rocker_length_m=c,
        ground_length_m=d,
        motor_angle_centre_rad=float(motor_angle_centre_rad),
        **kw,
    )


def ankle_smart_params() -> SmartLinkageParams:
    """SMART of the ankle (joint 1): ``q0 = 1/6`` rad, ``gamma_c = 50``.

    Time ratio 1 (crank travel pi between toggles), ``dq/dphi = 1/6`` at
    joint mid travel, gear ratio 236. Lengths (ground chosen 0.12 m, the rest
    solved by :func:`design_time_ratio_one_params`):

    ====================  ===========
    crank ``a``           12.022 mm
    coupler ``b``         96.400 mm
    rocker ``c``          72.467 mm
    ground ``d``          120.000 mm
    ====================  ===========
    """
    return design_time_ratio_one_params(
        ANKLE_SIN_AMPLITUDE, ANKLE_SIN_AMPLITUDE, 0.12, PAPER_GEAR_RATIO, ANKLE_MOTOR_ANGLE_CENTRE
    )


def trunk_smart_params() -> SmartLinkageParams:
    """SMART of the trunk / upper joint (joint 2): ``q0 = 1/2`` rad, ``gamma_c = 270``.

    Time ratio 1 (crank travel pi between toggles), ``dq/dphi = 1/2`` at
    joint mid travel, gear ratio 236. Lengths (ground chosen 0.10 m, the rest
    solved by :func:`design_time_ratio_one_params`):

    ====================  ===========
    crank ``a``           36.352 mm
    coupler ``b``         74.647 mm
    rocker ``c``          75.825 mm
    ground ``d``          100.000 mm
    ====================  ===========
    """
    return design_time_ratio_one_params(
        TRUNK_SIN_AMPLITUDE, TRUNK_SIN_AMPLITUDE, 0.10, PAPER_GEAR_RATIO, TRUNK_MOTOR_ANGLE_CENTRE
    )


# ------------------------------------------------------------------- system


def end_stop_motor_angles(
    linkage: SmartLinkage, crank_limit_fraction: float
) -> tuple[float, float]:
    """``(lo, hi)`` [motor rad]: the crank end stops at ``crank_limit_fraction`` of the crank
    travel's half-width either side of its middle, between the toggles (the prototype's
    mechanical stops, ``EndStopParams``)."""
    check_number("crank_limit_fraction", crank_limit_fraction, 0.0, 1.0, lo_open=True, hi_open=True)
    lo, hi = linkage.toggle_motor_angles
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)
    return mid - crank_limit_fraction * half, mid + crank_limit_fraction * half


@template_system("SmartLinkageSystem_", __name__)
def SmartLinkageSystem_(T):
    """Scalar-type template of :class:`SmartLinkageSystem`."""

    class Impl(LeafSystem_[T]):
        """Stateless SMART transmission: motor state in, joint state out.

        .. pydrake_system::

            name: SmartLinkageSystem
            input_ports:
            - motor_state
            output_ports:
            - joint_state

        Ports
        -----
        motor_state : 2-vector
            ``[gamma, gamma_dot]``: motor-shaft angle [motor rad] and speed
            [motor rad/s].
        joint_state : 2-vector
            ``[q, q_dot]``: joint angle from mid travel [rad] and rate
            [rad/s], ``q = q(gamma)``, ``q_dot = (dq/dgamma) gamma_dot``.
            Direct feedthrough.

        Parameters
        ----------
        params : SmartLinkageParams
            Linkage parameters (default :func:`trunk_smart_params`).
        """

        def _construct(self, params: SmartLinkageParams | None = None, converter=None):
            LeafSystem_[T].__init__(self, converter)
            if params is None:
                params = trunk_smart_params()
            self.params = params
            self.linkage = SmartLinkage(params)
            self._in = self.DeclareVectorInputPort("motor_state", 2)
            self._out = self.DeclareVectorOutputPort(
                "joint_state",
                2,
                self._calc_joint_state,
                prerequisites_of_calc={self.input_port_ticket(self._in.get_index())},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, params=other.params, converter=converter)

        def get_motor_state_input_port(self):
            """Input port ``motor_state`` = [gamma, gamma_dot]."""
            return self._in

        def get_joint_state_output_port(self):
            """Output port ``joint_state`` = [q, q_dot]."""
            return self._out

        def _calc_joint_state(self, context, output):
            """joint_state = [q(gamma), (dq/dgamma) gamma_dot]."""
            x = self._in.Eval(context)
            gamma, gamma_dot = x[0], x[1]
            q, dq, _ = self.linkage.joint_angle_derivatives(gamma)
            output.SetFromVector(np.array([q, dq * gamma_dot]))

    return Impl


SmartLinkageSystem = SmartLinkageSystem_[None]


def end_stop_tables(linkages, crank_limit_fraction: float) -> tuple[list, list]:
    """``(lows, highs)`` [motor rad]: :func:`end_stop_motor_angles` of each linkage, in order."""
    lows, highs = [], []
    for link in linkages:
        lo, hi = end_stop_motor_angles(link, crank_limit_fraction)
        lows.append(lo)
        highs.append(hi)
    return lows, highs
