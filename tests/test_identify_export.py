"""``biped-zmp identify --export-csv`` and ``--operating-points``: the simulated families in the
CSV that ``biped-zmp design`` reads, and the round trip (Caballero et al. 2004, sec. 7.1).

The sweeps are short (5 frequencies over 1-5 rad/s, where the trunk servo follows its set
point within 2 %, so every point is usable by the package's own fit) to keep the tests fast.
"""

from __future__ import annotations

import argparse
import json
import math

import control as ct
import numpy as np
import pytest

from biped_zmp.cli.args_analysis import add_parsers
from biped_zmp.cli.args_design import add_design_parser
from biped_zmp.cli.main import load_registered, main
from biped_zmp.cli.registry import COMMANDS
from biped_zmp.design.frd import frd_response
from biped_zmp.design.uncertainty import uncertainty_cover
from biped_zmp.paper.equations import G_P_DEN
from biped_zmp.pipeline.frequency import identify_command, trunk_offset_range
from biped_zmp.sysid.frd_csv import read_frd_csv
from biped_zmp.sysid.linearize import OperatingPoint, linearize_prototype
from biped_zmp.sysid.nominal_fit import fit_nominal_model
from biped_zmp.sysid.sine_sweep import IdentificationResult

FREQUENCIES = tuple(np.logspace(0.0, math.log10(5.0), 5))
SWEEP = dict(frequencies=FREQUENCIES, settle_time_s=4.0, min_measure_time_s=4.0, max_workers=1)
CENTRE = 270.0


def _parser():
    parser = argparse.ArgumentParser(prog="biped-zmp")
    sub = parser.add_subparsers(dest="command", required=True)
    add_parsers(sub)
    add_design_parser(sub)
    return parser


def _run(argv) -> int:
    # What biped-zmp runs for the parsed command: its registered handler.
    args = _parser().parse_args(argv)
    return load_registered(COMMANDS[args.command].handler)(args)


@pytest.fixture(scope="module")
def centre_sweep(tmp_path_factory):
    """identify at the centre, two amplitudes, with --export-csv: (out, metrics, csv)."""
    out = tmp_path_factory.mktemp("identify") / "identify"
    csv_path = out.parent / "families.csv"
    metrics = identify_command(
        out, amplitudes=(20.0, 50.0), export_csv=csv_path, quiet=True, **SWEEP
    )
    return out, metrics, csv_path


@pytest.fixture(scope="module")
def design_of_export(centre_sweep, tmp_path_factory):
    """``biped-zmp design`` (defaults) on the exported file: (exit code, design.json)."""
    _, _, csv_path = centre_sweep
    out = tmp_path_factory.mktemp("design") / "design"
    code = _run(["design", "--frd", str(csv_path), "--out", str(out), "--no-figures", "--quiet"])
    doc = json.loads((out / "design.json").read_text()) if code == 0 else None
    return code, doc


def test_export_holds_the_families_exactly(centre_sweep):
    out, metrics, csv_path = centre_sweep
    res = IdentificationResult.load_npz(out / "identification.npz")
    data = read_frd_csv(csv_path)
    assert list(data) == [CENTRE] and list(data[CENTRE]) == [20.0, 50.0]
    assert metrics["families_csv"] == str(csv_path)
    for a in res.amplitudes:
        w0, g0 = frd_response(res.families[a])
        w1, g1 = frd_response(data[CENTRE][a])
        np.testing.assert_array_equal(w1, w0)
        # repr() of each double and the unwrapped phase in degrees: ~1e-15 relative
        np.testing.assert_allclose(g1, g0, rtol=1e-13, atol=0.0)


#: A sweep up to 30 rad/s, where the trunk servo saturates at some points (identify's fit
#: leaves them out and its CSV flags them).
SATURATING = dict(SWEEP, frequencies=tuple(np.logspace(0.0, math.log10(30.0), 5)))


@pytest.fixture(scope="module")
def saturating_round_trip(tmp_path_factory):
    """identify (with saturated points) -> CSV -> design, by default and with
    --include-left-out: (identification, identify's metrics, design.json, the other one,
    exit codes)."""
    root = tmp_path_factory.mktemp("roundtrip")
    csv_path = root / "families.csv"
    metrics = identify_command(
        root / "identify", amplitudes=(20.0, 50.0), export_csv=csv_path, quiet=True, **SATURATING
    )
    res = IdentificationResult.load_npz(root / "identify" / "identification.npz")
    docs, codes = [], []
    for extra in ([], ["--include-left-out"]):
        out = root / f"design{len(extra)}"
        argv = ["design", "--frd", str(csv_path), "--out", str(out), "--no-figures", "--quiet"]
        codes.append(_run(argv + extra))
        docs.append(json.loads((out / "design.json").read_text()))
    return res, metrics, docs[0], docs[1], codes


def test_identify_and_design_give_one_nominal_fit(saturating_round_trip):
    """identify -> CSV -> design: the same c3, c0 and zero as identify reports, to 1e-9
    (the CSV carries identify's per-point weights and its selection), on families where
    the selection matters: without it (--include-left-out) the fit moves."""
    res, metrics, doc, with_all, _ = saturating_round_trip
    saturated = np.abs(res.response_array("servo") - 1.0) > 0.02
    assert saturated.any() and not saturated.all()  # the selection has something to do
    p = doc["operating_points"]["270"]
    num = metrics["nominal_model"]["num"]
    assert p["nominal"]["c3"] == pytest.approx(num[0], rel=1e-9)
    assert p["nominal"]["c0"] == pytest.approx(-num[2], rel=1e-9)
    assert p["nominal"]["rhp_zero_rad_s"] == pytest.approx(metrics["rhp_zero_rad_s"], rel=1e-9)
    assert len(p["data"]["points_left_out_of_fit"]) == int(saturated.sum())
    # The counterfactual: every point fitted gives another c3.
    q = with_all["operating_points"]["270"]["nominal"]
    assert abs(q["c3"] / p["nominal"]["c3"] - 1.0) > 1e-3
    assert with_all["operating_points"]["270"]["data"]["points_left_out_of_fit"] == [
        [float(a), float(w)] for i, a in enumerate(res.amplitudes) for w in res.omega[saturated[i]]
    ]


