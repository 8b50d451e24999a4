"""The kernel-against-diagram cross-check of a reproduction: typed rows (one metric of one
case, computed on the compiled kernel and on the Drake diagram, with the tolerance it is
held to), their table, and the line that heads a report when one is outside its tolerance.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from biped_zmp.report.report_tables import DASH, Table, fmt

__all__ = [
    "BackendCheckRow",
    "rows_from_metrics",
    "backend_check_table",
    "backend_check_failures",
    "backend_check_headline",
]


@dataclass(frozen=True)
class BackendCheckRow:
    """One metric of one case on both backends; ``passed``: inside ``[low, high]``."""

    experiment: str
    case: str
    loop: str
    metric: str
    kernel: float | None
    drake: float | None
    low: float | None
    high: float | None
    tolerance: str
    passed: bool

    @property
    def difference(self) -> float | None:
        if self.kernel is None or self.drake is None:
            return None
        return self.kernel - self.drake

    def to_dict(self) -> dict:
        return dict(asdict(self), difference=self.difference)


def rows_from_metrics(metrics: dict) -> list[BackendCheckRow]:
    """The rows of ``metrics["backend_check"]["rows"]`` (the JSON edge) as typed rows."""
    check = (metrics or {}).get("backend_check") or {}
    fields = BackendCheckRow.__dataclass_fields__
    return [
        BackendCheckRow(**{k: v for k, v in row.items() if k in fields})
        for row in check.get("rows") or []
        if isinstance(row, dict)
    ]


def backend_check_failures(metrics: dict) -> list[BackendCheckRow]:
    """The rows outside their tolerance: failed claims of the package itself."""
    return [r for r in rows_from_metrics(metrics) if not r.passed]


def backend_check_headline(metrics: dict) -> str:
    """One sentence for the top of a report when a cross-check failed, else ``""``."""
    bad = backend_check_failures(metrics)
    if not bad:
        return ""
    cases = ", ".join(f"{r.experiment}/{r.case} {r.metric}" for r in bad)
    return (
        f"Failed claim of the package: the compiled kernel does not reproduce the Drake "
        f"diagram within tolerance on {len(bad)} cross-check{'s' if len(bad) != 1 else ''} "
        f"({cases}); the kernel's figures and verdicts are not backed by the diagram there."
    )


def backend_check_table(metrics: dict) -> Table | None:
    """Case, metric, kernel, Drake, difference, tolerance and verdict of each cross-check."""
    rows = rows_from_metrics(metrics)
    if not rows:
        return None
    check = metrics.get("backend_check") or {}
    return Table(
        "The kernel against the Drake diagram (one case per experiment)",
        ["case", "metric", "kernel", "Drake", "difference", "tolerance", "verdict"],
        [
            [
                f"{r.experiment}/{r.case} ({r.loop})",
                r.metric,
                fmt(r.kernel, 4),
                fmt(r.drake, 4),
                DASH if r.difference is None else fmt(r.difference, 3),
                r.tolerance,
                "pass" if r.passed else "fail",
            ]
            for r in rows
        ],
        anchor="backend-check",
        note=(
            f"The experiments ran on the {check.get('backend', 'kernel')}; each experiment's "
            "case above also ran on the Drake diagram (the reference). A row outside its "
            "tolerance is a failed claim of the package."
        ),
        numeric={2, 3, 4},
    )
