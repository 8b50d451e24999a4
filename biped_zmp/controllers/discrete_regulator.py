"""The outer loop's sampled speed regulator: from a continuous controller to ``x+ = A x + B e``.

Validation of a python-control controller, the speed regulator ``R(s) = s C(s)`` of eqs. 16-17
(Caballero et al. 2004, sec. 7), its Tustin or zero-order-hold discretisation with an exact
integrator, and the conditioning gain used for anti-windup and bumpless transfer by
:class:`biped_zmp.controllers.zmp_controller.ZmpHinfController`.
"""

from dataclasses import dataclass

import control as ct
import numpy as np
import scipy.linalg as sla

from biped_zmp.util.validation import check_choice, fail

__all__ = [
    "REGULATOR_OUTPUTS",
    "DISCRETIZATIONS",
    "DiscreteRegulator",
    "speed_regulator_tf",
    "discretize_regulator",
]

#: ``regulator_output`` values: the given controller maps the error to the trunk position
#: (the printed reading) or to its speed.
REGULATOR_OUTPUTS = ("position", "speed")
#: ``discretization`` values.
DISCRETIZATIONS = ("tustin", "zoh")


def _tf_coeffs(sys):
    num = np.atleast_1d(np.asarray(np.squeeze(sys.num[0][0]), dtype=float))
    den = np.atleast_1d(np.asarray(np.squeeze(sys.den[0][0]), dtype=float))
    return np.trim_zeros(num, "f") if np.any(num) else np.zeros(1), np.trim_zeros(den, "f")


def _validate_controller(sys, name: str) -> ct.TransferFunction:
    """Return a SISO continuous TransferFunction or raise ValueError naming ``name``."""
    if not isinstance(sys, (ct.TransferFunction, ct.StateSpace)):
        fail(name, "a python-control TransferFunction or StateSpace", type(sys).__name__)
    if sys.ninputs != 1 or sys.noutputs != 1:
        fail(name, "a SISO system (1 input, 1 output)", f"{sys.noutputs}x{sys.ninputs}")
    if not (sys.dt is None or sys.dt == 0):
        fail(name, "a continuous-time system (dt = 0)", f"dt={sys.dt}")
    if isinstance(sys, ct.StateSpace):
        mats = (sys.A, sys.B, sys.C, sys.D)
        if not all(np.all(np.isfinite(m)) for m in mats):
            fail(name, "finite state-space matrices", "non-finite entries")
        tf = ct.tf(sys)
        if sys.nstates > 0:
            tf = ct.minreal(tf, verbose=False)
    else:
        tf = sys
    num, den = _tf_coeffs(tf)
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))) or den.size == 0:
        fail(name, "finite transfer-function coefficients", "non-finite or zero denominator")
    if num.size > den.size:
        fail(
            name,
            "a proper system (numerator degree <= denominator degree)",
            f"degrees {num.size - 1}/{den.size - 1}",
        )
    return ct.tf(num, den)


def _origin_poles(den: np.ndarray, rel_tol: float = 1e-9) -> int:
    """Number of trailing (near-)zero coefficients: poles at the origin (|p| < ~rel_tol)."""
    m = 0
    d = den
    while d.size > 1 and abs(d[-1]) <= rel_tol * abs(d[-2]):
        d = d[:-1]
        m += 1
    return m


def speed_regulator_tf(
    controller, regulator_output: str = "position", name: str = "controller"
) -> ct.TransferFunction:
    """The continuous speed regulator R(s) (error -> trunk speed set point).

    Parameters
    ----------
    controller : control.TransferFunction or control.StateSpace
        SISO, continuous, proper.
    regulator_output : {"position", "speed"}
        ``"position"``: ``controller`` maps the error to the position set point (eq. 16/17) and
        ``R = s C``; a pole of C at the origin is cancelled exactly.  C must be strictly proper.
        ``"speed"``: ``R = C``.
    name : str
        Name used in error messages.

    Notes
    -----
    Eq. 16 prints ``C_red(s) = K_red N_red / (s D_red)`` (a pole at 0, relative degree 1) and
    eq. 17 writes the speed set point as ``s gamma_t = K_red N_red / D_red e``: the speed is
    ``s C_red e`` and the trunk *position* set point is ``C_red e``, the only reading under
    which the printed design closes a stable loop (``docs/readings.md``, (d)).  So with
    ``regulator_output="position"`` (the default of
    :class:`~biped_zmp.controllers.zmp_controller.ZmpControllerParams`) the system realises the
    speed regulator ``R(s) = s C(s)`` and the pole at 0 of C becomes the explicit position
    accumulator of :class:`~biped_zmp.controllers.zmp_controller.ZmpHinfController`.
    """
    tf = _validate_controller(controller, name)
    num, den = _tf_coeffs(tf)
    if regulator_output == "speed":
        return tf
    check_choice("regulator_output", regulator_output, REGULATOR_OUTPUTS)
    if not num.size < den.size:
        fail(
            name,
            "strictly proper when regulator_output='position' (s*C must be proper)",
            f"degrees {num.size - 1}/{den.size - 1}",
        )
    if _origin_poles(den) >= 1:
        return ct.tf(num, den[:-1])
    return ct.tf(np.append(num, 0.0), den)


