"""The pipeline's writers: report.md from a metrics dictionary, and one experiment end to end
(``biped-zmp simulate``: runs, figures, claims, ``<name>_metrics.json``)."""

import json
import math

from biped_zmp.experiments import results as R
from biped_zmp.experiments.runs import run_experiment
from biped_zmp.pipeline.experiments import run_and_report
from biped_zmp.pipeline.reproduce import write_report_md

METRICS = {
    "claims": R.to_json(
        [
            R.Claim(
                id="E1.settling",
                claim="settles within 2 s",
                paper_words='"in approximately 2 s" (sec. 8.1)',
                paper_value="2 s",
                reading="",
                values=(R.Value("settling", 0.92, "s"),),
                evidence=(),
                verdict="pass",
                experiment="e1_load_steps",
                figures=("fig21_load_steps",),
                notes=("a | b",),
            )
        ]
    ),
    "frequency": {
        "linearize": {
            "calibration": {
                "inside_eq10_band_0p1_30": True,
                "max_deviation_over_weight": 0.31,
                "table": [{"omega_rad_s": 0.1}],
            }
        },
        "identify": {
            "nominal_fit": {"c2": {"fit": 7.58, "eq9": 7.1, "relative_difference": 0.068}}
        },
    },
    "reduction": {"table": "== eq15\n  error_bound: 0.1"},
    "timing_s": {"experiments": 12.5},
}


def test_report_md_cites_the_paper_and_reads_on_its_own(tmp_path):
    (tmp_path / "figures").mkdir()
    (tmp_path / "figures" / "fig21_load_steps.png").write_bytes(b"png")
    text = write_report_md(tmp_path, METRICS).read_text()
    assert (
        "| E1.settling | settles within 2 s (paper: 2 s) | settling 0.920 s | **pass** | Fig. 21 |"
        in text
    )
    assert "A | b." in text and "a / b" not in text  # the note is a reading, not a cell
    assert "(Caballero et al. 2004, sec. 7.1)" in text
    calibration = text.split("Calibration")[1].split("Identified")[0]
    assert "| largest \\|G/G_P - 1\\| / \\|W_G\\| [-] | 0.310 | \u2013 |" in calibration
    assert "table" not in calibration and "max_deviation_over_weight" not in calibration
    assert "| c2 | 7.580 | 7.100 | +6.8\u00a0% |" in text
    assert "![E1: load steps](figures/fig21_load_steps.png)" in text
    assert "| experiments | 12.5 |" in text
    for word in ("issue", "item "):
        assert word not in text.lower()


def test_run_and_report_writes_figures_and_metrics(tmp_path):
    path = tmp_path / "short.yaml"
    path.write_text(
        "name: short_push\nduration_s: 1.2\nopen_loop_counterpart: true\n"
        "disturbances:\n  foot_loads:\n"
        "    - {mass_kg: 1.0, position_m: 0.09, place_time_s: 0.5}\n"
    )
    lines = []
    summary = run_and_report(path, tmp_path / "out", progress=lines.append)
    written = tmp_path / "out" / "short_push_metrics.json"
    text = written.read_text()
    assert "NaN" not in text and json.loads(text)["figures"] == list(summary.figures)
    assert json.loads(text)["schema_version"] == summary.schema_version
    assert {p.rsplit(".", 1)[1] for p in summary.figures} == {"png", "svg"}
    assert any(str(written) in line for line in lines)
    # The runs are cached: the same result again, without simulating.
    again = run_experiment(path, tmp_path / "out")
    assert all(r.cached for r in again.runs.values())
    margin = again.metrics["short_push"].closed.margin
    assert math.isclose(margin, summary.cases["short_push"].closed.margin)
