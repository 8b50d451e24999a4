"""The generated C controller: strict compiles (C99 and C++), the printer's subset, and the
closed loop through the compiled module against the compiled kernel (E1 20 s, E6 with
switching) in double and in single precision."""

import dataclasses
import json
import shutil
import subprocess

import numpy as np
import pytest
from scipy.signal import cont2discrete

from biped_zmp.cli.main import main
from biped_zmp.controllers import zmp_controller
from biped_zmp.design.chain import paper_regulator, smart_gain_ratio
from biped_zmp.design.frd import make_frd
from biped_zmp.embedded.build import check_compiles
from biped_zmp.embedded.c_printer import INT, REAL, CPrinter, CPrinterError
from biped_zmp.embedded.check import (
    bit_check,
    claim_values,
    in_process_controller,
    module_stepper,
    open_loop_log,
    scenario_case,
)
from biped_zmp.embedded.codegen import generate_module, write_module
from biped_zmp.embedded.drake_plant import run_drake_hil
from biped_zmp.embedded.hil import run_hil
from biped_zmp.embedded.numbers import controller_numbers, export_config
from biped_zmp.embedded.plant_side import PlantSide, run_in_loop
from biped_zmp.experiments.scenarios import scenario_to_config
from biped_zmp.model.params import PrototypeParams
from biped_zmp.model.sensors import ForceSensorParams
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline.experiments import read_controller
from biped_zmp.pipeline.measured_design import design_from_families
from biped_zmp.pipeline.measured_outputs import write_design_outputs
from biped_zmp.simulation.cascade import (
    CascadeConfig,
    build_cascade_diagram,
    default_outer_loop_params,
    default_regulator,
    outer_loop_controller,
)

pytestmark = pytest.mark.skipif(
    shutil.which("cc") is None or shutil.which("g++") is None, reason="needs cc and g++"
)

#: The kernel's controller outputs and the generated module's, double build (issue target).
DOUBLE_TOLERANCE = 1e-12


@pytest.fixture(scope="module")
def e1_case():
    # The 20 s E1 run: 1 kg at the front placed at 1 s, removed at 5 s.
    return scenario_case("e1_load_steps", "m1_front", 20.0)


@pytest.fixture(scope="module")
def e1_double(e1_case):
    return bit_check(scenario_to_config(e1_case), e1_case.duration_s)


@pytest.mark.parametrize("controller", ["eq16", "eq16+end"])
@pytest.mark.parametrize("float32", [False, True])
@pytest.mark.parametrize("sensor_filter", ["hardware", "software"])
def test_module_compiles_strictly_as_c99_and_cxx(controller, float32, sensor_filter, tmp_path):
    k = controller_numbers(export_config(controller), controller)
    module = generate_module(k, float32=float32, sensor_filter=sensor_filter)
    write_module(module, tmp_path)
    check_compiles(tmp_path, "c")
    check_compiles(tmp_path, "c++")
    text = module.source
    # No heap, no mutable globals, libm only where it cannot be avoided.
    assert "malloc" not in text and "free(" not in text
    for line in text.splitlines():
        if not line.startswith((" ", "}", "{", "#", "/*", " *")) and line.strip():
            assert line.startswith(("static ", "void ", "typedef")), line
    called = {w for w in ("sin", "cos", "fabs", "sqrt", "exp", "pow", "atan2", "fmin", "fmax")
              if f" {w}{'f' if float32 else ''}(" in text or f"({w}{'f' if float32 else ''}(" in text}  # fmt: skip
    assert called <= {"sin", "cos", "fabs"}


def test_numbers_are_printed_with_repr_precision(tmp_path):
    k = controller_numbers(export_config("eq16"), "eq16")
    source = generate_module(k).source
    # Every regulator matrix entry appears as Python prints it (round-trips exactly).
    for value in np.asarray(k.O.A_minus_I).ravel():
        if value != 0.0:
            assert repr(float(value)).lstrip("-") in source


def test_printer_refuses_what_it_does_not_know():
    def f(x):
        return [x for _ in range(2)]

    with pytest.raises(CPrinterError, match="line"):
        CPrinter().function(f, {}, {"x": REAL})


