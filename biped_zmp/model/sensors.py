"""Force-sensor chain: load cells -> hardware amplifier and filter -> ZMP (Caballero et al.
2004, Fig. 12).

Each load cell's signal passes through the same unity-DC-gain fourth-order low-pass filter
whose poles are eq. 9's (:data:`biped_zmp.paper.equations.G_P_DEN`, the physical home of eq. 9's
lag: ``docs/calibration.md``).  The ZMP is the centre of pressure of the filtered cell loads,
normalised to half the foot length (+-1 = foot edges, positive toward the toes).  Below
``min_normal_load_N`` the ZMP holds its last valid value, kept in a continuous state that
follows the live ZMP with a short time constant, so the estimator stays purely continuous and
Drake's ``Linearize`` works on plant + estimator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.framework import BasicVector_, LeafSystem_

from biped_zmp.model import core
from biped_zmp.model.core import SensorConstants
from biped_zmp.model.params import FootParams
from biped_zmp.paper.equations import G_P_DEN
from biped_zmp.util.drake_templates import template_system
from biped_zmp.util.scalar import backend_name
from biped_zmp.util.validation import check_positive, fail, require

__all__ = [
    "ForceSensorParams",
    "ForceSensorZmpEstimator",
    "ForceSensorZmpEstimator_",
    "sensor_constants",
]

#: The float core by backend name (biped_zmp.util.scalar.backend_name).
_BACKENDS = {"float": core, "numpy": core.NUMPY, "drake": core.DRAKE}


@dataclass(frozen=True)
class ForceSensorParams:
    """The amplifier, filter and ZMP computation."""

    # Monic, highest power first, unity DC gain: eq. 9's four poles.
    filter_denominator: tuple = G_P_DEN
    cell_offsets_N: tuple = (0.0, 0.0)  # (rear, front) zero offsets added after the filter
    cell_gains: tuple = (1.0, 1.0)  # (rear, front) calibration gains (1 = exact)
    min_normal_load_N: float = 5.0  # below this the contact is not valid
    hold_time_constant_s: float = 0.005
    foot: FootParams = field(default_factory=FootParams)

    def __post_init__(self):
        name = "ForceSensorParams.filter_denominator"
        den = tuple(float(c) for c in self.filter_denominator)
        require(
            len(den) >= 2 and den[0] == 1.0,
            name,
            "a monic polynomial of degree >= 1, highest power first",
            self.filter_denominator,
        )
        roots = np.roots(den)
        if not np.all(roots.real < 0):
            fail(
                name,
                f"a stable filter (all roots with negative real part; roots {roots})",
                self.filter_denominator,
            )
        for name in ("cell_offsets_N", "cell_gains"):
            value = getattr(self, name)
            require(
                len(value) == 2 and all(math.isfinite(v) for v in value),
                f"ForceSensorParams.{name}",
                "two finite numbers (rear, front)",
                value,
            )
        require(
            all(g > 0 for g in self.cell_gains),
            "ForceSensorParams.cell_gains",
            "> 0",
            self.cell_gains,
        )
        for name in ("min_normal_load_N", "hold_time_constant_s"):
            check_positive(f"ForceSensorParams.{name}", getattr(self, name))
        require(
            isinstance(self.foot, FootParams),
            "ForceSensorParams.foot",
            "a FootParams",
            type(self.foot).__name__,
        )

    def filter_state_space(self):
        """Scaled companion form (A, B, C) of the unity-DC-gain filter of one cell.

        State k is the (k)-th time derivative of the filtered force divided by w0^k,
        w0 = den[-1]^(1/n) the filter's natural frequency: every state is in newtons and of
        comparable size, which keeps the error-controlled integrator from chasing the huge
        raw higher derivatives the 556 Hz inner-loop chatter puts into the cell forces.
        """
        den = np.asarray(self.filter_denominator, dtype=float)
        n = len(den) - 1
        A = np.zeros((n, n))
        A[:-1, 1:] = np.eye(n - 1)
        A[-1, :] = -den[:0:-1]
        B = np.zeros(n)
        B[-1] = den[-1]
        C = np.zeros(n)
        C[0] = 1.0
        w0 = den[-1] ** (1.0 / n)
        scale = w0 ** -np.arange(n)  # z = diag(scale) x
        A = (scale[:, None] * A) / scale[None, :]
        B = scale * B
        C = C / scale
        return A, B, C


def sensor_constants(params: ForceSensorParams) -> SensorConstants:
    """The float core's :class:`~biped_zmp.model.core.SensorConstants` of ``params``."""
    A, B, C = params.filter_state_space()
    n = A.shape[0]
    # The scaled companion form: only state 0 of each cell reaches the output.
    require(
        bool(np.all(C[1:] == 0.0)),
        "ForceSensorParams.filter_state_space C",
        "nonzero in its first entry only",
        C,
    )
    foot = params.foot
    return SensorConstants(
        n=n,
        a_super=tuple(float(A[k, k + 1]) for k in range(n - 1)) + (0.0,),
        a_last=tuple(float(v) for v in A[-1, :]),
        b_last=float(B[-1]),
        c0=float(C[0]),
        gain_rear=float(params.cell_gains[0]),
        gain_front=float(params.cell_gains[1]),
        offset_rear=float(params.cell_offsets_N[0]),
        offset_front=float(params.cell_offsets_N[1]),
        min_load=float(params.min_normal_load_N),
        s_rear=float(foot.rear_cell_position_m),
        s_front=float(foot.front_cell_position_m),
        centre=float(foot.centre_position_m),
        half=float(0.5 * foot.length_m),
        hold_tau=float(params.hold_time_constant_s),
    )


