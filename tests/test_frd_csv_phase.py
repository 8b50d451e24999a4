"""The phase column of the measured-FRD CSV: wrapped in either convention or unwrapped, read
alike; a phase that steps by more than a turn from its neighbouring frequency's is refused,
naming its line."""

import math

import control as ct
import numpy as np
import pytest
from numpy.testing import assert_allclose

from biped_zmp.design.frd import frd_response
from biped_zmp.sysid.frd_csv import CSV_COLUMNS, MAX_PHASE_STEP_DEG, read_frd_csv

OMEGA = np.logspace(-1, math.log10(30.0), 20)
HEADER = ",".join(CSV_COLUMNS)
#: A lag and a 0.3 s delay: the unwrapped phase falls to about -600 deg at 30 rad/s, by less
#: than 135 deg between neighbouring frequencies.
RESPONSE = np.asarray(ct.frequency_response(ct.tf([1.0], [1.0, 1.0]), OMEGA).complex).reshape(
    -1
) * np.exp(-0.3j * OMEGA)


def _write(tmp_path, phases_deg, name="f.csv"):
    rows = [
        f"p,1,{float(w)!r},{float(abs(r))!r},{float(ph)!r}"
        for w, r, ph in zip(OMEGA, RESPONSE, phases_deg)
    ]
    path = tmp_path / name
    path.write_text("\n".join([HEADER, *rows]) + "\n")
    return path


def _read(path):
    return frd_response(read_frd_csv(path)["p"][1.0])[1]


def test_wrapped_either_way_and_unwrapped_read_alike(tmp_path):
    wrapped = np.degrees(np.angle(RESPONSE))  # (-180, 180]
    unwrapped = np.degrees(np.unwrap(np.angle(RESPONSE)))
    assert unwrapped[-1] < -540  # the family goes past one and a half turns
    for name, phases in (
        ("wrapped", wrapped),
        ("positive", np.mod(wrapped, 360.0)),  # [0, 360)
        ("unwrapped", unwrapped),
    ):
        assert_allclose(_read(_write(tmp_path, phases, f"{name}.csv")), RESPONSE, rtol=1e-12)


@pytest.mark.parametrize("row", [0, 7, 19])
def test_an_outlying_phase_is_named_by_its_line(tmp_path, row):
    phases = np.degrees(np.unwrap(np.angle(RESPONSE)))
    phases[row] = 1e6
    path = _write(tmp_path, phases)
    with pytest.raises(ValueError) as info:
        read_frd_csv(path)
    message = str(info.value)
    line = row + 2  # after the header, counted from 1
    neighbour = line + 1 if row == 0 else line - 1
    assert "\n" not in message
    assert f"{path} line {line}, column phase_deg = 1000000.0" in message, message
    assert f"within {MAX_PHASE_STEP_DEG:g} deg" in message, message
    assert f"line {neighbour})" in message, message


def test_a_step_of_more_than_a_turn_in_an_unwrapped_family_is_refused(tmp_path):
    phases = np.degrees(np.unwrap(np.angle(RESPONSE)))
    phases[12:] -= 360.0  # the same responses, but the phase jumps a further turn
    step = phases[12] - phases[11]
    assert -MAX_PHASE_STEP_DEG - 180.0 < step < -MAX_PHASE_STEP_DEG
    with pytest.raises(ValueError, match=r"line (13|14), column phase_deg"):
        read_frd_csv(_write(tmp_path, phases))
