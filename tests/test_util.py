"""The shared helpers: one-line validation errors, the JSON rule, the source fingerprint."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from biped_zmp.util import fingerprint, jsonio, validation


@pytest.mark.parametrize(
    "call, message",
    [
        (
            lambda: validation.check_number("FootLoad.mass_kg", -1.0, 0.0, 50.0, unit="kg"),
            "FootLoad.mass_kg = -1.0 is outside the allowed range: a finite number in [0, 50] kg",
        ),
        (lambda: validation.check_number("x", math.nan), "x = nan is outside the allowed range"),
        (lambda: validation.check_number("x", True), "x = True is outside"),
        (lambda: validation.check_number("x", "1"), "x = '1' is outside"),
        (lambda: validation.check_positive("period_s", 0.0), "a finite number > 0"),
        (lambda: validation.check_number("t", 2.0, 0.0, 1.0, hi_open=True), "in [0, 1)"),
        (lambda: validation.check_int("samples", 2.5, 1, 10), "an integer in [1, 10]"),
        (
            lambda: validation.check_choice("controller", "eq17", ("eq15", "eq16")),
            "one of 'eq15', 'eq16'",
        ),
    ],
)
def test_every_failure_is_one_line_naming_field_value_and_range(call, message):
    with pytest.raises(ValueError) as err:
        call()
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_accepted_values_come_back_as_plain_numbers():
    assert validation.check_number("x", np.float32(0.5), 0.0, 1.0) == 0.5
    assert type(validation.check_int("n", np.int64(3), 1, 5)) is int
    assert validation.check_non_negative("x", 0) == 0.0


def test_json_rule_nan_null_infinity_strings_complex_pairs():
    value = {
        "nan": math.nan,
        "inf": np.inf,
        "minus_inf": -math.inf,
        "pole": -1 + 2j,
        "array": np.array([1.0, np.nan]),
        "int": np.int64(4),
        "flag": np.bool_(True),
        "path": Path("/tmp/x"),
        3: (1, 2),
    }
    text = jsonio.dumps(value)
    assert json.loads(text) == {
        "nan": None,
        "inf": "inf",
        "minus_inf": "-inf",
        "pole": [-1.0, 2.0],
        "array": [1.0, None],
        "int": 4,
        "flag": True,
        "path": "/tmp/x",
        "3": [1, 2],
    }
    assert "NaN" not in text and "Infinity" not in text


def test_write_json_replaces_the_file_whole(tmp_path):
    path = jsonio.write_json(tmp_path / "sub" / "m.json", {"a": 1.5})
    assert jsonio.read_json(path) == {"a": 1.5}
    assert not list(path.parent.glob("*.tmp"))


def test_the_fingerprint_follows_imports_inside_functions_too(tmp_path, monkeypatch):
    pkg = tmp_path / "biped_zmp"
    (pkg / "a").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "a" / "__init__.py").write_text("")
    (pkg / "a" / "root.py").write_text("def f():\n    from biped_zmp.a import leaf\n")
    (pkg / "a" / "leaf.py").write_text("X = 1\n")
    (pkg / "a" / "other.py").write_text("Y = 1\n")
    monkeypatch.setattr(fingerprint, "PACKAGE_ROOT", pkg)
    assert fingerprint.imported_modules(["biped_zmp.a.root"]) == [
        "biped_zmp.a",
        "biped_zmp.a.leaf",
        "biped_zmp.a.root",
    ]
    before = fingerprint.source_fingerprint(["biped_zmp.a.root"])
    (pkg / "a" / "other.py").write_text("Y = 2\n")  # not imported: the key stays
    assert fingerprint.source_fingerprint(["biped_zmp.a.root"]) == before
    (pkg / "a" / "leaf.py").write_text("X = 2\n")
    assert fingerprint.source_fingerprint(["biped_zmp.a.root"]) != before
    with pytest.raises(ModuleNotFoundError, match="biped_zmp.a.missing"):
        fingerprint.imported_modules(["biped_zmp.a.missing"])