def test_design_cover_is_the_package_cover_on_identify_fit(saturating_round_trip):
    """The cover of design is uncertainty_cover (order 4) of every measured point (the
    left-out ones too: they were measured) around identify's own fit."""
    res, _, doc, _, _ = saturating_round_trip
    p = doc["operating_points"]["270"]
    cover = uncertainty_cover(res.families, fit_nominal_model(res).model, order=4)
    w = np.logspace(-1, 2, 50)
    ours = ct.tf(p["cover"]["num"], p["cover"]["den"])
    np.testing.assert_allclose(
        np.abs(ct.frequency_response(ours, w).complex),
        np.abs(ct.frequency_response(cover.weight, w).complex),
        rtol=1e-6,
    )
    assert p["cover"]["bounds_all_points"] is True and p["cover"]["order"] == 4


def test_a_failed_check_is_listed_and_exits_3(saturating_round_trip):
    """A small-gain test that fails, or a cover set by a left-out point, is in warnings and
    failed_checks and the exit status is 3; a design that passes has neither."""
    _, _, doc, with_all, codes = saturating_round_trip
    for d, code in zip((doc, with_all), codes):
        p = d["operating_points"]["270"]
        failed = p["failed_checks"]
        expected = []
        if not p["small_gain"]["reduced"]["passes"]:
            expected.append("small-gain")
        assert all(f in p["warnings"] for f in failed)
        assert all(any(e in f for f in failed) for e in expected)
        assert code == (3 if failed else 0)


def test_design_of_unsaturated_families_exits_0(centre_sweep, design_of_export):
    """On families where every point is usable design agrees with identify to 1e-9 too."""
    _, metrics, _ = centre_sweep
    code, doc = design_of_export
    assert code == 0
    p = doc["operating_points"]["270"]["nominal"]
    assert p["c3"] == pytest.approx(metrics["nominal_model"]["num"][0], rel=1e-9)
    assert p["rhp_zero_rad_s"] == pytest.approx(metrics["rhp_zero_rad_s"], rel=1e-9)
    assert doc["operating_points"]["270"]["failed_checks"] == []


def test_operating_points_go_into_one_csv(tmp_path):
    """Two trunk positions, one amplitude: one CSV with both; the static gain at +150 motor
    rad against the prototype linearized there (an independent computation)."""
    out = tmp_path / "identify"
    metrics = identify_command(
        out, amplitudes=(20.0,), operating_points=(0.0, 150.0), quiet=True, **SWEEP
    )
    data = read_frd_csv(out / "families.csv")
    assert list(data) == [CENTRE, CENTRE + 150.0]
    assert (out / "points").is_dir() and (out / "points_+150").is_dir()
    by_offset = {p["trunk_offset_motor_rad"]: p for p in metrics["operating_points"]}
    assert set(by_offset) == {0.0, 150.0}
    for offset, p in by_offset.items():
        lin = linearize_prototype(OperatingPoint(50.0, CENTRE + offset)).minimal_trunk_to_zmp()
        dc = float(np.real(np.squeeze(ct.evalfr(lin, 0))))
        # The sine sweep sees the compliant trunk as the linearization does (1.8 % apart at
        # the centre in the full sweep, docs/identification.md): 5 %.
        assert p["dc_gain"] == pytest.approx(dc, rel=0.05)
        assert p["c0"] / G_P_DEN[-1] == pytest.approx(-p["dc_gain"], rel=1e-12)
    assert by_offset[150.0]["dc_gain"] / by_offset[0.0]["dc_gain"] < 0.9  # the SMART flattens
    # The CSV rows of +150 are that sweep's families.
    w, g = frd_response(data[CENTRE + 150.0][20.0])
    np.testing.assert_array_equal(w, np.array(FREQUENCIES))
    assert metrics["config"]["trunk_offsets_motor_rad"] == [0.0, 150.0]


@pytest.mark.parametrize(
    ("argv", "flag", "allowed"),
    [
        (["--operating-points", "0,250"], "--operating-points", "trunk offsets"),
        (["--operating-points", "0,x"], "--operating-points", "trunk offsets"),
        (["--operating-points", "50,50"], "--operating-points", "distinct"),
        (["--operating-points", "nan"], "--operating-points", "trunk offsets"),
        (["--export-csv", "/no/such/dir/f.csv"], "--export-csv", "existing directory"),
    ],
)
def test_bad_options_are_one_line_before_any_work(argv, flag, allowed, tmp_path, capsys):
    assert main(["identify", "--out", str(tmp_path / "o"), *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and flag in err and allowed in err
    assert not (tmp_path / "o").exists()


def test_offset_range_is_the_end_stops_less_the_sweep():
    lo, hi = trunk_offset_range((20.0, 100.0))
    lo20, hi20 = trunk_offset_range((20.0,))
    assert hi20 - hi == pytest.approx(80.0) and lo - lo20 == pytest.approx(80.0)
    assert lo < 0.0 < hi
