"""The kernel-against-diagram cross-check of a reproduction: its tolerance rule, its typed
rows and the headline a failed row puts at the top of the report."""

from types import SimpleNamespace

import numpy as np

from biped_zmp.experiments import results as R
from biped_zmp.pipeline import backend_check as pb
from biped_zmp.report import backend_check as rb
from biped_zmp.report.markdown_report import write_report_md

CASE = SimpleNamespace(name="m1_front", log_period_s=0.0009)
LOG = SimpleNamespace(t=np.linspace(0.0, 1.0, 11), signals={})


def _rows(margin_kernel, margin_drake=0.5):
    log = {"zmp": np.zeros((1, 11))}
    return pb._rows(
        "e1_load_steps",
        CASE,
        R.LoopMetrics(margin=margin_kernel),
        R.LoopMetrics(margin=margin_drake, zmp_reference=0.0),
        _Log(LOG.t, log),
    )


class _Log:
    def __init__(self, t, signals):
        self.t, self._s = t, signals

    def __getitem__(self, name):
        return self._s[name]


def test_margin_within_its_tolerance_passes_and_outside_fails():
    (inside,) = _rows(0.5 * (1 + 0.5 * pb.MARGIN_RELATIVE_TOLERANCE))
    (outside,) = _rows(0.5 * (1 + 2 * pb.MARGIN_RELATIVE_TOLERANCE))
    assert inside.passed and not outside.passed
    assert outside.low < 0.5 < outside.high


def test_a_failed_row_heads_the_report(tmp_path):
    rows = _rows(0.5) + _rows(0.6)
    metrics = {
        "claims": [],
        "backend_check": {"backend": "kernel", "rows": [r.to_dict() for r in rows]},
    }
    assert [r.passed for r in rb.rows_from_metrics(metrics)] == [True, False]
    headline = rb.backend_check_headline(metrics)
    assert (
        headline.startswith("Failed claim of the package") and "e1_load_steps/m1_front" in headline
    )
    table = rb.backend_check_table(metrics)
    assert table.columns[:6] == ["case", "metric", "kernel", "Drake", "difference", "tolerance"]
    text = write_report_md(tmp_path, metrics).read_text()
    assert text.index("Failed claim of the package") < text.index("## Claims of the paper")
    # All inside: no headline.
    metrics["backend_check"]["rows"] = [rows[0].to_dict()]
    assert rb.backend_check_headline(metrics) == ""