def test_region_of_printed_as_the_python_rule(tmp_path):
    """The printed region rule of N regions against the Python one on a grid of distances."""
    up, down = (100.0, 200.0, 300.0), (80.0, 180.0, 280.0)
    p = CPrinter("double")
    fn = p.function(zmp_controller.region_of, {"up": up, "down": down},
                    {"prev_active": INT, "d": REAL})  # fmt: skip
    src = tmp_path / "r.c"
    src.write_text(
        "#include <math.h>\n#include <stdio.h>\n" + "\n".join(p.sources)
        + "int main(void){int a; double d; for(a=0;a<4;++a) for(d=0;d<400;d+=7.5)"
        f" printf(\"%d\\n\", {fn.name}(a, d)); return 0;}}\n"
    )  # fmt: skip
    exe = tmp_path / "r"
    subprocess.run(["cc", "-std=c99", "-Wall", "-Werror", str(src), "-o", str(exe)], check=True)
    got = [
        int(v) for v in subprocess.run([str(exe)], capture_output=True, text=True).stdout.split()
    ]
    want = [
        zmp_controller.region_of(up, down, a, d)
        for a in range(4)
        for d in np.arange(0.0, 400.0, 7.5)
    ]
    assert got == want


def test_double_build_equals_the_kernel_on_e1(e1_double):
    assert e1_double.duration_s == 20.0
    for name, dev in e1_double.max_rel.items():
        assert dev <= DOUBLE_TOLERANCE, (name, dev)


def test_double_build_equals_the_kernel_on_e6_with_switching():
    case = scenario_case("e6_switching", "scheduled")
    check = bit_check(scenario_to_config(case), case.duration_s)
    assert check.switches >= 2  # E -> C at the load, C -> E at its removal
    for name, dev in check.max_rel.items():
        assert dev <= DOUBLE_TOLERANCE, (name, dev)


def test_float32_build_keeps_the_e1_claim_values(e1_case, e1_double):
    single = bit_check(scenario_to_config(e1_case), e1_case.duration_s, float32=True)
    print("float32 largest deviations", single.max_abs)
    ol = open_loop_log(e1_case)
    ref = claim_values(e1_case, e1_double.kernel_log, ol)
    got = claim_values(e1_case, single.run.log, ol)
    rel = ref.relative_differences(got)
    print("float32 claim values, relative to the kernel", rel)
    # The claim's verdicts are the same: which events settle in 1-3 s, and whether the
    # closed-loop peak stays below the open loop's.
    for a, b in zip(ref.settling_time_s, got.settling_time_s):
        assert (a is None) == (b is None)
        if a is not None:
            assert (1.0 <= a <= 3.0) == (1.0 <= b <= 3.0)
    for pc_a, pc_b, po in zip(ref.peak_excursion, got.peak_excursion, ref.open_loop_peak_excursion):
        assert (pc_a < po) == (pc_b < po)
    # Within 1 % except the placement's peak excursion: the loop chatters at the voltage
    # limit and single-precision rounding at every sample moves that peak by about 1.4 %
    # (docs/embedded.md: a 1e-12 N perturbation of one cell in double moves it 0.05 %).
    for name, value in rel.items():
        limit = 0.02 if name == "peak_excursion[0]" else 0.01
        assert value <= limit, (name, value)


def test_the_check_catches_a_controller_other_than_the_kernels(e1_case):
    """Counterfactual: eq. 15's module in the place of the eq. 16 kernel deviates at once,
    so the comparison can fail."""
    config = scenario_to_config(e1_case)
    other = dataclasses.replace(config, regulator_centre=paper_regulator("eq15"))
    ctl, _ = in_process_controller(other)
    plant = PlantSide(config)
    ctl.reset(plant.initial_trunk_motor_rad, plant.initial_cells_N)
    run = run_in_loop(config, 2.0, module_stepper(ctl), plant=plant)
    ref = bit_check(config, 2.0)
    assert ref.largest <= DOUBLE_TOLERANCE
    dev = np.abs(run.log["trunk_motor_reference"] - ref.kernel_log["trunk_motor_reference"])
    assert np.max(dev) > 1e-3


