"""The float core (biped_zmp.model.core and the control laws' cores) against the float path it
replaced and against its own reference commit.

* The modules as they were at commit ``b8b5016`` (read with ``git show``): the estimator and the
  sliding-mode law give the same bits (``==``); the plant, the SMART kinematics and the outer-loop
  update agree to 1e-13 of each output's range (the core now takes theta_2's trig by the
  angle-addition identities, divides once where it divided three times and takes the SMART
  rocker's swing by an arcsine instead of an atan2, which is exact in
  algebra but not in the last bit; the outer-loop law's arithmetic was reordered since).
* The core as it is at :data:`CORE_COMMIT` (the commit of those formulas): ``==`` on every
  output of the plant and the SMART kinematics, so any later change of its roundoff is a
  deliberate re-basing, as this one was.
* numba's compiled copy of the same source gives the same bits as Python's floats.

Both sides of every comparison run on this machine, so none depends on the CPU's roundoff.
"""

import dataclasses
import inspect
import subprocess
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from biped_zmp.controllers.inner_loop import (
    SlidingModeController,
    SlidingModeGains,
    estimated_model_constants,
    estimated_motor_terms,
    sliding_mode_constants,
    sliding_mode_law,
)
from biped_zmp.controllers.zmp_controller import ZmpHinfController
from biped_zmp.model import core
from biped_zmp.model.params import JointComplianceParams, PrototypeParams
from biped_zmp.model.plant import (
    BipedPlant,
    PrototypeScalars,
    evaluate_prototype,
    plant_constants,
    static_equilibrium_state,
)
from biped_zmp.model.sensors import ForceSensorParams, ForceSensorZmpEstimator, sensor_constants
from biped_zmp.model.smart import SmartLinkage
from biped_zmp.paper.estimated_model import EstimatedMotorModel
from biped_zmp.simulation.cascade import default_outer_loop_params, default_regulator

ROOT = Path(__file__).resolve().parents[1]
#: The float path before the core existed: the old formulas.
REFERENCE_COMMIT = "b8b5016"
#: The commit of the core's current formulas, which it must reproduce bit for bit.
CORE_COMMIT = "35ae05c"
#: Agreement with the old formulas, relative to each output's largest magnitude over the
#: random inputs (a few ulps of the terms that cancel in the accelerations).
OLD_FORMULAS_RTOL = 1e-13


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True)


def _old_source(path: str, commit: str = REFERENCE_COMMIT) -> str:
    """``path`` at ``commit``.  Skips only where the history is not there (no git, a shallow
    clone); a commit that is there without the path fails, because a renamed module would
    otherwise turn these comparisons into skips."""
    try:
        have_commit = _git("cat-file", "-e", f"{commit}^{{commit}}").returncode == 0
    except OSError:
        have_commit = False
    if not have_commit:
        pytest.skip(f"git history with commit {commit} is not available")
    shown = _git("show", f"{commit}:{path}")
    if shown.returncode != 0:
        pytest.fail(f"{path} does not exist at {commit}: {shown.stderr.strip()}")
    return shown.stdout


def _load(name: str, source: str, replace=()) -> types.ModuleType:
    for old, new in replace:
        assert old in source
        source = source.replace(old, new)
    module = types.ModuleType(name)
    sys.modules[name] = module  # dataclasses look their module up
    exec(compile(source, f"<{name}>", "exec"), module.__dict__)
    return module


@pytest.fixture(scope="module")
def old():
    smart = _load("_old_smart", _old_source("biped_zmp/model/smart.py"))
    plant = _load(
        "_old_plant",
        _old_source("biped_zmp/model/plant.py"),
        [("from biped_zmp.model.smart import SmartLinkage", "from _old_smart import SmartLinkage")],
    )
    sensors = _load("_old_sensors", _old_source("biped_zmp/model/sensors.py"))
    inner = _load("_old_inner_loop", _old_source("biped_zmp/control/inner_loop.py"))
    outer = _load(
        "_old_zmp_controller",
        _old_source("biped_zmp/control/zmp_controller.py"),
        [("from biped_zmp.control.", "from biped_zmp.controllers.")],
    )
    yield types.SimpleNamespace(smart=smart, plant=plant, sensors=sensors, inner=inner, outer=outer)
    for name in (
        "_old_smart",
        "_old_plant",
        "_old_sensors",
        "_old_inner_loop",
        "_old_zmp_controller",
    ):
        sys.modules.pop(name, None)