@dataclass(frozen=True)
class DiscreteRegulator:
    """A discretised SISO speed regulator ``x+ = A x + B e``, ``v = C x + D e``.

    ``K`` is the conditioning (back-calculation) gain: ``x + K (v_target - v)`` has output
    ``v_target`` for the same error.  ``integrator_gain`` is k0 of the split-off pole at the
    origin (0 if none); its state is the last one.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: float
    K: np.ndarray
    integrator_gain: float
    continuous: ct.TransferFunction
    sample_period_s: float
    method: str

    @property
    def order(self) -> int:
        """Number of states."""
        return self.A.shape[0]

    def output(self, x, e: float) -> float:
        """``v = C x + D e``."""
        return float(self.C @ x + self.D * e)

    def conditioned_spectral_radius(self) -> float:
        """Spectral radius of ``A (I - K C)``: the state iteration while conditioned."""
        n = self.order
        if n == 0:
            return 0.0
        M = self.A @ (np.eye(n) - np.outer(self.K, self.C))
        return float(max(abs(np.linalg.eigvals(M))))

    def as_statespace(self) -> ct.StateSpace:
        """The regulator as a discrete python-control StateSpace (dt = the sample period)."""
        return ct.ss(
            self.A, self.B.reshape(-1, 1), self.C.reshape(1, -1), [[self.D]], self.sample_period_s
        )


def discretize_regulator(
    controller,
    sample_period_s: float,
    method: str = "tustin",
    regulator_output: str = "position",
    name: str = "controller",
) -> DiscreteRegulator:
    """Discretise a continuous regulator into a :class:`DiscreteRegulator`.

    The speed regulator ``R(s)`` (:func:`speed_regulator_tf`) is discretised by Tustin
    (``method="tustin"``, ``control.sample_system``) or zero-order hold (``"zoh"``).  Tustin
    keeps the frequency response closest over the loop band (warping ``(w T/2)^2/3`` is 7e-4
    relative at 100 rad/s); ZOH is exact for a sampled-and-held error (its step response
    equals the continuous one at the samples).

    Either maps a pole at 0 to z = 1 in exact arithmetic; to keep it *exactly* an integrator
    in floating point, a simple pole of R(s) at the origin is split off by partial fractions
    (``R = k0/s + R1``) and realised as an explicit accumulator with the diagonal entry 1.0
    exactly (Tustin: ``x+ = x + T e``, ``y = k0 x + k0 T/2 e``; ZOH: ``y = k0 x``).  A pole
    *near* 0 (eq. 15's -0.02) stays a stable pole at ``~exp(-0.02 T)``.  More than one pole
    of R(s) at the origin is rejected.

    The conditioning (back-calculation) gain is ``K = P C^T / (C P C^T)`` with P from the
    discrete Riccati equation of the regulator's (A_d, C_d) (Q = I, R = 1e-9 C C^T): it
    matches the output exactly, and the construction checks that the conditioned iteration
    ``A_d (I - K C_d)`` is stable (:meth:`DiscreteRegulator.conditioned_spectral_radius`).
    """
    check_choice("discretization", method, DISCRETIZATIONS)
    R = speed_regulator_tf(controller, regulator_output, name)
    num, den = _tf_coeffs(R)
    T = float(sample_period_s)
    m = _origin_poles(den)
    if m > 1:
        fail(
            name,
            "a speed regulator with at most one pole at the origin",
            f"{m} poles at the origin",
        )
    k0 = 0.0
    if m == 1:
        d1 = den[:-1]
        k0 = float(num[-1] / d1[-1])
        full = np.zeros(den.size)
        full[den.size - num.size :] = num
        rest = full - k0 * np.concatenate(([0.0], d1))
        q = rest[:-1]  # (num - k0 d1) / s: the constant term of rest is zero by construction
        R1 = ct.tf(np.trim_zeros(q, "f") if np.any(q) else [0.0], d1)
    else:
        R1 = R
    n1, d1_ = _tf_coeffs(R1)
    if d1_.size == 1 or not np.any(n1):  # static gain (possibly 0)
        A1 = np.zeros((0, 0))
        B1 = np.zeros(0)
        C1 = np.zeros(0)
        D1 = float(n1[-1] / d1_[0]) if (n1.size == 1 and d1_.size == 1) else 0.0
    else:
        ss1 = ct.tf2ss(R1)
        d = ct.sample_system(ss1, T, method=method)
        A1 = np.asarray(d.A, float)
        B1 = np.asarray(d.B, float).ravel()
        C1 = np.asarray(d.C, float).ravel()
        D1 = float(np.asarray(d.D).ravel()[0])
    if m == 1:
        n = A1.shape[0]
        A = np.zeros((n + 1, n + 1))
        A[:n, :n] = A1
        A[n, n] = 1.0
        B = np.append(B1, T)
        C = np.append(C1, k0)
        D = D1 + (0.5 * k0 * T if method == "tustin" else 0.0)
    else:
        A, B, C, D = A1, B1, C1, D1
    K = _conditioning_gain(A, C, name)
    return DiscreteRegulator(
        A=A, B=B, C=C, D=D, K=K, integrator_gain=k0, continuous=R, sample_period_s=T, method=method
    )


def _conditioning_gain(A: np.ndarray, C: np.ndarray, name: str) -> np.ndarray:
    n = A.shape[0]
    if n == 0 or not np.any(C):
        return np.zeros(n)
    r = 1e-9 * float(C @ C)
    try:
        P = sla.solve_discrete_are(A.T, C.reshape(-1, 1), np.eye(n), np.array([[r]]))
    except (np.linalg.LinAlgError, ValueError):
        P = np.eye(n)
    K = P @ C / float(C @ P @ C)
    rho = max(abs(np.linalg.eigvals(A @ (np.eye(n) - np.outer(K, C)))))
    if not rho < 1.0 + 1e-9:
        K = C / float(C @ C)  # minimum-norm fallback
        rho = max(abs(np.linalg.eigvals(A @ (np.eye(n) - np.outer(K, C)))))
        if not rho < 1.0 + 1e-9:
            fail(
                name,
                "a regulator whose conditioned iteration A(I - K C) is stable "
                "(observable realisation)",
                f"spectral radius {rho:.6g}",
            )
    return K
