"""The measured-FRD CSV format: round trip, a hand-written file, and every malformed input."""

import math

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from biped_zmp.design.frd import frd_response, make_frd
from biped_zmp.sysid.frd_csv import (
    CSV_COLUMNS,
    identification_to_csv,
    identifications_to_csv,
    read_frd_csv,
    saturated_points_note,
    write_frd_csv,
)
from biped_zmp.sysid.linearize import linearize_prototype
from biped_zmp.sysid.sine_sweep import IdentificationResult

OMEGA = np.logspace(-1, math.log10(30.0), 20)
W = [float(w) for w in OMEGA]  # plain floats: their repr is the CSV text
HEADER = ",".join(CSV_COLUMNS)


@pytest.fixture(scope="module")
def linearized_families():
    """Three amplitude families from the linearized prototype with small amplitude-dependent
    gain and delay changes (a cheap stand-in for the sine sweep)."""
    g = linearize_prototype().trunk_to_zmp
    r = np.asarray(ct.frequency_response(g, OMEGA).complex).reshape(-1)
    return {
        a: make_frd(r * (1 - 0.04 * (a / 50 - 1)) * np.exp(-1j * OMEGA * 0.002 * a / 50), OMEGA)
        for a in (20.0, 50.0, 100.0)
    }


def _assert_same_families(a: dict, b: dict, rtol=1e-12):
    assert list(a) == list(b)
    for amp in a:
        wa, ra = frd_response(a[amp])
        wb, rb = frd_response(b[amp])
        assert_array_equal(wa, wb)
        assert_allclose(rb, ra, rtol=rtol, atol=0)


def test_round_trip_is_identical(linearized_families, tmp_path):
    path = write_frd_csv(
        tmp_path / "f.csv",
        {270.0: linearized_families, "end": linearized_families},
        comments=["two operating points"],
    )
    back = read_frd_csv(path)
    assert list(back) == [270.0, "end"]
    for point in back:
        _assert_same_families(linearized_families, back[point])
    text = path.read_text().splitlines()
    assert text[0] == "# two operating points" and text[1] == HEADER
    assert not (tmp_path / "f.csv.tmp").exists()


def test_wrapped_and_unwrapped_phase_read_alike(tmp_path):
    rows_wrapped, rows_unwrapped = [], []
    response = np.exp(-1j * OMEGA * 0.5) * (1 + OMEGA)  # phase down to -15 rad
    for w, r in zip(W, response):
        rows_wrapped.append(f"p,1,{w!r},{float(abs(r))!r},{math.degrees(np.angle(r))!r}")
        rows_unwrapped.append(f"p,1,{w!r},{float(abs(r))!r},{-math.degrees(0.5 * w)!r}")
    (tmp_path / "a.csv").write_text("\n".join([HEADER] + rows_wrapped) + "\n")
    (tmp_path / "b.csv").write_text("\n".join([HEADER] + rows_unwrapped) + "\n")
    a = read_frd_csv(tmp_path / "a.csv")["p"][1.0]
    b = read_frd_csv(tmp_path / "b.csv")["p"][1.0]
    assert_allclose(frd_response(a)[1], response, rtol=1e-12)
    assert_allclose(frd_response(b)[1], response, rtol=1e-12)


def test_any_column_order_comments_blank_lines_and_row_order(tmp_path):
    rows = [
        f"{m!r},{w!r},7,{ph!r},{a!r}"
        for a in (2.0, 1.0)
        for w, m, ph in zip(
            W[::-1], np.linspace(1, 2, len(W)).tolist(), np.linspace(0, -90, len(W)).tolist()
        )
    ]
    text = (
        "# a comment\n\n  # indented comment\n"
        "magnitude,frequency_rad_s,operating_point,phase_deg,amplitude\n" + "\n".join(rows)
    )
    (tmp_path / "c.csv").write_text(text)
    data = read_frd_csv(tmp_path / "c.csv")
    assert list(data) == [7.0] and list(data[7.0]) == [1.0, 2.0]  # amplitudes sorted
    w, r = frd_response(data[7.0][1.0])
    assert_array_equal(w, OMEGA)  # sorted increasing
    assert abs(r[-1]) == pytest.approx(1.0) and abs(r[0]) == pytest.approx(2.0)


def test_identification_result_to_csv(linearized_families, tmp_path):
    g = np.array([frd_response(f)[1] for f in linearized_families.values()])
    result = IdentificationResult.from_arrays(
        OMEGA,
        (20.0, 50.0, 100.0),
        g,
        g,
        np.ones_like(g),
        np.ones(g.shape),
        np.zeros(g.shape),
        np.zeros(g.shape),
    )
    path = identification_to_csv(result, tmp_path / "id.csv")
    back = read_frd_csv(path)
    assert list(back) == [270.0]
    _assert_same_families(result.families, back[270.0])
    assert path.read_text().startswith("# simulated sine-sweep identification")


# ------------------------------------------------------------------------ bad input
def _rows(n=6, point="270", amplitude="20", magnitude=None):
    return [f"{point},{amplitude},{w!r},{(magnitude or 1e-4)!r},170.0" for w in W[:n]]


def _file(tmp_path, lines, name="bad.csv"):
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n")
    return path