def _random_inputs(params, rng, n):
    x0 = static_equilibrium_state(params, 50.0, 270.0)
    for _ in range(n):
        x = (x0 + rng.normal(size=8) * [300, 300, 0.01, 0.01, 50, 50, 0.5, 0.5]).tolist()
        u = (rng.normal(size=2) * 15).tolist()
        plat = (rng.normal(size=3) * [0.1, 0.5, 3]).tolist()
        loads = [abs(rng.normal()), rng.normal() * 0.1, abs(rng.normal()), rng.normal() * 0.1]
        yield x, u, plat, loads


PROTOTYPES = {
    "default": PrototypeParams(),
    "backlash": PrototypeParams(
        ankle_compliance=JointComplianceParams(3900.0, 5.2, 0.004),
        trunk_compliance=JointComplianceParams(12.4, 0.07, 0.01),
    ),
}


def _assert_close_by_range(new_rows, ref_rows, keys, rtol=OLD_FORMULAS_RTOL):
    """Each column of ``new_rows`` within ``rtol`` of its largest magnitude in ``ref_rows``."""
    new, ref = np.asarray(new_rows, float), np.asarray(ref_rows, float)
    assert new.shape == ref.shape
    for j, key in enumerate(keys):
        scale = np.max(np.abs(ref[:, j]))
        err = np.max(np.abs(new[:, j] - ref[:, j]))
        assert err <= rtol * scale, (key, err, scale)


@pytest.fixture(scope="module")
def reference_core():
    """:mod:`biped_zmp.model.core` as it was at :data:`CORE_COMMIT`."""
    module = _load("_reference_core", _old_source("biped_zmp/model/core.py", CORE_COMMIT))
    yield module
    sys.modules.pop("_reference_core", None)


@pytest.mark.parametrize("name", sorted(PROTOTYPES))
def test_evaluate_prototype_agrees_with_the_old_float_path(old, name):
    params = PROTOTYPES[name]
    K_new, K_old = PrototypeScalars(params), old.plant._Constants(params)
    rng = np.random.default_rng(7)
    for want in (True, False):
        new_rows, ref_rows, keys = [], [], None
        for x, u, plat, loads in _random_inputs(params, rng, 300):
            new = evaluate_prototype(K_new, x, u, plat, loads, want_forces=want)
            ref = old.plant.evaluate_prototype(K_old, x, u, plat, loads, want_forces=want)
            keys = sorted(ref)
            assert set(new) >= set(ref)
            new_rows.append([np.ravel(new[k]) for k in keys])
            ref_rows.append([np.ravel(ref[k]) for k in keys])
        widths = [len(v) for v in ref_rows[0]]
        flat = [f"{k}[{i}]" for k, w in zip(keys, widths) for i in range(w)]
        _assert_close_by_range(
            [np.concatenate(r) for r in new_rows], [np.concatenate(r) for r in ref_rows], flat
        )


def test_smart_kinematics_agree_with_the_old_formulas(old):
    params = PrototypeParams()
    rng = np.random.default_rng(1)
    for sp in (params.ankle_smart, params.trunk_smart):
        new, ref = SmartLinkage(sp), old.smart.SmartLinkage(sp)
        np.testing.assert_allclose(new.toggle_motor_angles, ref.toggle_motor_angles, rtol=1e-13)
        np.testing.assert_allclose(new.half_travel, ref.half_travel, rtol=1e-13)
        gammas = rng.uniform(*ref.toggle_motor_angles, size=200)
        new_rows = [new.joint_angle_derivatives(float(g)) + (new.joint_angle(float(g)),)
                    for g in gammas]  # fmt: skip
        ref_rows = [ref.joint_angle_derivatives(float(g)) + (ref.joint_angle(float(g)),)
                    for g in gammas]  # fmt: skip
        _assert_close_by_range(new_rows, ref_rows, ("q", "dq", "d2q", "joint_angle"))
        arrays = rng.uniform(*ref.toggle_motor_angles, size=50)
        _assert_close_by_range(
            np.transpose(new.joint_angle_derivatives(arrays)),
            np.transpose(ref.joint_angle_derivatives(arrays)),
            ("q", "dq", "d2q"),
        )


def test_core_is_bit_identical_to_its_reference_commit(reference_core):
    """The plant (both sides of the backlash, with and without forces) and the SMART
    kinematics give the bits of :data:`CORE_COMMIT`.  A change detector, not a physics
    check: it fails on any edit of the core's roundoff, which must then be re-based here
    deliberately (the physics is the old-formula and agreement tests' job)."""
    rng = np.random.default_rng(9)
    for name, params in sorted(PROTOTYPES.items()):
        P = plant_constants(params)
        for x, u, plat, loads in _random_inputs(params, rng, 300):
            for want in (True, False):
                assert core.prototype(P, x, u, plat, loads, want) == reference_core.prototype(
                    P, x, u, plat, loads, want
                ), name
        for L in (P.smart1, P.smart2):
            for gamma in rng.normal(size=100) * 300.0 + L.gc:
                g = float(gamma)
                assert core.smart_joint(L, g) == reference_core.smart_joint(L, g)
                assert core.smart_joint_ratio(L, g) == reference_core.smart_joint_ratio(L, g)
                assert core.smart_joint_angle(L, g) == reference_core.smart_joint_angle(L, g)


