"""The paper's design chain on measured families (Caballero et al. 2004, secs. 7.1-7.2, 10):
recovery of a known plant from a hand-written CSV, the command, the config file, and every bad
input as one line with nothing written."""

import argparse
import dataclasses
import json
import math

import control as ct
import numpy as np
import pytest
import yaml
from numpy.testing import assert_allclose

from biped_zmp.cli.args_design import add_design_parser
from biped_zmp.cli.main import load_registered
from biped_zmp.cli.registry import COMMANDS
from biped_zmp.design.frd import frd_response, make_frd
from biped_zmp.design.measured_config import (
    DesignConfig,
    DesignWeights,
    check_config_against_data,
    load_design_config,
)
from biped_zmp.paper import equations as pm
from biped_zmp.pipeline import measured_outputs as md
from biped_zmp.pipeline.measured_design import design_from_families, regulator_schedule
from biped_zmp.pipeline.measured_outputs import write_design_outputs
from biped_zmp.sysid.frd_csv import read_frd_csv, write_frd_csv
from biped_zmp.sysid.linearize import linearize_prototype
from biped_zmp.sysid.nominal_fit import fit_nominal_model

OMEGA = np.logspace(-1, math.log10(30.0), 20)
C3, C0 = 7.1, 144.1  # eq. 9's numerator
HEADER = "operating_point,amplitude,frequency_rad_s,magnitude,phase_deg"


def _known_response(k: int) -> np.ndarray:
    """(c3 s^2 - c0)/D_eq9 (1 + 0.3 k s/(s + 20)): a known multiplicative perturbation."""
    s = 1j * OMEGA
    return (
        np.polyval([C3, 0.0, -C0], s) / np.polyval(pm.G_P_DEN, s) * (1 + 0.3 * k * s / (s + 20.0))
    )


def _write_known_csv(path) -> None:
    """Written by hand (not by the package): wrapped phase, rows shuffled, comments."""
    rows = []
    for amplitude, k in ((20, -1), (50, 0), (100, 1)):
        for w, g in zip(OMEGA, _known_response(k)):
            rows.append(
                f"270,{amplitude},{float(w):.17g},{abs(g):.17g},{math.degrees(np.angle(g)):.17g}"
            )
    rng = np.random.default_rng(3)
    rows = [rows[i] for i in rng.permutation(len(rows))]
    path.write_text(
        "# a known plant, eq. 9 with +-30 % high-frequency perturbations\n"
        f"{HEADER}\n" + "\n".join(rows) + "\n"
    )


def _parser():
    parser = argparse.ArgumentParser(prog="biped-zmp")
    add_design_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def _run(argv) -> int:
    # What biped-zmp runs for the parsed command: its registered handler.
    args = _parser().parse_args(argv)
    return load_registered(COMMANDS[args.command].handler)(args)


@pytest.fixture(scope="module")
def known_run(tmp_path_factory):
    """The command on the hand-written CSV: (exit code, out dir, design.json)."""
    root = tmp_path_factory.mktemp("known")
    csv_path = root / "known.csv"
    _write_known_csv(csv_path)
    out = root / "out"
    code = _run(["design", "--frd", str(csv_path), "--out", str(out), "--quiet"])
    doc = json.loads((out / "design.json").read_text()) if code == 0 else None
    return code, out, doc


@pytest.fixture(scope="module")
def linearized_families():
    g = linearize_prototype().trunk_to_zmp
    r = np.asarray(ct.frequency_response(g, OMEGA).complex).reshape(-1)
    return {a: make_frd(r * (1 + 0.03 * (a / 50 - 1)), OMEGA) for a in (20.0, 50.0, 100.0)}


@pytest.fixture(scope="module")
def round_trip(linearized_families, tmp_path_factory):
    """Families through write_frd_csv/read_frd_csv, then designed: (read back, design).

    The +-3 % spread of these families gives a cover that sb10yd extrapolates flat and small
    above 30 rad/s; mixsyn then returns a controller with a closed-loop pole in the right
    half plane, so the cover is made to reach 100 % above the data (the remedy of
    docs/measured_design.md)."""
    path = write_frd_csv(tmp_path_factory.mktemp("rt") / "lin.csv", {270.0: linearized_families})
    back = read_frd_csv(path)[270.0]
    config = DesignConfig(uncertainty_above_data=1.0)
    return back, design_from_families(back, config, operating_point=270.0, source=str(path))


# ------------------------------------------------------------------------ the chain
def test_command_writes_every_file(known_run):
    code, out, doc = known_run
    assert code == 0
    for name in ("design.json", "design.md", "schedule.yaml"):
        assert (out / name).is_file()
    stems = ("fig13_14_fit_270", "fig15_cover_270", "fig18_controller_270", "fig19_nyquist_270")
    for stem in stems:
        for ext in ("png", "svg"):
            assert (out / "figures" / f"{stem}.{ext}").stat().st_size > 0
    assert not [p for p in out.parent.iterdir() if p.name.startswith(".out.")]  # no temp left
    svg = (out / "figures" / "fig15_cover_270.svg").read_text()
    assert "Fig. 15" in svg


