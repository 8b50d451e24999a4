"""Tests of the SMART crank-rocker kinematics, eq. 1 fit and Drake system."""

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, InitializeAutoDiff
from pydrake.symbolic import Expression, Variable
from pydrake.systems.primitives import FirstOrderTaylorApproximation

from biped_zmp.model import core
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.plant import PrototypeScalars
from biped_zmp.model.single_support import SingleSupportModel
from biped_zmp.model.smart import (
    PAPER_GEAR_RATIO,
    SmartLinkage,
    SmartLinkageParams,
    SmartLinkageSystem,
    ankle_smart_params,
    design_time_ratio_one_params,
    end_stop_motor_angles,
    eq1_transmission_ratio,
    trunk_smart_params,
)
from biped_zmp.paper.equations import JOINT_AMPLITUDE_RAD, MOTOR_CENTRE_RAD

# The estimated model's reading (Caballero et al. 2004, sec. 8):
# q_i ~ a_i sin((gamma_i - gamma_ci)/236), a = 1/6, 1/2; gamma_c = 50, 270.
JOINTS = {
    "ankle": (ankle_smart_params, JOINT_AMPLITUDE_RAD[0], MOTOR_CENTRE_RAD[0]),
    "trunk": (trunk_smart_params, JOINT_AMPLITUDE_RAD[1], MOTOR_CENTRE_RAD[1]),
}


def _linkages():
    out = []
    for name, (factory, a_i, gc) in JOINTS.items():
        out.append(pytest.param(SmartLinkage(factory()), a_i, gc, id=name))
    return out


def _variants():
    """Both design joints with all four branch / crank-half combinations."""
    out = []
    for name, (factory, _, _) in JOINTS.items():
        p = factory()
        for br in (1, -1):
            for half in (1, -1):
                pp = SmartLinkageParams(
                    *p.lengths,
                    gear_ratio=p.gear_ratio,
                    motor_angle_centre_rad=p.motor_angle_centre_rad,
                    assembly_branch=br,
                    crank_half=half,
                )
                out.append(pytest.param(SmartLinkage(pp), id=f"{name}-br{br:+d}-half{half:+d}"))
    return out


def _interior(lk, n=41, margin=0.01):
    g0, g1 = lk.toggle_motor_angles
    w = g1 - g0
    return np.linspace(g0 + margin * w, g1 - margin * w, n)


# ---------------------------------------------------------------- kinematics
@pytest.mark.parametrize("lk", _variants())
def test_derivatives_match_central_differences(lk):
    q0, N = lk.half_travel, lk.params.gear_ratio
    h = 1e-2  # motor rad (4e-5 rad of crank)
    for g in _interior(lk):
        q, dq, d2q = lk.joint_angle_derivatives(g)
        assert q == pytest.approx(lk.joint_angle(g), abs=1e-15)
        dq_num = (lk.joint_angle(g + h) - lk.joint_angle(g - h)) / (2 * h)
        d2q_num = (lk.velocity_ratio(g + h) - lk.velocity_ratio(g - h)) / (2 * h)
        assert_allclose(dq, dq_num, rtol=1e-6, atol=1e-8 * q0 / N)
        assert_allclose(d2q, d2q_num, rtol=1e-6, atol=1e-8 * q0 / N**2)
        # tr from the exact kinematics = 1 / numeric derivative
        assert_allclose(lk.transmission_ratio(g), 1.0 / dq_num, rtol=1e-6)
        assert_allclose(lk.joint_rate(g, 2.5), 2.5 * dq, rtol=1e-14)


@pytest.mark.parametrize("lk", _variants())
def test_velocity_ratio_positive_inside_travel(lk):
    g = _interior(lk, n=201, margin=1e-4)
    assert all(lk.velocity_ratio(x) > 0 for x in g)
    q = [lk.joint_angle(x) for x in g]
    assert np.all(np.diff(q) > 0)