def test_biped_plant_outputs_agree_with_the_old_float_path(old):
    params = PROTOTYPES["backlash"]
    systems = (BipedPlant(params), old.plant.BipedPlant(params))
    contexts = [s.CreateDefaultContext() for s in systems]
    rng = np.random.default_rng(2)
    new_rows, ref_rows = [], []
    for x, u, plat, loads in _random_inputs(params, rng, 50):
        outputs = []
        for system, context in zip(systems, contexts):
            context.SetContinuousState(x)
            system.get_motor_voltage_input_port().FixValue(context, u)
            system.get_platform_motion_input_port().FixValue(context, plat)
            system.get_foot_loads_input_port().FixValue(context, loads)
            outputs.append(
                [system.EvalTimeDerivatives(context).CopyToVector()]
                + [
                    system.GetOutputPort(name).Eval(context)
                    for name in ("load_cell_forces", "true_zmp")
                ]
            )
        new_rows.append(np.concatenate(outputs[0]))
        ref_rows.append(np.concatenate(outputs[1]))
    keys = [f"xdot[{i}]" for i in range(8)] + ["rear_N", "front_N", "true_zmp"]
    _assert_close_by_range(new_rows, ref_rows, keys)


def test_estimator_is_bit_identical(old):
    params = ForceSensorParams(cell_gains=(1.01, 0.98), cell_offsets_N=(0.5, -1.5))
    new = ForceSensorZmpEstimator(params, initial_cell_forces_N=(140.0, 150.0))
    ref = old.sensors.ForceSensorZmpEstimator(
        old.sensors.ForceSensorParams(**vars(params)), initial_cell_forces_N=(140.0, 150.0)
    )
    x0 = new.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
    np.testing.assert_array_equal(
        x0, ref.CreateDefaultContext().get_continuous_state_vector().CopyToVector()
    )
    rng = np.random.default_rng(3)
    for trial in range(100):
        x = (x0 + rng.normal(size=x0.size) * 30.0).tolist()
        if trial % 10 == 0:
            x[:8] = [0.5] * 8  # unloaded foot: the hold branch
        cells = (rng.normal(size=2) * 30 + 150).tolist()
        assert new.state_derivatives(x, cells) == ref.state_derivatives(x, cells)
        assert new.zmp_and_validity(x) == ref.zmp_and_validity(x)


def test_sliding_mode_law_is_bit_identical(old):
    new, ref = SlidingModeController(), old.inner.SlidingModeController()
    rng = np.random.default_rng(4)
    for _ in range(300):
        reference = rng.normal(size=6) * [100, 200, 300, 300, 1e4, 1e4] + [50, 270, 0, 0, 0, 0]
        state = rng.normal(size=4) * [100, 200, 300, 300] + [50, 270, 0, 0]
        reference, state = reference.tolist(), state.tolist()
        assert new.control(reference, state) == ref.control(reference, state)


def test_estimated_motor_terms_core_equals_the_model():
    model = EstimatedMotorModel()
    E = estimated_model_constants(model)
    rng = np.random.default_rng(5)
    for g1, g2 in rng.normal(size=(200, 2)) * 200 + [50, 270]:
        assert estimated_motor_terms(E, float(g1), float(g2)) == tuple(
            model.motor_terms(float(g1), float(g2))
        )