#: case -> (file lines, expected line number, expected column/words in the message)
BAD_FILES = {
    "missing column": ([",".join(CSV_COLUMNS[:-1])] + _rows(), 1, ["header", "missing phase_deg"]),
    "extra column": ([HEADER + ",coherence"] + _rows(), 1, ["header", "extra coherence"]),
    "repeated column": ([HEADER + ",magnitude"] + _rows(), 1, ["header", "repeated magnitude"]),
    "missing cell": ([HEADER] + _rows()[:2] + ["270,20,1.5,1e-4"], 4, ["column phase_deg"]),
    "extra cell": ([HEADER] + _rows()[:1] + ["270,20,1.5,1e-4,3,4"], 3, ["column (extra)"]),
    "non-numeric": ([HEADER] + _rows()[:3] + ["270,20,1.5,abc,3"], 5, ["column magnitude"]),
    "nan": ([HEADER] + ["270,20,nan,1e-4,3"] + _rows(), 2, ["column frequency_rad_s"]),
    "inf": ([HEADER] + _rows()[:1] + ["270,20,2.5,1e-4,inf"], 3, ["column phase_deg"]),
    "zero magnitude": ([HEADER] + _rows()[:2] + ["270,20,1.5,0,3"], 4, ["column magnitude"]),
    "negative magnitude": ([HEADER] + ["270,20,1.5,-1e-4,3"], 2, ["column magnitude"]),
    "negative amplitude": ([HEADER] + ["270,-20,1.5,1e-4,3"], 2, ["column amplitude"]),
    "duplicated frequency": (
        [HEADER] + _rows() + [_rows()[2]],
        8,
        ["column frequency_rad_s", "line 4"],
    ),
    "four frequencies": ([HEADER] + _rows(4), 5, ["column frequency_rad_s", "4 frequencies"]),
    "single frequency": (
        [HEADER] + _rows(6) + _rows(1, amplitude="50"),
        8,
        ["column frequency_rad_s", "a single frequency", "amplitude 50"],
    ),
    "point without data": (
        [HEADER] + _rows() + ["end,,,,"],
        8,
        ["column amplitude", "'end' has no"],
    ),
    "empty operating point": ([HEADER] + [",20,1.5,1e-4,3"], 2, ["column operating_point"]),
    "infinite operating point": ([HEADER] + ["inf,20,1.5,1e-4,3"], 2, ["column operating_point"]),
    "different grids": (
        [HEADER] + _rows(6) + [r.replace(",20,", ",50,", 1) for r in _rows(7)],
        14,
        ["column frequency_rad_s", "one grid"],
    ),
    "header only": ([HEADER, "# nothing else"], 2, ["no data"]),
    "empty file": (["# only a comment"], 1, ["header", "an empty file"]),
}


@pytest.mark.parametrize("case", list(BAD_FILES))
def test_bad_file_is_one_line_naming_file_line_column(case, tmp_path):
    lines, line_number, words = BAD_FILES[case]
    path = _file(tmp_path, lines)
    with pytest.raises(ValueError) as info:
        read_frd_csv(path)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message and f"line {line_number}" in message, message
    assert "is outside the allowed range" in message, message
    for word in words:
        assert word in message, message


def test_missing_file(tmp_path):
    with pytest.raises(ValueError, match="nope.csv. does not exist"):
        read_frd_csv(tmp_path / "nope.csv")


def test_writer_refuses_empty_input(tmp_path):
    with pytest.raises(ValueError, match="at least one operating point"):
        write_frd_csv(tmp_path / "x.csv", {})
    with pytest.raises(ValueError, match="at least one family"):
        write_frd_csv(tmp_path / "x.csv", {270.0: {}})
    assert not (tmp_path / "x.csv").exists()


def test_several_operating_points_and_the_saturated_points_note(tmp_path):
    """Two identifications in one file; the points whose servo missed by more than 2 % are
    named in a comment (the CSV has no quality column) and the reader skips it."""
    w = np.array(W[:6])
    g = np.tile(-1e-4 * np.exp(-1j * w * 0.05), (2, 1))
    servo = np.ones((2, w.size), complex)
    servo[1, 4:] = 1.03  # 3 % off at the two highest frequencies of the larger amplitude
    servo[0, 5] = 1.0 + 0.019j  # 1.9 %: inside
    ones = np.ones((2, w.size))

    def result(scale):
        return IdentificationResult.from_arrays(
            w, (20.0, 50.0), scale * g, scale * g, servo, ones, 0 * ones, 0 * ones
        )

    path = identifications_to_csv({270.0: result(1.0), 370.0: result(0.8)}, tmp_path / "two.csv")
    data = read_frd_csv(path)
    assert list(data) == [270.0, 370.0]
    assert_allclose(frd_response(data[370.0][50.0])[1], 0.8 * g[1], rtol=1e-13)
    note = saturated_points_note(result(1.0), 270.0)
    assert "2 of 12 points" in note and f"A = 50 at {w[4]:.4g}, {w[5]:.4g} rad/s" in note
    assert "A = 20" not in note and f"every amplitude follows up to {w[3]:.4g} rad/s" in note
    comments = [line for line in path.read_text().splitlines() if line.startswith("#")]
    assert sum("operating point 270: the trunk servo missed" in c for c in comments) == 1
    assert sum("operating point 370: the trunk servo missed" in c for c in comments) == 1
    clean = IdentificationResult.from_arrays(
        w, (20.0,), g[:1], g[:1], 1 + 0 * servo[:1], ones[:1], 0 * ones[:1], 0 * ones[:1]
    )
    assert saturated_points_note(clean, 270.0) == ""