@pytest.mark.parametrize("lk,a_i,gc", _linkages())
def test_autodiff_and_symbolic_derivatives(lk, a_i, gc):
    for g in _interior(lk, n=7):
        q, dq, d2q = lk.joint_angle_derivatives(g)
        ad = lk.joint_angle(AutoDiffXd(g, [1.0]))
        assert isinstance(ad, AutoDiffXd)
        assert ad.value() == pytest.approx(q, abs=1e-15)
        assert_allclose(ad.derivatives()[0], dq, rtol=1e-12)
        ad_dq = lk.velocity_ratio(AutoDiffXd(g, [1.0]))
        assert_allclose(ad_dq.derivatives()[0], d2q, rtol=1e-9)
    x = Variable("gamma")
    e = lk.joint_angle(Expression(x))
    assert isinstance(e, Expression)
    g = gc + 30.0
    assert_allclose(e.Evaluate({x: g}), lk.joint_angle(g), rtol=1e-13)
    assert_allclose(e.Differentiate(x).Evaluate({x: g}), lk.velocity_ratio(g), rtol=1e-11)


@pytest.mark.parametrize("lk,a_i,gc", _linkages())
def test_float_in_float_out(lk, a_i, gc):
    out = lk.joint_angle_derivatives(gc + 1.0)
    assert all(type(v) is float for v in out)
    assert type(lk.joint_angle(np.float64(gc))) is float


@pytest.mark.parametrize("lk,a_i,gc", _linkages())
def test_transmission_ratio_unbounded_at_toggles(lk, a_i, gc):
    N = lk.params.gear_ratio
    q0 = lk.half_travel
    g0, g1 = lk.toggle_motor_angles
    for toggle, side in ((g0, +1.0), (g1, -1.0)):
        trs, ks = [], []
        for delta in (1e-3, 1e-5):  # rad of crank from the toggle
            g = toggle + side * N * delta
            tr = lk.transmission_ratio(g)
            trs.append(tr)
            # tr ~ 1/sqrt(joint distance from the end of travel)
            ks.append(tr * math.sqrt(q0 - abs(lk.joint_angle(g))))
        assert trs[1] > trs[0] > 0
        assert trs[1] / trs[0] == pytest.approx(100.0, rel=0.02)  # ~ 1/delta
        assert ks[1] == pytest.approx(ks[0], rel=0.01)
        # At the toggle itself dq/dgamma is zero in exact arithmetic: its computed value is
        # roundoff of either sign, so the claim is on the magnitude.
        assert abs(lk.transmission_ratio(toggle)) > 1e9 * lk.transmission_ratio(gc)
    # finite in mid travel: tr(gamma_c) = N / a_i by design (1416, 472)
    assert_allclose(lk.transmission_ratio(gc), N / a_i, rtol=1e-9)
    tr_mid = [lk.transmission_ratio(g) for g in _interior(lk, margin=0.2)]
    print(
        f"tr(gamma_c) = {lk.transmission_ratio(gc):.2f} motor rad/rad; "
        f"range over the middle 60 % of gamma: "
        f"[{min(tr_mid):.1f}, {max(tr_mid):.1f}]"
    )
    # values obtained: ankle [1415, 2628], trunk [472, 1049] (sin law: x1.7)
    assert max(tr_mid) < 2.5 * N / a_i and min(tr_mid) > 0.9 * N / a_i


@pytest.mark.parametrize("lk,a_i,gc", _linkages())
def test_design_half_swing_crank_travel_and_centre(lk, a_i, gc):
    p = lk.params
    a, b, c, d = p.lengths
    # q0 = a_i (the estimated model's reading: the half swing is the sine's amplitude)
    assert_allclose(lk.half_travel, a_i, atol=1e-9)
    assert lk.joint_travel == (-lk.half_travel, lk.half_travel)
    # crank travel between toggles = pi (time ratio 1: a^2 + d^2 = b^2 + c^2)
    assert_allclose(lk.crank_travel, math.pi, atol=1e-9)
    assert_allclose(a * a + d * d, b * b + c * c, rtol=1e-12)
    g0, g1 = lk.toggle_motor_angles
    assert_allclose(g1 - g0, PAPER_GEAR_RATIO * math.pi, rtol=1e-9)
    # Du = 740 motor units spans the travel (paper sec. 7.2.1): 236 pi = 741.4
    assert abs(g1 - g0 - 740.0) / 740.0 < 0.002
    assert g0 < gc < g1
    assert p.motor_angle_centre_rad == gc
    # q(gamma_c) = 0 and dq/dphi = a_i at joint mid travel
    assert abs(lk.joint_angle(gc)) < 1e-12
    assert_allclose(lk.velocity_ratio(gc) * PAPER_GEAR_RATIO, a_i, rtol=1e-9)
    # extreme joint angles at the toggles
    assert_allclose(lk.joint_angle(g0), -a_i, atol=1e-9)
    assert_allclose(lk.joint_angle(g1), a_i, atol=1e-9)
    # a real-looking device: all four lengths differ, ground 5-15 cm
    assert len({round(x, 6) for x in p.lengths}) == 4
    assert 0.05 <= d <= 0.15


