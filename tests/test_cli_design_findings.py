"""``biped-zmp design``'s failed checks name their cause: a reduced regulator that does not
stabilise the fitted plant is said to, with the full regulator's norm and the largest
deviation of the data from the fit, instead of an infinite norm at a NaN frequency."""

import json

import pytest

from biped_zmp.cli.design_command import EXAMPLE_DIR, EXIT_CHECK_FAILED
from biped_zmp.cli.main import main as cli_main


@pytest.mark.slow
def test_a_destabilising_reduction_is_named(tmp_path, capsys):
    # Order 2 (of the full design's 9) does not stabilise the example's fitted G_P.
    out = tmp_path / "design"
    argv = [
        "design",
        str(EXAMPLE_DIR / "measured.csv"),
        "--config",
        str(EXAMPLE_DIR / "design.yaml"),
        "--order",
        "2",
        "--no-figures",
        "--quiet",
        "--out",
        str(out),
    ]
    assert cli_main(argv) == EXIT_CHECK_FAILED
    err = capsys.readouterr().err.strip().splitlines()
    (point,) = json.loads((out / "design.json").read_text())["operating_points"].values()
    reduced, full = point["small_gain"]["reduced"], point["small_gain"]["full"]
    assert not reduced["nominal_stable"] and full["nominal_stable"]
    assert len(err) == len(point["failed_checks"]) == 1, err
    line = err[0]
    assert "the order-2 reduced regulator does not stabilise the fitted G_P" in line, line
    assert f"||W_G T|| = {full['peak']:.4g}" in line, line
    assert f"largest deviation from the fit, {point['cover']['largest_deviation']:.3g}" in line
    assert "nan" not in line and "inf" not in line, line
