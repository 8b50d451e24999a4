"""The single-support cascade and the trunk-impulse study (Caballero et al. 2004, sec. 4):
the design plant against the full linearisation, the designed regulator, the inner loop's
gain criterion on the sampled loop, rest, and the push thresholds with and without the ZMP
loop against the trunk's static authority."""

import math
import warnings

import control as ct
import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Linearize
from scipy.integrate import quad

from biped_zmp.controllers.inner_loop import SlidingModeGains
from biped_zmp.design.single_support import (
    deadbeat_inner_loop_gain_scale,
    design_plant,
    design_single_support_regulator,
    inner_loop_spectral_radius,
    sampled_inner_loop_eigenvalues,
    single_support_inner_loop_gains,
    trunk_acceleration_limit,
)
from biped_zmp.experiments.impulse_study import (
    heel_reach,
    impulse_example_logs,
    impulse_study,
    push_duration_table,
    run_impulse,
)
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator
from biped_zmp.model.single_support import FLAT, SingleSupportModel, SingleSupportPlant
from biped_zmp.model.single_support_params import SingleSupportParams
from biped_zmp.model.single_support_reduced import trunk_eq2
from biped_zmp.report.single_support_report import impulse_study_figure, single_support_table
from biped_zmp.simulation.single_support import (
    SingleSupportConfig,
    TrunkPush,
    build_single_support_diagram,
)

PARAMS = SingleSupportParams()


@pytest.fixture(scope="module")
def design():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a grid/system_norm discrepancy note
        return design_single_support_regulator(PARAMS)


def test_design_plant_is_the_linearised_plant_and_estimator_with_ideal_servos():
    """Drake's linearisation of the flat-foot plant + force-sensor estimator, driven so that
    the trunk motor follows a sinusoid and the others stay put, gives the design plant."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(SingleSupportPlant(PARAMS, mode=FLAT))
    x = plant.model.rest_state()
    cells = plant.model.evaluate(FLAT, x, (0, 0, 0), (0, 0))["cells"]
    estimator = builder.AddSystem(
        ForceSensorZmpEstimator(
            ForceSensorParams(foot=PARAMS.foot), initial_cell_forces_N=tuple(cells)
        )
    )
    builder.Connect(
        plant.GetOutputPort("load_cell_forces"), estimator.get_load_cell_forces_input_port()
    )
    for port in (
        plant.get_trunk_external_force_input_port(),
        estimator.get_force_noise_input_port(),
    ):
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(port.size())))
        builder.Connect(zero.get_output_port(), port)
    builder.ExportInput(plant.get_motor_voltage_input_port(), "u")
    builder.ExportOutput(estimator.GetOutputPort("zmp"), "zmp")
    builder.ExportOutput(plant.GetOutputPort("state"), "state")
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    plant.GetMyMutableContextFromRoot(context).SetContinuousState(x)
    diagram.GetInputPort("u").FixValue(context, np.zeros(3))
    lin = [
        Linearize(
            diagram,
            context,
            input_port_index=diagram.get_input_port(0).get_index(),
            output_port_index=diagram.get_output_port(i).get_index(),
        )
        for i in range(2)
    ]
    A, B = lin[0].A(), lin[0].B()
    C_zmp, C_state = lin[0].C(), lin[1].C()
    # Where the plant's motor angles and rates sit in the diagram state.
    motor = [int(np.argmax(np.abs(C_state[row]))) for row in (1, 2, 3, 5, 6, 7)]
    rest = [i for i in range(A.shape[0]) if i not in motor]
    g = design_plant(PARAMS)
    for w in (0.1, 1.0, 5.0, 30.0):
        s = 1j * w
        xm = np.zeros(6, complex)
        xm[1], xm[4] = 1.0, s  # trunk motor angle 1, its rate s; the others held
        # (s I - A) x = B u with the motor part prescribed: solve for the rest and u.
        M = s * np.eye(A.shape[0]) - A
        lhs = np.hstack([M[:, rest], -B])
        rhs = -M[:, motor] @ xm
        sol = np.linalg.lstsq(lhs, rhs, rcond=None)[0]
        full = np.zeros(A.shape[0], complex)
        full[motor] = xm
        full[rest] = sol[: len(rest)]
        response = complex((C_zmp @ full)[0])
        assert response == pytest.approx(complex(g(s)), rel=1e-6)


def test_the_designed_regulator_is_sixth_order_and_stabilises_the_design_plant(design):
    assert design.reduction.order == 6 and design.full.order == 9
    assert design.cost.stable and math.isfinite(design.gamma)
    loop = ct.feedback(design_plant(PARAMS) * (-ct.ss(design.reduced_unscaled)), 1)
    assert np.all(np.real(loop.poles()) < 0)


def test_the_printed_inner_loop_gains_are_unstable_on_the_rigid_robot():
    assert inner_loop_spectral_radius(PARAMS, SlidingModeGains()) > 2.0
    assert inner_loop_spectral_radius(PARAMS) < 1.0


def test_the_inner_loop_gain_is_the_deadbeat_root_of_the_sampled_loop():
    """At the chosen E_RK scale the fastest eigenvalue of the sampled loop is zero; a little
    below it every eigenvalue has a positive real part, a little above one is negative (a
    mode alternating in sign every sample)."""
    scale = deadbeat_inner_loop_gain_scale(PARAMS)
    assert 0.05 < scale < 0.3
    at = sampled_inner_loop_eigenvalues(PARAMS, single_support_inner_loop_gains(PARAMS, scale))
    assert np.min(np.abs(at)) < 1e-6
    below = sampled_inner_loop_eigenvalues(
        PARAMS, single_support_inner_loop_gains(PARAMS, 0.9 * scale)
    )
    above = sampled_inner_loop_eigenvalues(
        PARAMS, single_support_inner_loop_gains(PARAMS, 1.1 * scale)
    )
    assert np.min(below.real) > 0.0 > np.min(above.real)
    # The default config runs these gains.
    assert SingleSupportConfig(params=PARAMS).inner_loop.e_rk[0] == pytest.approx(0.22 * scale)


def test_the_acceleration_limit_spends_the_stated_zmp_budget():
    limit = trunk_acceleration_limit(PARAMS, 0.1)
    assert limit * abs(trunk_eq2(PARAMS).alpha_3) == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(ValueError, match="zmp_budget"):
        trunk_acceleration_limit(PARAMS, 0.0)


def test_heel_reach_is_the_plant_at_rest_with_the_trunk_leaned_back():
    """The static reach from eq. 2 equals the full plant's true ZMP at rest (Newton-Euler)."""
    model = SingleSupportModel(PARAMS)
    c = PARAMS.motor_centres_rad
    gamma = (c[0], float(model.stop_hi[1]) - 10.0, c[2])
    x = model.rest_state(gamma)
    zmp = model.zmp(model.evaluate(FLAT, x, model.holding_voltage(x), (0.0, 0.0)))
    assert heel_reach(SingleSupportConfig(params=PARAMS)) == pytest.approx(-float(zmp), abs=1e-9)
    assert 0.3 < heel_reach(SingleSupportConfig(params=PARAMS)) < 0.6