def test_design_function_rejects_unreachable_ratio():
    with pytest.raises(ValueError, match="centre_crank_velocity_ratio"):
        design_time_ratio_one_params(0.5, 0.9, 0.1)


# ----------------------------------------------------------- approximations
# Tolerances from the values obtained (printed below): ankle max rel. error
# 7e-5, |xi| 0.003, |zeta| 0.05; trunk 7e-4, |xi| 0.06, |zeta| 0.20.
EQ1_TOL = {"ankle": (1e-3, 0.01, 0.07), "trunk": (2e-3, 0.1, 0.25)}


@pytest.mark.parametrize("name", list(JOINTS))
def test_eq1_fit(name):
    factory, a_i, gc = JOINTS[name]
    lk = SmartLinkage(factory())
    fit = lk.fit_eq1()
    print(
        f"{name}: eq.1 fit over 95 % of travel: max rel err "
        f"{fit.max_relative_error:.2e}, rms {fit.rms_relative_error:.2e}, "
        f"q0 = {fit.q0_rad:.6f}, k = {fit.k:.3f}, max|xi| = "
        f"{fit.max_abs_xi:.4f}, max|zeta| = {fit.max_abs_zeta:.4f}"
    )
    rel_tol, xi_tol, zeta_tol = EQ1_TOL[name]
    assert fit.max_relative_error < rel_tol
    assert fit.max_abs_xi < xi_tol
    assert fit.max_abs_zeta < zeta_tol
    assert fit.q0_rad == lk.half_travel
    assert_allclose(fit.k, PAPER_GEAR_RATIO, rtol=1e-3)
    # the function reproduces the exact tr at points inside the fitted range
    for g in _interior(lk, n=9, margin=0.15):
        q = lk.joint_angle(g)
        assert abs(q) < 0.95 * lk.half_travel
        assert_allclose(eq1_transmission_ratio(q, fit), lk.transmission_ratio(g), rtol=rel_tol)
        assert lk.eq1_transmission_ratio(q) == eq1_transmission_ratio(q, fit)
    qs = np.linspace(-0.9, 0.9, 5) * fit.q0_rad
    assert eq1_transmission_ratio(qs, fit).shape == (5,)
    assert lk.fit_eq1() is fit  # cached
    # f = 1, g = k reduces eq. 1 to the sin law's k / (q0 cos(phi))
    plain = dataclasses.replace(fit, xi_coefficients=(), zeta_coefficients=())
    phi = 0.7
    assert_allclose(
        eq1_transmission_ratio(fit.q0_rad * math.sin(phi), plain),
        fit.k / (fit.q0_rad * math.cos(phi)),
        rtol=1e-12,
    )


@pytest.mark.parametrize("lk,a_i,gc", _linkages())
def test_sin_approximation_error(lk, a_i, gc):
    err = lk.sin_approximation_error(a_i)
    print(
        f"a = {a_i:.4f}: max |q - a sin((gamma-gamma_c)/236)| = "
        f"{err.max_abs_error_rad:.5f} rad ({100 * err.max_relative_error:.2f} "
        f"% of q0) at gamma = {err.gamma_at_max_rad:.1f}; max dq/dgamma "
        f"error {100 * err.max_relative_velocity_ratio_error:.1f} % of a/236"
    )
    # ankle 1.2 %, trunk 2.7 % of q0 (values obtained)
    assert err.max_relative_error < (0.015 if a_i < 0.2 else 0.03)
    assert err.amplitude_rad == a_i


# ------------------------------------------------------------------ inverse
@pytest.mark.parametrize("lk", _variants())
def test_motor_angle_round_trip(lk):
    for g in _interior(lk, n=31, margin=1e-3):
        assert_allclose(lk.motor_angle(lk.joint_angle(g)), g, atol=1e-7)
    g0, g1 = lk.toggle_motor_angles
    q_min, q_max = lk.joint_travel
    assert lk.motor_angle(q_max) == g1
    assert lk.motor_angle(q_min) == g0