def test_outer_loop_update_agrees_with_the_old_float_path(old):
    """Through both regions, a switch each way, the speed limit and a travel limit.  Until
    the first switch each update is within 1e-13 of the group's largest entry (the law's
    arithmetic was reordered since the reference commit, which moves last bits) and the
    switch comes at the same sample; from the switch on the bumpless transfer is the current
    design, not the old one (its own tests: test_outer_loop_backends, test_bumpless*)."""
    params = default_outer_loop_params(PrototypeParams())
    end = default_regulator() * 0.8
    new = ZmpHinfController(default_regulator(), end, params)
    # The old parameters know the two-region fields only (the N-region ones default to them).
    known = set(inspect.signature(old.outer.ZmpControllerParams).parameters)
    ref = old.outer.ZmpHinfController(
        default_regulator(),
        end,
        old.outer.ZmpControllerParams(**{k: v for k, v in vars(params).items() if k in known}),
    )
    contexts = [s.CreateDefaultContext() for s in (new, ref)]
    rng = np.random.default_rng(6)
    regions, positions = [], []
    compared = 0
    for k in range(6000):
        zmp = [0.3 * np.sin(k * 0.0008) + 0.01 * rng.normal()]
        ankle_speed = [20.0 * rng.normal()]
        for system, context in zip((new, ref), contexts):
            system.get_zmp_measured_input_port().FixValue(context, zmp)
            system.get_zmp_reference_input_port().FixValue(context, [0.0])
            system.get_ankle_reference_speed_input_port().FixValue(context, ankle_speed)
        values = [s.EvalUniquePeriodicDiscreteUpdate(c) for s, c in zip((new, ref), contexts)]
        for context, value in zip(contexts, values):
            context.SetDiscreteState(value)
        internal = contexts[0].get_discrete_state(new.internal_state_index()).get_value()
        positions.append(internal[0])
        regions.append(internal[2])
        if not compared and regions[-1] != regions[0]:
            old_internal = contexts[1].get_discrete_state(ref.internal_state_index()).get_value()
            assert old_internal[2] == internal[2], k  # the old law switches at this sample too
            compared = k
        if not compared:
            for i in range(values[0].num_groups()):
                a, b = values[0].get_vector(i).get_value(), values[1].get_vector(i).get_value()
                # The law's state has grown entries at its end since (the previous error of
                # the bumpless transfer): the old layout is its prefix.
                assert a.size >= b.size
                np.testing.assert_allclose(
                    a[: b.size], b, rtol=0.0, atol=OLD_FORMULAS_RTOL * np.max(np.abs(b))
                )
    assert compared > 100  # the comparison covered the run up to the first switch
    assert np.count_nonzero(np.diff(regions)) >= 2  # to the end regulator and back
    assert max(positions) == params.trunk_max_motor_rad


def test_plant_constants_carry_every_parameter():
    """A campaign varies prototype parameters as data: the core constants follow them."""
    base = PrototypeParams()
    heavy = base.replace(trunk=dataclasses.replace(base.trunk, mass_kg=4.0))
    P0, P1 = plant_constants(base), plant_constants(heavy)
    assert P1.m2 == 4.0 and P0.m2 == 3.0 and P1.M12 != P0.M12
    assert P0.smart1 == PrototypeScalars(base).linkages[0].core


def test_numba_core_equals_float_core():
    """numba's copy of the same source (libm's sin/cos/atan2, no fast-math) gives the same
    bits as Python's math."""
    pytest.importorskip("numba")
    # numba is optional for the float core: the compiled copy only when it is installed.
    from biped_zmp.simulation.kernel import NUMBA_CORE

    params = PROTOTYPES["backlash"]
    P = plant_constants(params)
    rng = np.random.default_rng(8)
    for x, u, plat, loads in _random_inputs(params, rng, 300):
        ref = core.prototype(P, x, u, plat, loads, True)
        got = NUMBA_CORE.prototype(
            P,
            np.array(x),
            (u[0], u[1]),
            (plat[0], plat[1], plat[2]),
            (loads[0], loads[1], loads[2], loads[3]),
            True,
        )
        assert got == ref
    S = sensor_constants(ForceSensorParams())
    x0 = np.array(
        ForceSensorZmpEstimator(initial_cell_forces_N=(140.0, 150.0))
        .CreateDefaultContext()
        .get_continuous_state_vector()
        .CopyToVector()
    )
    G, E = (
        sliding_mode_constants(SlidingModeGains()),
        estimated_model_constants(EstimatedMotorModel()),
    )
    for _ in range(100):
        x = x0 + rng.normal(size=x0.size) * 30.0
        ref, got = [0.0] * x.size, np.zeros(x.size)
        core.sensor_rates(S, x.tolist(), 150.0, 140.0, ref)
        NUMBA_CORE.sensor_rates(S, x, 150.0, 140.0, got)
        assert got.tolist() == ref
        r = (
            rng.normal(size=10) * [100, 200, 300, 300, 1e4, 1e4, 100, 200, 300, 300]
            + [50, 270, 0, 0, 0, 0, 50, 270, 0, 0]
        ).tolist()
        terms = estimated_motor_terms(E, r[0], r[1])
        assert NUMBA_CORE.estimated_motor_terms(E, r[0], r[1]) == terms
        assert NUMBA_CORE.sliding_mode_law(G, terms, *r) == sliding_mode_law(G, terms, *r)