def _set_scalar(output, value):
    # A float goes straight in; other scalars through an array (their conversions).
    if type(value) is float:
        output.SetAtIndex(0, value)
    else:
        output.SetFromVector(np.array([value]))


@template_system("ForceSensorZmpEstimator_", __name__)
def ForceSensorZmpEstimator_(T):

    class Impl(LeafSystem_[T]):
        """Load-cell amplifier + hardware filter + real-time ZMP computation.

        .. pydrake_system::

            name: ForceSensorZmpEstimator
            input_ports:
            - load_cell_forces
            - force_noise
            output_ports:
            - zmp
            - total_normal_load
            - contact_valid
            - filtered_cell_forces

        * ``load_cell_forces`` (2): rear, front normal loads [N] (the plant's output).
        * ``force_noise`` (2): additive noise on each cell before the filter [N]; connect a
          seeded ``RandomSource`` through a ``Gain`` (``build`` helpers do), or zeros.
        * ``zmp`` (1): normalised ZMP, +-1 at the foot's front/rear edge, positive forward.
        * ``total_normal_load`` (1): filtered total normal load [N].
        * ``contact_valid`` (1): 1 when the total load is above ``min_normal_load_N``, else 0.
        * ``filtered_cell_forces`` (2): the filtered rear, front loads [N].
        """

        def _construct(
            self,
            params: ForceSensorParams | None = None,
            initial_cell_forces_N=(0.0, 0.0),
            converter=None,
        ):
            LeafSystem_[T].__init__(self, converter)
            params = ForceSensorParams() if params is None else params
            require(
                isinstance(params, ForceSensorParams),
                "ForceSensorZmpEstimator.params",
                "a ForceSensorParams",
                type(params).__name__,
            )
            self.params = params
            self.initial_cell_forces_N = tuple(float(v) for v in initial_cell_forces_N)
            A, B, C = params.filter_state_space()
            self._A, self._B, self._C = A, B, C
            self._n = n = A.shape[0]
            self._S = sensor_constants(params)
            foot = params.foot
            self._centre, self._half = foot.centre_position_m, 0.5 * foot.length_m
            # Start the filter at steady state on the given loads (no start-up transient).
            x0 = []
            steady = np.linalg.solve(A, -B)  # A x + B = 0 for a unit input
            for f in self.initial_cell_forces_N:
                x0.extend((steady * f).tolist())
            x0.append(self._zmp_from(self._apply_calibration(self.initial_cell_forces_N))[0])
            self.DeclareContinuousState(BasicVector_[T](x0), 0, 0, 2 * n + 1)
            self._forces_port = self.DeclareVectorInputPort("load_cell_forces", 2)
            self._noise_port = self.DeclareVectorInputPort("force_noise", 2)
            xc = {self.xc_ticket()}
            self.DeclareVectorOutputPort("zmp", 1, self._calc_zmp, prerequisites_of_calc=xc)
            self.DeclareVectorOutputPort(
                "total_normal_load", 1, self._calc_total, prerequisites_of_calc=xc
            )
            self.DeclareVectorOutputPort(
                "contact_valid", 1, self._calc_valid, prerequisites_of_calc=xc
            )
            self.DeclareVectorOutputPort(
                "filtered_cell_forces", 2, self._calc_filtered, prerequisites_of_calc=xc
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                params=other.params,
                initial_cell_forces_N=other.initial_cell_forces_N,
                converter=converter,
            )

        def get_load_cell_forces_input_port(self):
            return self._forces_port

        def get_force_noise_input_port(self):
            return self._noise_port

        def _apply_calibration(self, filtered):
            return core.sensor_calibrated(self._S, filtered[0], filtered[1])

        def _zmp_from(self, cells, fallback=0.0):
            """(zmp, valid): the live ZMP, or ``fallback`` when the load is too small."""
            fns = _BACKENDS[backend_name(cells[0] + cells[1])]
            return fns.sensor_zmp(self._S, cells[0], cells[1], fallback)

        def _filtered(self, x):
            return core.sensor_filtered(self._S, x)

        def zmp_and_validity(self, x):
            """``(zmp, valid)`` from a state vector ``x`` (2 n + 1 scalars, this system's
            continuous-state layout): the value of the ``zmp`` and ``contact_valid`` ports."""
            return self._zmp_from(self._filtered(x), fallback=x[2 * self._n])

        def state_derivatives(self, x, cell_inputs):
            """Time derivative of the state ``x`` (2 n + 1 scalars: rear filter, front filter,
            held ZMP) for the filter inputs ``cell_inputs`` (rear, front [N]: load cells plus
            noise).  The whole continuous dynamics of this system
            (:func:`biped_zmp.model.core.sensor_rates`), on any scalar type or on float arrays
            with one entry per copy (:mod:`biped_zmp.simulation.batch`)."""
            out = [None] * (2 * self._n + 1)
            fns = _BACKENDS[backend_name(x[0])]
            fns.sensor_rates(self._S, x, cell_inputs[0], cell_inputs[1], out)
            return out

        def _state(self, context):
            x = context.get_continuous_state_vector().CopyToVector()
            return x.tolist() if T is float else x

        def _live(self, context):
            x = self._state(context)
            if T is float:
                # Python floats straight into the float core (no backend lookup per call).
                cells = core.sensor_filtered(self._S, x)
                zmp, valid = core.sensor_zmp(self._S, cells[0], cells[1], x[2 * self._n])
                return x, cells, zmp, valid
            cells = self._filtered(x)
            held = x[2 * self._n]
            zmp, valid = self._zmp_from(cells, fallback=held)
            return x, cells, zmp, valid

        def DoCalcTimeDerivatives(self, context, derivatives):
            """The filters' and the held ZMP's time derivatives."""
            if T is float:
                # Python floats end to end: the cell plus its noise is the same IEEE sum
                # numpy's would be, and Drake takes the list as it is (no numpy temporaries:
                # about 8 us of a 30 us evaluation, docs/speed.md "Eighth round").
                rear, front = self._forces_port.Eval(context).tolist()
                noise_rear, noise_front = self._noise_port.Eval(context).tolist()
                xdot = [0.0] * (2 * self._n + 1)
                core.sensor_rates(
                    self._S, self._state(context), rear + noise_rear, front + noise_front, xdot
                )
                derivatives.SetFromVector(xdot)
                return
            f = self._forces_port.Eval(context) + self._noise_port.Eval(context)
            xdot = self.state_derivatives(self._state(context), f)
            derivatives.SetFromVector(np.array(xdot))

        def _calc_zmp(self, context, output):
            """zmp: the live normalised ZMP, or the held one without contact."""
            _, _, zmp, _ = self._live(context)
            _set_scalar(output, zmp)

        def _calc_total(self, context, output):
            """total_normal_load: rear + front filtered loads [N]."""
            _, cells, _, _ = self._live(context)
            _set_scalar(output, cells[0] + cells[1])

        def _calc_valid(self, context, output):
            """contact_valid: 1 above min_normal_load_N, else 0."""
            _, _, _, valid = self._live(context)
            _set_scalar(output, valid)

        def _calc_filtered(self, context, output):
            """filtered_cell_forces: the calibrated filtered loads [N]."""
            _, cells, _, _ = self._live(context)
            output.SetFromVector(np.array(cells))

    return Impl


ForceSensorZmpEstimator = ForceSensorZmpEstimator_[None]