# --------------------------------------------------------------- bad input
GOOD = dict(crank_length_m=0.03, coupler_length_m=0.07, rocker_length_m=0.08, ground_length_m=0.1)


@pytest.mark.parametrize("field", list(GOOD) + ["gear_ratio"])
@pytest.mark.parametrize("value", [0.0, -0.01, float("nan"), float("inf")])
def test_non_positive_or_non_finite_values_rejected(field, value):
    kw = dict(GOOD)
    kw[field] = value
    with pytest.raises(ValueError, match=rf"{field}.*\(0, inf\)"):
        SmartLinkageParams(**kw)


def test_good_params_accepted():
    SmartLinkage(SmartLinkageParams(**GOOD))


def test_cannot_assemble_rejected():
    with pytest.raises(ValueError, match=r"cannot be assembled.*ground_length_m.*allowed range"):
        SmartLinkageParams(0.01, 0.02, 0.03, 0.2)


def test_crank_not_shortest_rejected():
    with pytest.raises(ValueError, match=r"crank_length_m.*shortest.*allowed range is \(0, 0\.03"):
        SmartLinkageParams(0.05, 0.03, 0.08, 0.1)


def test_non_grashof_rejected():
    # s + l = 0.03 + 0.08 > p + q = 0.05 + 0.04
    with pytest.raises(
        ValueError,
        match=r"Grashof.*crank_length_m \+ ground_length_m.*"
        r"allowed range for crank_length_m",
    ):
        SmartLinkageParams(0.03, 0.05, 0.04, 0.08)


@pytest.mark.parametrize("field", ["assembly_branch", "crank_half"])
def test_bad_branch_rejected(field):
    with pytest.raises(ValueError, match=rf"{field}.*\+1 and -1"):
        SmartLinkageParams(**GOOD, **{field: 0})


def test_non_finite_centre_rejected():
    with pytest.raises(ValueError, match="motor_angle_centre_rad"):
        SmartLinkageParams(**GOOD, motor_angle_centre_rad=float("nan"))


@pytest.mark.parametrize("lk,a_i,gc", _linkages())
def test_gamma_and_q_outside_travel_rejected(lk, a_i, gc):
    g0, g1 = lk.toggle_motor_angles
    lk.check_motor_angle(gc)
    lk.check_motor_angle(AutoDiffXd(gc, [1.0]))
    for bad in (g0, g1, g0 - 1.0, g1 + 1.0):
        with pytest.raises(
            ValueError,
            match=rf"gamma = .*allowed range.*"
            rf"\({g0:.6f}, {g1:.6f}\)",
        ):
            lk.check_motor_angle(bad)
    for bad in (1.001 * a_i, -1.001 * a_i):
        with pytest.raises(ValueError, match=r"q = .*allowed range"):
            lk.motor_angle(bad)


# ------------------------------------------------------------------ system
@pytest.mark.parametrize("name", list(JOINTS))
def test_system_ports_and_values(name):
    factory, a_i, gc = JOINTS[name]
    system = SmartLinkageSystem(factory())
    lk = SmartLinkage(factory())
    assert system.num_input_ports() == 1 and system.num_output_ports() == 1
    u = system.get_motor_state_input_port()
    y = system.get_joint_state_output_port()
    assert u.get_name() == "motor_state" and u.size() == 2
    assert y.get_name() == "joint_state" and y.size() == 2
    assert system.GetInputPort("motor_state").get_index() == u.get_index()
    assert system.HasDirectFeedthrough(u.get_index(), y.get_index())
    assert system.num_continuous_states() == 0
    assert system.num_discrete_state_groups() == 0

    gamma, gamma_dot = gc + 40.0, -12.0
    ctx = system.CreateDefaultContext()
    u.FixValue(ctx, [gamma, gamma_dot])
    q, dq, d2q = lk.joint_angle_derivatives(gamma)
    assert_allclose(y.Eval(ctx), [q, dq * gamma_dot], rtol=1e-14)

    # AutoDiffXd: values equal, Jacobian = [[dq, 0], [d2q gamma_dot, dq]]
    ad = system.ToAutoDiffXd()
    assert ad.params == system.params
    ctx_ad = ad.CreateDefaultContext()
    ad.get_motor_state_input_port().FixValue(
        ctx_ad, InitializeAutoDiff(np.array([gamma, gamma_dot])).flatten()
    )
    y_ad = ad.get_joint_state_output_port().Eval(ctx_ad)
    assert_allclose([v.value() for v in y_ad], [q, dq * gamma_dot], rtol=1e-14)
    jac = np.array([[dq, 0.0], [d2q * gamma_dot, dq]])
    assert_allclose(ExtractGradient(y_ad), jac, rtol=1e-9)
    lin = FirstOrderTaylorApproximation(
        system, ctx, input_port_index=u.get_index(), output_port_index=y.get_index()
    )
    assert_allclose(lin.D(), jac, rtol=1e-9)

    # Symbolic
    sy = system.ToSymbolic()
    ctx_sy = sy.CreateDefaultContext()
    vg, vgd = Variable("gamma"), Variable("gamma_dot")
    sy.get_motor_state_input_port().FixValue(ctx_sy, np.array([Expression(vg), Expression(vgd)]))
    y_sy = sy.get_joint_state_output_port().Eval(ctx_sy)
    env = {vg: gamma, vgd: gamma_dot}
    assert_allclose([e.Evaluate(env) for e in y_sy], [q, dq * gamma_dot], rtol=1e-12)


