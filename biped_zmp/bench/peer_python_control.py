"""The E1 closed loop as a python-control user would write it: the benchmarks' peer.

Three discrete-time ``ct.nlsys`` blocks with ``dt = 0.9e-3`` s, connected by signal name with
``ct.interconnect`` and simulated with ``ct.input_output_response``:

* ``prototype``: the plant and the force-sensor chain.  Its update takes one third-order
  Runge-Kutta step (Drake's ``RungeKutta3Integrator`` tableau) of the plant
  (:func:`biped_zmp.model.plant.evaluate_prototype` on floats) together with the load-cell
  filter ``z' = A z + B f`` of each cell and the held-ZMP state, the voltage held over the
  step; the disturbance (the foot load) is evaluated at the stage times.  Outputs: motor state
  and measured ZMP (functions of the state: no feedthrough).
* ``inner_loop``: the sliding-mode law, ``SlidingModeController().control`` (static: its
  output is the command the zero-order hold applies over the coming step).
* ``outer_loop``: the eq. 16 regulator in the discretised form the Drake controller uses
  (``ZmpHinfController.regulator_centre``: A, B, C, D and the conditioning gain), the trunk
  set point integrated from the speed, with the travel and speed limits and back-calculation
  anti-windup.  The set point is its state, so the inner loop reads the value computed one
  sample earlier, as in the Drake diagram.

:func:`run_peer` returns the time grid and the measured ZMP and plant state on it.
"""

from __future__ import annotations

import math

import control as ct
import numpy as np

from biped_zmp.controllers.inner_loop import SlidingModeController
from biped_zmp.model.disturbances import FootLoad
from biped_zmp.model.plant import PrototypeScalars, evaluate_prototype
from biped_zmp.simulation.cascade import CascadeConfig, build_cascade_diagram

__all__ = ["e1_config", "build_peer", "run_peer"]


def e1_config(**changes) -> CascadeConfig:
    """Experiment E1, closed loop: 1 kg placed at the foot front (0.09 m forward of the
    ankle) at t = 1 s; ``changes`` are other :class:`CascadeConfig` fields."""
    return CascadeConfig(foot_loads=[FootLoad(1.0, 0.09, 1.0)], **changes)