def test_the_module_has_one_step_function_and_its_docs(tmp_path):
    k = controller_numbers(export_config("eq16+end"), "eq16+end")
    module = generate_module(k)
    assert "void bzc_step(bzc_state *s, const bzc_inputs *in, bzc_outputs *out);" in module.header
    assert "bzc_init" in module.header and "bzc_reset" in module.header
    assert "voltage limit 12.0 V" in module.readme
    assert module.numbers_json["outer_loop"]["regulator_orders"] == [5, 5]


def test_export_c_command_writes_a_module_that_compiles(tmp_path):
    out = tmp_path / "bzc"
    assert main(["export-c", "--out", str(out), "--controller", "eq16+end", "--quiet"]) == 0
    assert {p.name for p in out.iterdir()} == {
        "biped_zmp_controller.h", "biped_zmp_controller.c", "README.md", "numbers.json"
    }  # fmt: skip
    assert main(["export-c", "--out", str(tmp_path / "x"), "--controller", "nope"]) == 2


@pytest.fixture(scope="module")
def e1_hil(e1_case):
    return run_hil(scenario_to_config(e1_case), e1_case.duration_s, realtime=False)


def test_udp_loop_reproduces_the_in_process_e1_run(e1_case, e1_double, e1_hil):
    """Lock step over UDP (every command applied, however late): the same commands as the
    in-process module, hence the kernel's E1 claim values."""
    assert e1_hil.missed_deadlines == 0
    assert np.array_equal(e1_hil.run.commands, e1_double.run.commands)
    ol = open_loop_log(e1_case)
    ref = claim_values(e1_case, e1_double.kernel_log, ol)
    got = claim_values(e1_case, e1_hil.run.log, ol)
    assert got == ref
    summary = e1_hil.round_trip_summary()
    assert summary["frames"] == len(e1_hil.run.commands[0]) and summary["median_us"] > 0


@pytest.mark.parametrize("fault", ["dropped", "late"])
def test_a_missed_frame_holds_the_voltages_for_one_sample(fault, e1_case, e1_hil):
    config = scenario_to_config(e1_case)
    hil = run_hil(config, 4.0, realtime=False, fault=fault, fault_time_s=2.0)
    k = hil.fault_sample
    assert hil.missed_samples == [k]
    clean = e1_hil.run.commands[:, : k + 1]
    # Up to the fault the run is the clean one; at the fault the plant keeps the voltages.
    assert np.array_equal(hil.run.commands[:, :k], clean[:, :k])
    assert np.array_equal(hil.run.commands[:, k], clean[:, k - 1])
    # A dropped frame is caught up on the next one (the controller's clock stays on the
    # plant's); a late one was stepped when it came, so there is nothing to catch up.
    assert hil.caught_up_frames == (1 if fault == "dropped" else 0)
    # The plant's ZMP moves off the clean run after the fault, and by little (one held
    # sample).
    n = hil.run.log["true_zmp"].shape[1]
    dz = np.abs(hil.run.log["true_zmp"][0] - e1_hil.run.log["true_zmp"][0, :n])
    assert np.all(dz[: k + 1] == 0.0) and 0.0 < np.max(dz) < 0.01


