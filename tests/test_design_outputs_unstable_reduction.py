"""A reduced regulator that does not stabilise the fitted plant: ``design.json``,
``design.md`` and the progress line state that cause, the words the CLI prints on stderr,
instead of an infinite norm at a NaN frequency."""

import json

import pytest

from biped_zmp.cli.design_command import EXAMPLE_DIR, EXIT_CHECK_FAILED
from biped_zmp.cli.main import main as cli_main


@pytest.mark.slow
def test_outputs_name_a_destabilising_reduction(tmp_path, capsys):
    # Order 2 (of the full design's 9) does not stabilise the example's fitted G_P.
    out = tmp_path / "design"
    argv = ["design", str(EXAMPLE_DIR / "measured.csv"), "--config",
            str(EXAMPLE_DIR / "design.yaml"), "--order", "2", "--no-figures", "--out", str(out)]  # fmt: skip
    assert cli_main(argv) == EXIT_CHECK_FAILED
    captured = capsys.readouterr()
    (point,) = json.loads((out / "design.json").read_text())["operating_points"].values()
    assert not point["small_gain"]["reduced"]["nominal_stable"]
    (finding,) = point["failed_checks"]
    # The JSON's finding is the line the CLI printed, word for word.
    (line,) = captured.err.strip().splitlines()
    assert line.endswith(finding), (line, finding)
    assert "the order-2 reduced regulator does not stabilise the fitted G_P" in finding
    markdown = (out / "design.md").read_text()
    progress = [s for s in captured.out.splitlines() if "gamma =" in s]
    assert len(progress) == 1
    for text in [finding, " ".join(point["warnings"]), markdown, progress[0]]:
        assert "does not stabilise the fitted G_P" in text, text
        assert "nan" not in text and "inf at" not in text and "= inf" not in text, text