def test_known_plant_is_recovered(known_run):
    """c3, c0 within 5 %; the cover bounds every point; the regulator passes the small gain."""
    _, _, doc = known_run
    p = doc["operating_points"]["270"]
    assert p["nominal"]["c3"] == pytest.approx(C3, rel=0.05)
    assert p["nominal"]["c0"] == pytest.approx(C0, rel=0.05)
    assert p["nominal"]["rhp_zero_rad_s"] == pytest.approx(math.sqrt(C0 / C3), rel=0.05)
    assert p["cover"]["bounds_all_points"] is True and p["cover"]["min_ratio_to_data"] >= 1.0
    assert p["cover"]["stable"] and p["cover"]["minimum_phase"] and p["cover"]["order"] == 4
    # the worst perturbation, |0.3 s/(s + 20)| at 30 rad/s, is what the cover must reach
    assert p["cover"]["largest_deviation"] == pytest.approx(0.3 * 30 / math.hypot(20, 30), rel=0.1)
    syn = p["synthesis"]
    assert syn["gamma"] == pytest.approx(1.01 * syn["gamma_optimal"], rel=1e-9)
    assert syn["reduced_stable"] and p["controller"]["order"] == 6
    assert p["small_gain"]["reduced"]["passes"] and p["small_gain"]["reduced"]["peak"] < 1.0
    assert p["discrete_loop"]["stable"]
    c = p["controller"]
    assert c["discrete"]["sample_period_s"] == pytest.approx(0.9e-3)
    assert np.asarray(c["continuous"]["A"]).shape == (6, 6)
    assert len(c["continuous"]["den"]) == 7


def test_schedule_and_summary_name_units(known_run):
    _, out, doc = known_run
    schedule = yaml.safe_load((out / "schedule.yaml").read_text())
    (region,) = schedule["regions"]
    assert region["operating_point_motor_rad"] == 270.0
    assert region["lower_motor_rad"] == -math.inf and region["upper_motor_rad"] == math.inf
    assert region["sample_period_s"] == pytest.approx(0.9e-3) and region["error_sign"] == -1
    speed = doc["operating_points"]["270"]["controller"]["discrete_speed_regulator"]
    assert_allclose(np.asarray(region["A"]), np.asarray(speed["A"]))
    text = (out / "design.md").read_text()
    for words in ("motor rad", "rad/s", "normalised ZMP", "bounds every point: yes", "passes"):
        assert words in text


def test_round_trip_design_reproduces_nominal_fit(round_trip, linearized_families):
    back, design = round_trip
    for a in linearized_families:
        assert_allclose(
            frd_response(back[a])[1], frd_response(linearized_families[a])[1], rtol=1e-12, atol=0
        )
    reference = fit_nominal_model(linearized_families)
    assert design.nominal.c3 == pytest.approx(reference.c3, rel=1e-12)
    assert design.nominal.c0 == pytest.approx(reference.c0, rel=1e-12)
    assert design.nominal.rigid_without_lag.c3_normalised == pytest.approx(
        reference.rigid_without_lag.c3_normalised, rel=1e-12
    )
    assert design.cover.covers()
    assert design.regulator.gamma_optimal > 0 and design.controller.nstates == 6


def test_schedule_bounds_are_midpoints_and_outputs_replace_atomically(round_trip, tmp_path):
    _, design = round_trip
    designs = {
        520.0: dataclasses.replace(design, operating_point=520.0),
        270.0: design,
        20.0: dataclasses.replace(design, operating_point=20.0),
    }
    regions = regulator_schedule(designs)["regions"]
    assert [r["operating_point_motor_rad"] for r in regions] == [20.0, 270.0, 520.0]
    assert [(r["lower_motor_rad"], r["upper_motor_rad"]) for r in regions] == [
        (-math.inf, 145.0),
        (145.0, 395.0),
        (395.0, math.inf),
    ]
    # 20 and 520 lie 250 motor rad either side of the centre: one distance, no switching.
    assert regulator_schedule(designs)["switching"] is None
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("not ours")
    write_design_outputs(designs, out, figures=False)
    assert (out / "keep.txt").is_file() and (out / "schedule.yaml").is_file()
    doc = json.loads((out / "design.json").read_text())
    assert list(doc["operating_points"]) == ["520", "270", "20"]