def test_the_push_has_its_impulse():
    for shape in ("half_sine", "rectangular"):
        push = TrunkPush(impulse_N_s=2.5, start_time_s=0.2, duration_s=0.1, shape=shape)
        area = quad(push.force_N, 0.0, 0.5, points=[0.2, 0.3], limit=200)[0]
        assert area == pytest.approx(2.5, rel=1e-9)
    with pytest.raises(ValueError, match="TrunkPush.shape"):
        TrunkPush(shape="square")


@pytest.mark.parametrize("closed_loop", [False, True])
def test_the_robot_at_rest_stays_at_rest(closed_loop, design):
    config = SingleSupportConfig(
        params=PARAMS,
        closed_loop=closed_loop,
        regulator=design.reduced_unscaled,
        push=TrunkPush(impulse_N_s=0.0),
    )
    log = build_single_support_diagram(config).simulate(0.3)
    assert log.outcome.completed and log.mode_state[2] == 0
    assert np.max(np.abs(log["true_zmp"])) < 1e-9
    assert np.max(np.abs(log["zmp"])) < 1e-9


def test_coarse_impulse_study_open_and_closed_loop(design, tmp_path):
    base = SingleSupportConfig(params=PARAMS, regulator=design.reduced_unscaled)
    study = impulse_study((2.5, 3.5), rel_tol=0.5, base=base, duration_s=0.6)
    for threshold in (study.open_loop, study.closed_loop):
        assert (threshold.largest_survived_N_s, threshold.first_failing_N_s) == (2.5, 3.5)
        survived, failed = threshold.runs
        assert not survived.rotated and survived.outcome == "completed"
        assert failed.rotated and failed.outcome == "tipped" and failed.rotation_time_s > 0.3
    # A 0.1 s pulse is over before the ZMP loop can act; its non-minimum-phase response only
    # adds to the push.
    assert study.closed_loop.runs[0].max_abs_true_zmp > study.open_loop.runs[0].max_abs_true_zmp
    run, log = run_impulse(3.5, False, base=base, duration_s=0.6, stop_on_rotation=False)
    assert run.rotated and np.min(log["foot_angle"]) < 0.0  # about the toe: heel up
    logs = impulse_example_logs(study, base=base)
    assert len(logs) == 4
    fig = impulse_study_figure(study, logs, path=tmp_path / "impulse.png")
    assert (tmp_path / "impulse.png").exists() and len(fig.axes) == 6
    assert "0.1 s" in fig._suptitle.get_text() and "Fig. 3" in fig._suptitle.get_text()