def build_peer(config: CascadeConfig | None = None):
    """The interconnected ``ct.nlsys`` closed loop and its initial state.

    The numbers (prototype, sensor filter, regulator, limits, initial state) are read from
    the reference Drake diagram's systems, so that both simulate the same loop.
    """
    config = e1_config() if config is None else config
    cd = build_cascade_diagram(config)
    p = config.prototype
    K = PrototypeScalars(p)
    T = config.inner_loop.sample_period_s
    est = cd.estimator
    A, B = est._A, est._B
    nf = A.shape[0]
    sp = est.params
    foot = sp.foot
    s_rear, s_front = foot.rear_cell_position_m, foot.front_cell_position_m
    centre, half = foot.centre_position_m, 0.5 * foot.length_m
    x_est0 = est.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
    loads_spec = list(config.foot_loads)

    def foot_loads(t):
        value, slot = [0.0] * 4, 0
        for ld in loads_spec:
            if ld.place_time_s <= t < ld.remove_time_s:
                value[2 * slot], value[2 * slot + 1] = ld.mass_kg, ld.position_m
                slot += 1
        return value

    def zmp_of(z):
        rear = sp.cell_gains[0] * z[0] + sp.cell_offsets_N[0]
        front = sp.cell_gains[1] * z[nf] + sp.cell_offsets_N[1]
        total = rear + front
        held = z[2 * nf]
        if total > sp.min_normal_load_N:
            return ((rear * s_rear + front * s_front) / total - centre) / half
        return held

    def f(t, x, u):
        """Derivative of (plant 8, filter 2 nf, held ZMP) with voltages u."""
        out = evaluate_prototype(K, x[:8], u, (0.0, 0.0, 0.0), foot_loads(t))
        z = x[8:]
        cells = np.asarray(out["cells"])
        filt = z[: 2 * nf].reshape(2, nf)
        dfilt = filt @ A.T
        dfilt[:, -1] += B[-1] * cells
        dheld = (zmp_of(z) - z[2 * nf]) / sp.hold_time_constant_s
        return np.concatenate([out["xdot"], dfilt.ravel(), [dheld]])

    def prototype_update(t, x, u, params):
        # One RK3 step with the input held (Drake's RungeKutta3Integrator).
        k1 = f(t, x, u)
        k2 = f(t + 0.5 * T, x + 0.5 * T * k1, u)
        k3 = f(t + T, x + T * (2 * k2 - k1), u)
        return x + T / 6 * (k1 + 4 * k2 + k3)

    def prototype_output(t, x, u, params):
        return np.array([x[0], x[1], x[4], x[5], zmp_of(x[8:])])

    prototype = ct.nlsys(
        prototype_update,
        prototype_output,
        dt=T,
        name="prototype",
        inputs=["u1", "u2"],
        outputs=["gamma1", "gamma2", "gamma1_dot", "gamma2_dot", "zmp"],
        states=[f"x{i}" for i in range(8)] + [f"z{i}" for i in range(2 * nf + 1)],
    )

    smc = SlidingModeController(config.inner_loop)
    gamma_ankle = cd.initial_state[0]

    def inner_output(t, x, u, params):
        trunk_g, trunk_s, trunk_a = u[4], u[5], u[6]
        reference = (gamma_ankle, trunk_g, 0.0, trunk_s, 0.0, trunk_a)
        u1, u2, _, _ = smc.control(reference, (u[0], u[1], u[2], u[3]))
        return np.array([u1, u2])

    inner = ct.nlsys(
        None,
        inner_output,
        dt=T,
        name="inner_loop",
        inputs=["gamma1", "gamma2", "gamma1_dot", "gamma2_dot", "gt", "gt_dot", "gt_ddot"],
        outputs=["u1", "u2"],
    )

    outer_sys = cd.outer_loop
    reg = outer_sys.regulator_centre
    op = outer_sys.params
    Ar, Br, Cr, Dr, Kr = reg.A, reg.B, reg.C, reg.D, reg.K
    nr = Ar.shape[0]
    lo, hi, vlim = op.trunk_min_motor_rad, op.trunk_max_motor_rad, op.speed_limit_motor_rad_per_s
    sign, zmp_ref = float(op.error_sign), config.zmp_reference

    def outer_update(t, x, u, params):
        g_prev, s_prev, xr = x[0], x[1], x[3:]
        e = sign * (zmp_ref - u[0])
        g = min(max(g_prev + T * s_prev, lo), hi)
        v = Cr @ xr + Dr * e
        s = min(max(v, max((lo - g) / T, -vlim)), min((hi - g) / T, vlim))
        if s != v:  # anti-windup: condition the regulator onto the applied speed
            xr = xr + Kr * (s - v)
        return np.concatenate([[g, s, 0.0], Ar @ xr + Br * e])

    outer = ct.nlsys(
        outer_update,
        lambda t, x, u, params: x[:3],
        dt=T,
        name="outer_loop",
        inputs=["zmp"],
        outputs=["gt", "gt_dot", "gt_ddot"],
        states=["gt", "gt_dot", "gt_ddot"] + [f"r{i}" for i in range(nr)],
    )

    loop = ct.interconnect(
        [prototype, inner, outer],
        inplist=[],
        outlist=["prototype.zmp", "prototype.gamma2"],
        name="e1_closed_loop",
        dt=T,
    )
    x0 = np.concatenate([cd.initial_state, x_est0, [cd.initial_state[1], 0.0, 0.0], np.zeros(nr)])
    return loop, x0, T


def run_peer(duration_s: float, config: CascadeConfig | None = None):
    """Simulate the peer; returns ``(t, zmp, plant_state)`` at every sample."""
    loop, x0, T = build_peer(config)
    steps = int(math.floor(duration_s / T + 1e-9))
    t = np.arange(steps + 1) * T
    resp = ct.input_output_response(loop, T=t, U=np.zeros((0, t.size)), X0=x0)
    return resp.time, resp.outputs[0], resp.states[:8]