def test_n_region_module_steps_as_the_drake_outer_loop():
    """Three regions (eq. 16 scaled by the SMART gain ratio at 0, 125, 250 motor rad, as the
    scheduled-loop test): the module's outer loop against the Drake ZmpHinfController on the
    same ZMP estimates, sample by sample, through every region and back."""
    proto = PrototypeParams()
    centre = proto.trunk_smart.motor_angle_centre_rad
    params = default_outer_loop_params(
        proto, switch_thresholds_motor_rad=(62.5, 187.5),
        switch_hysteresis_bands_motor_rad=(20.0, 20.0),
    )  # fmt: skip
    regs = [default_regulator() / smart_gain_ratio(centre + o, proto) for o in (0.0, 125.0, 250.0)]
    start = centre + 250.0
    config = CascadeConfig(prototype=proto, outer_loop=params, regulators=tuple(regs),
                           initial_trunk_motor_rad=start)  # fmt: skip
    assert controller_numbers(config).law == "outer_loop_law"  # one law, any number of regions
    ctl, _ = in_process_controller(config)
    ctl.reset(start, (150.0, 150.0))
    outer = outer_loop_controller(config, start)
    ctx = outer.CreateDefaultContext()
    outer.set_initial_state(ctx, start)
    outer.get_input_port(1).FixValue(ctx, [0.0])
    outer.get_input_port(2).FixValue(ctx, [0.0])
    worst, regions = 0.0, []
    for k in range(6000):
        z = 0.05 * np.sin(2 * np.pi * k * 0.0009 / 5.0)  # drives the trunk in and out
        front = 150.0 * (1 + z)
        o = ctl.step((300.0 - front, front), (50.0, start), (0.0, 0.0), (50.0, 0.0, 0.0), 0.0)
        outer.get_input_port(0).FixValue(ctx, [o.zmp])
        ctx.SetDiscreteState(outer.EvalUniquePeriodicDiscreteUpdate(ctx).Clone())
        ref = outer.get_trunk_motor_reference_output_port().Eval(ctx)
        region = outer.get_active_regulator_output_port().Eval(ctx)[0]
        assert o.active_region == region
        for i in range(3):
            worst = max(worst, abs(ref[i] - o.trunk_reference[i]) / max(1.0, abs(ref[i])))
        regions.append(o.active_region)
    assert sorted(set(regions)) == [0, 1, 2] and np.count_nonzero(np.diff(regions)) == 4
    # The Drake system sums its matrix products with numpy (another order): roundoff only.
    assert worst < 1e-11, worst


def test_software_filter_is_the_zero_order_hold_of_the_sensor_model():
    """The module's filter (``--sensor-filter software``) against scipy's own zero-order-hold
    discretisation of the package's cell filter, on raw cells that move."""
    config = export_config("eq16")
    ctl, _ = in_process_controller(config, sensor_filter="software")
    sensors = ForceSensorParams()
    A, B, C = sensors.filter_state_space()
    T = 0.0009
    Ad, Bd, _, _, _ = cont2discrete((A, B.reshape(-1, 1), C.reshape(1, -1), 0.0), T, "zoh")
    foot = sensors.foot
    rear0, front0 = 150.0, 140.0
    ctl.reset(270.0, (rear0, front0))
    steady = np.linalg.solve(A, -B)
    x = [steady * rear0, steady * front0]
    worst = 0.0
    for k in range(3000):
        t = k * T
        cells = (rear0 + 20.0 * np.sin(9.0 * t), front0 + 30.0 * np.cos(23.0 * t) - 30.0)
        y = [float(C @ x[0]), float(C @ x[1])]
        want = ((y[0] * foot.rear_cell_position_m + y[1] * foot.front_cell_position_m)
                / (y[0] + y[1]) - foot.centre_position_m) / (0.5 * foot.length_m)  # fmt: skip
        got = ctl.step(cells, (50.0, 270.0), (0.0, 0.0), (50.0, 0.0, 0.0), 0.0).zmp
        worst = max(worst, abs(got - want))
        x = [Ad @ x[i] + Bd[:, 0] * cells[i] for i in range(2)]
    assert worst < 1e-12, worst


def test_hil_command_writes_its_figures(tmp_path):
    out = tmp_path / "hil"
    assert main(["hil", "--out", str(out), "--duration", "1.5", "--quiet"]) == 0
    data = json.loads((out / "hil.json").read_text())
    assert data["missed_deadlines"] == 0 and data["commands_equal"] is True
    assert data["round_trip"]["frames"] == data["frames"]


def test_open_loop_module_compiles_and_equals_the_kernels_open_loop(e1_case, tmp_path):
    """The ZMP loop off (the E1 counterpart): no regulator states, the set point held."""
    config = scenario_to_config(e1_case, closed_loop=False)
    k = controller_numbers(config, "open loop")
    assert sum(k.orders) == 0 and k.states == 2  # only the law's previous error and its flag
    write_module(generate_module(k, float32=True), tmp_path)
    check_compiles(tmp_path, "c")
    check_compiles(tmp_path, "c++")
    check = bit_check(config, 3.0)
    assert check.largest <= DOUBLE_TOLERANCE