def test_schedule_switching_orders_regions_by_distance_from_the_centre(round_trip):
    _, design = round_trip
    points = (470.0, 270.0, 170.0, 300.0)  # distances 200, 0, 100, 30
    designs = {p: dataclasses.replace(design, operating_point=p) for p in points}
    switching = regulator_schedule(designs)["switching"]
    assert switching["trunk_centre_motor_rad"] == 270.0
    assert switching["region_order"] == ["270", "300", "170", "470"]
    assert switching["thresholds_motor_rad"] == [15.0, 65.0, 150.0]
    # at most 20 wide, and at most half the gap to a neighbouring boundary (and to 0)
    assert switching["hysteresis_motor_rad"] == [7.5, 20.0, 20.0]


def test_a_failing_step_writes_nothing(round_trip, tmp_path, monkeypatch):
    _, design = round_trip

    def broken(*_args, **_kwargs):
        raise RuntimeError("figure failed")

    monkeypatch.setattr(md, "design_figures", broken)
    with pytest.raises(RuntimeError, match="figure failed"):
        write_design_outputs({270.0: design}, tmp_path / "out")
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------------ config
def test_config_yaml_accepts_yaml12_numbers(tmp_path):
    path = tmp_path / "design.yaml"
    path.write_text(
        "band_rad_s: [1e-1, 3e1]\ncover_order: auto\nsample_period_s: 5e-4\n"
        "weights:\n  steady_state_error: 5e-3\n  w_u_rolloff_rad_s: 2e2\n"
    )
    config = load_design_config(path)
    assert config.band_rad_s == (0.1, 30.0) and config.cover_order == "auto"
    assert config.sample_period_s == 5e-4
    assert config.weights == DesignWeights(steady_state_error=5e-3, w_u_rolloff_rad_s=200.0)


@pytest.mark.parametrize(
    "text, words",
    [
        ("band_rad_s: [30, 0.1]\n", ["design.yaml", "DesignConfig.band_rad_s", "0 < low < high"]),
        ("colour: red\n", ["design.yaml", "DesignConfig field = 'colour'", "band_rad_s"]),
        ("weights: {w_u: -1}\n", ["design.yaml", "DesignWeights.w_u = -1"]),
        ("weights: {wu: 1}\n", ["design.yaml", "DesignWeights field = 'wu'"]),
        ("cover_order: 2.5\n", ["design.yaml", "DesignConfig.cover_order", "'auto'"]),
        ("marginal: both\n", ["design.yaml", "DesignConfig.marginal"]),
        ("sample_period_s: 0\n", ["design.yaml", "DesignConfig.sample_period_s"]),
        ("- 1\n- 2\n", ["design.yaml", "the top level"]),
        ("band_rad_s: [0.1\n", ["design.yaml", "not valid YAML"]),
    ],
)
def test_bad_config_is_one_line(text, words, tmp_path):
    path = tmp_path / "design.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        load_design_config(path)
    message = str(info.value)
    assert "\n" not in message
    for word in words:
        assert word in message, message


# ------------------------------------------------------------------------ bad input
def _grid_families(n: int):
    w = np.logspace(-1, math.log10(30.0), n)
    return {1.0: make_frd(np.polyval([C3, 0, -C0], 1j * w) / np.polyval(pm.G_P_DEN, 1j * w), w)}


@pytest.mark.parametrize(
    "config, field, words",
    [
        (DesignConfig(band_rad_s=(100.0, 200.0)), "band_rad_s", ["the band is outside the data"]),
        (DesignConfig(band_rad_s=(20.0, 30.0)), "band_rad_s", ["at least 5", "it holds 1"]),
        (DesignConfig(cover_order=8), "cover_order", ["[1, 5]"]),
        (DesignConfig(nominal="general", denominator_order=7), "denominator_order", ["[2, 6]"]),
    ],
)
def test_choices_impossible_for_the_data(config, field, words):
    with pytest.raises(ValueError) as info:
        check_config_against_data(config, _grid_families(6), where="m.csv: operating point 1: ")
    message = str(info.value)
    assert "\n" not in message and message.startswith("m.csv: operating point 1: ")
    assert f"DesignConfig.{field}" in message and "is outside the allowed range" in message
    for word in words:
        assert word in message, message


def test_no_families_is_an_error():
    with pytest.raises(ValueError, match="at least one measured family"):
        design_from_families({})