def test_system_default_params_and_docstring():
    system = SmartLinkageSystem()
    assert system.params == trunk_smart_params()
    doc = SmartLinkageSystem.__doc__
    assert ".. pydrake_system::" in doc
    assert "motor_state" in doc and "joint_state" in doc


@pytest.mark.parametrize("make", [ankle_smart_params, trunk_smart_params])
def test_end_stops_sit_at_the_stated_fraction_of_the_crank_travel(make):
    """Time-ratio-one designs (a^2 + d^2 = b^2 + c^2) turn the crank by exactly pi between the
    toggles, so the stops at fraction f span f * N * pi motor rad about the travel's middle;
    both the double- and the single-support plant use these stops."""
    link = SmartLinkage(make())
    lo, hi = end_stop_motor_angles(link, 0.92)
    g_min, g_max = link.toggle_motor_angles
    assert hi - lo == pytest.approx(0.92 * link.params.gear_ratio * math.pi, rel=1e-12)
    assert 0.5 * (lo + hi) == pytest.approx(0.5 * (g_min + g_max), rel=1e-15)
    assert g_min < lo < hi < g_max
    with pytest.raises(ValueError, match="crank_limit_fraction"):
        end_stop_motor_angles(link, 1.0)
    ss = SingleSupportModel()
    assert (ss.stop_lo[0], ss.stop_hi[0]) == end_stop_motor_angles(
        ss.linkages[0], ss.params.end_stops.crank_limit_fraction
    )
    ds = PrototypeScalars(PrototypeParams())
    assert (ds.stop_lo[1], ds.stop_hi[1]) == end_stop_motor_angles(
        ds.linkages[1], PrototypeParams().end_stops.crank_limit_fraction
    )


def test_rocker_half_swing_above_the_arcsine_limit_rejected():
    # 81 deg each way: the core's arcsine of the rocker's swing would not be the angle near 90.
    with pytest.raises(ValueError, match=r"rocker half swing.*at most 80 deg"):
        SmartLinkage(SmartLinkageParams(0.03, 0.035, 0.0305, 0.035))


@pytest.mark.parametrize(
    "lengths",
    [tuple(GOOD.values()), (0.03, 0.04, 0.031, 0.04)],  # 76.7 deg each way
)
def test_rocker_swing_by_arcsine_is_the_atan2_angle_for_every_crank_angle(lengths):
    """The rocker of a crank-rocker stays between its toggles for every crank angle (beyond
    the motor travel too), so the core's arcsine equals the quadrant-aware angle."""
    lk = SmartLinkage(SmartLinkageParams(*lengths))
    L = lk.core
    for phi in np.linspace(0.0, 2.0 * math.pi, 721):
        ux, uy = core.smart_rocker_direction(L, float(phi))
        cross, dot = L.umid_x * uy - L.umid_y * ux, L.umid_x * ux + L.umid_y * uy
        assert dot > 0.0
        q = core.smart_joint_angle(L, L.gc + L.N * (float(phi) - L.phi_c))
        assert abs(q - L.s * math.atan2(cross, dot)) <= 1e-13
        assert abs(q) <= lk.half_travel + 1e-12