def test_the_table_reads_the_metrics_section():
    sec = {
        "push": {"shape": "half_sine"},
        "relative_tolerance": 0.02,
        "inner_loop_gain_scale": 0.1219,
        "trunk_acceleration_limit_motor_rad_s2": 238.6,
        "trunk_acceleration_zmp_budget": 0.1,
        "heel_reach": 0.43,
        "durations": [
            {
                "push_duration_s": 4.0,
                "open_loop": {"largest_survived_N_s": 126.0},
                "closed_loop": {"largest_survived_N_s": 178.0},
                "closed_over_open": 178.0 / 126.0,
                "static_bound_N_s": 126.0 * 1.43,
                "trajectory_bound_N_s": 210.0,
                "fraction_of_trajectory_bound": {"open_loop": 0.6, "closed_loop": 178.0 / 210.0},
            }
        ],
    }
    table = single_support_table({"single_support": sec})
    assert table.rows == [["4.00", "126", "178", "1.41", "180", "210", "0.85"]]
    assert single_support_table({}) is None


@pytest.mark.slow
def test_a_quasi_static_push_beyond_the_inner_loop_is_taken_with_the_zmp_loop(design):
    """A 4 s push 20 % above what the inner loop alone takes: the ZMP loop leans the trunk
    against it and the foot stays flat; the same run without the loop (counterfactual) tips."""
    base = SingleSupportConfig(
        params=PARAMS, regulator=design.reduced_unscaled, push=TrunkPush(duration_s=4.0)
    )
    without, _ = run_impulse(152.0, False, base=base, duration_s=6.3)
    with_loop, log = run_impulse(152.0, True, base=base, duration_s=6.3, stop_on_rotation=False)
    assert without.rotated and not with_loop.rotated
    # It leaned back (trunk motor angle up lowers the ZMP at DC) and stayed inside its travel.
    assert np.max(log["motor_state"][1]) > 500.0
    assert np.max(log["motor_state"][1]) < SingleSupportModel(PARAMS).stop_hi[1]


@pytest.mark.slow
def test_quasi_static_thresholds_beat_the_inner_loop_within_the_static_bound(design):
    base = SingleSupportConfig(params=PARAMS, regulator=design.reduced_unscaled)
    (row,) = push_duration_table((4.0,), rel_tol=0.02, base=base)
    for threshold in (row.open_loop, row.closed_loop):
        assert threshold.relative_bracket <= 0.02
    assert row.closed_loop.first_failing_N_s > 1.2 * row.open_loop.first_failing_N_s
    assert row.closed_loop.largest_survived_N_s <= row.static_bound_N_s * 1.02


def test_the_duration_table_is_the_same_in_worker_processes(design):
    """The thresholds are independent runs: two workers give the serial table exactly."""
    base = SingleSupportConfig(params=PARAMS, regulator=design.reduced_unscaled)
    kw = dict(rel_tol=0.5, base=base, settle_s=0.3, peak_forces_N=(40.0, 55.0))
    (row,) = push_duration_table((0.1,), **kw)
    (other,) = push_duration_table((0.1,), jobs=2, **kw)
    for a, b in ((row.open_loop, other.open_loop), (row.closed_loop, other.closed_loop)):
        assert (a.largest_survived_N_s, a.first_failing_N_s) == (
            b.largest_survived_N_s,
            b.first_failing_N_s,
        )
        assert [r.rotated for r in a.runs] == [r.rotated for r in b.runs]
        # The regulator travels to the workers as transfer-function coefficients.
        for ra, rb in zip(a.runs, b.runs):
            assert ra.max_abs_true_zmp == pytest.approx(rb.max_abs_true_zmp, rel=1e-6)
    assert row.open_loop.largest_survived_N_s == pytest.approx(2 * 40.0 * 0.1 / math.pi)
    assert row.static_bound_N_s == pytest.approx(
        row.open_loop.largest_survived_N_s * (1 + row.heel_reach)
    )