def _bad_csv(tmp_path, case):
    rows = [f"270,20,{float(w)!r},1e-4,170" for w in OMEGA]
    lines = {
        "missing column": ["operating_point,amplitude,frequency_rad_s,magnitude"]
        + [r.rsplit(",", 1)[0] for r in rows],
        "extra column": [HEADER + ",x"] + [r + ",1" for r in rows],
        "non-numeric": [HEADER] + rows[:3] + ["270,20,9.5,high,0"],
        "nan": [HEADER] + rows[:3] + ["270,20,9.5,nan,0"],
        "inf": [HEADER] + rows[:3] + ["270,20,inf,1e-4,0"],
        "magnitude <= 0": [HEADER] + rows[:3] + ["270,20,9.5,-2e-4,0"],
        "duplicated frequency": [HEADER] + rows + [rows[5]],
        "fewer than 5 points": [HEADER] + rows[:4],
        "a single frequency": [HEADER] + rows + ["270,50,1.0,1e-4,170"],
        "operating point with no data": [HEADER] + rows + ["520,,,,"],
    }[case]
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize(
    "case",
    [
        "missing column",
        "extra column",
        "non-numeric",
        "nan",
        "inf",
        "magnitude <= 0",
        "duplicated frequency",
        "fewer than 5 points",
        "a single frequency",
        "operating point with no data",
    ],
)
def test_command_bad_csv_exit_2_one_line_nothing_written(case, tmp_path, capsys):
    path = _bad_csv(tmp_path, case)
    out = tmp_path / "out"
    assert _run(["design", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("biped-zmp: error: "), err
    assert str(path) in err and "line " in err and "column " in err
    assert "is outside the allowed range" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv"]


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--band", "100", "200"], ["band_rad_s", "outside the data"]),
        (["--band", "1", "10"], ["band_rad_s", "it holds 3"]),
        (["--cover-order", "12"], ["cover_order", "[1, 4]"]),
        (["--operating-point", "300"], ["operating point = '300'", "270"]),
    ],
)
def test_command_bad_choice_for_the_data_exit_2(argv, words, tmp_path, capsys):
    rows = [f"270,20,{float(w)!r},1e-4,170" for w in np.logspace(-1, 1, 5)]
    path = tmp_path / "m.csv"
    path.write_text("\n".join([HEADER] + rows) + "\n")
    out = tmp_path / "out"
    assert _run(["design", str(path), "--out", str(out)] + argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(path) in err, err
    for word in words:
        assert word in err, err
    assert not out.exists()


def test_command_bad_config_exit_2(tmp_path, capsys):
    (tmp_path / "c.yaml").write_text("reduced_order: 0\n")
    _write_known_csv(tmp_path / "k.csv")
    code = _run(
        [
            "design",
            str(tmp_path / "k.csv"),
            "--config",
            str(tmp_path / "c.yaml"),
            "--out",
            str(tmp_path / "out"),
        ]
    )
    err = capsys.readouterr().err
    assert code == 2 and "DesignConfig.reduced_order = 0" in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("argv", [[], ["a.csv", "--frd", "b.csv"]])
def test_the_command_wants_exactly_one_csv(argv, tmp_path, capsys):
    assert _run(["design", *argv, "--out", str(tmp_path / "out")]) == 2
    assert "exactly one measured-data file" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_a_cover_set_by_a_left_out_point_says_so_and_exits_3(tmp_path, capsys):
    """The shipped example with its two most perturbed points (A = 20 and 100 motor rad at
    30 rad/s, where |0.3 s/(s + 20)| peaks) flagged as saturated: the fit leaves them out,
    the cover still bounds them and is set by one, so design prints that in one line, lists
    it under warnings and exits 3; unflagged (the counterfactual) it exits 0."""
    from biped_zmp.cli.design_command import EXAMPLE_DIR, EXIT_CHECK_FAILED
    from biped_zmp.cli.main import main as cli_main

    lines = (EXAMPLE_DIR / "measured.csv").read_text().splitlines()
    out_lines = []
    for line in lines:
        if line.startswith("#"):
            continue
        if line.startswith("operating_point"):
            out_lines.append(line + ",fundamental_fraction,left_out")
            continue
        cells = line.split(",")
        flagged = cells[1] in ("20", "100") and float(cells[2]) == pytest.approx(30.0)
        out_lines.append(line + ",1.0," + ("servo_saturated" if flagged else ""))
    path = tmp_path / "flagged.csv"
    path.write_text("\n".join(out_lines) + "\n")
    code = cli_main(["design", str(path), "--out", str(tmp_path / "d"), "--no-figures", "--quiet"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == EXIT_CHECK_FAILED == 3
    assert len(err) == 1 and "the cover is set by a point the fit left out" in err[0]
    p = json.loads((tmp_path / "d" / "design.json").read_text())["operating_points"]["270"]
    assert p["failed_checks"] and p["failed_checks"][0] in p["warnings"]
    assert sorted(p["data"]["points_left_out_of_fit"]) == [[20.0, 30.0], [100.0, 30.0]]
    plain = tmp_path / "plain.csv"
    plain.write_text("\n".join(line.rsplit(",", 2)[0] for line in out_lines) + "\n")
    argv = ["design", str(plain), "--out", str(tmp_path / "e"), "--no-figures", "--quiet"]
    assert cli_main(argv) == 0