def test_drake_plant_through_the_udp_controller_is_the_cascade_diagram(e1_case):
    """The plant side as the Drake diagram (prototype, estimator, sources) with the generated
    controller over UDP in place of the sliding-mode and outer loops: the cascade diagram's
    own run, signal for signal."""
    config = dataclasses.replace(scenario_to_config(e1_case), log_period_s=0.0009)
    hil = run_drake_hil(config, 2.0)
    ref = build_cascade_diagram(config).simulate(2.0)
    for name in ("zmp", "true_zmp", "state", "motor_voltage_V", "trunk_motor_reference"):
        a, b = np.asarray(ref[name]), np.asarray(hil.log[name])
        assert a.shape == b.shape, name
        assert np.max(np.abs(a - b) / np.maximum(1.0, np.abs(a))) <= DOUBLE_TOLERANCE, name


def test_hil_command_refuses_real_time_on_the_drake_plant(tmp_path):
    argv = ["hil", "--out", str(tmp_path / "h"), "--plant", "drake", "--realtime", "--quiet"]
    assert main(argv) == 2


def test_export_c_of_a_designed_schedule_yaml(tmp_path):
    """A schedule.yaml as biped-zmp design writes it (one design at three trunk points, as
    tests/test_schedule.py): three regions in the module, strictly compiled."""
    s = 1j * np.logspace(-1, np.log10(30.0), 20)
    g = np.polyval([7.1, 0.0, -144.1], s) / np.polyval(pm.G_P_DEN, s)
    families = {
        a: make_frd(g * (1 + 0.3 * k * s / (s + 20.0)), s.imag)
        for a, k in ((20, -1), (50, 0), (100, 1))
    }
    design = design_from_families(families, operating_point=270.0)
    designs = {p: dataclasses.replace(design, operating_point=p) for p in (470.0, 270.0, 370.0)}
    write_design_outputs(designs, tmp_path / "design", figures=False)
    out = tmp_path / "bzc"
    argv = ["export-c", "--out", str(out), "--quiet", "--controller"]
    assert main(argv + [str(tmp_path / "design" / "schedule.yaml")]) == 0
    data = json.loads((out / "numbers.json").read_text())
    assert data["outer_loop"]["regulator_orders"] == [5, 5, 5]
    assert data["outer_loop"]["region_thresholds_motor_rad"] == [50.0, 150.0]


@pytest.mark.parametrize(
    "num, den",
    [([50.0], [1.0, 2.0]), ([100.0], [1.0, 3.0, 2.0])],
    ids=["order1", "order2"],
)
def test_export_c_of_a_low_order_controller_file_compiles_and_equals_the_kernel(
    num, den, e1_case, tmp_path
):
    """A controller file of order 1 or 2 (one regulator, so its one-entry scratch): the CLI
    writes a module that compiles strictly as C99 and C++, and that module closed on the
    plant side gives the kernel's controller outputs over the E1 load placement."""
    path = tmp_path / "controller.json"
    path.write_text(json.dumps({"num": num, "den": den}))
    out = tmp_path / "bzc"
    assert main(["export-c", "--out", str(out), "--quiet", "--controller", str(path)]) == 0
    data = json.loads((out / "numbers.json").read_text())
    assert data["outer_loop"]["regulator_orders"] == [len(den) - 1]
    config = dataclasses.replace(
        scenario_to_config(e1_case), regulator_centre=read_controller(path)
    )
    check = bit_check(config, 2.0)  # the load is placed at 1 s
    # The regulator moves the set point, so its state is exercised, not only carried.
    reference = np.asarray(check.kernel_log["trunk_motor_reference"])[0]
    assert np.ptp(reference) > 0.1
    for name, dev in check.max_rel.items():
        assert dev <= DOUBLE_TOLERANCE, (name, dev)
