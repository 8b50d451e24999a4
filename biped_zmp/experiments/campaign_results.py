"""A campaign's results file: JSON lines, a ``{"type": "campaign", ...}`` header then one
``{"type": "run", ...}`` line per finished run, appended and synced as each task returns, so
that a killed campaign resumes without losing or repeating runs
(``docs/faults_and_campaigns.md``).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from biped_zmp.util.jsonio import dumps

__all__ = ["RESULTS_FORMAT_VERSION", "read_results", "append_records", "run_record"]

#: ``"version"`` of the header line.
RESULTS_FORMAT_VERSION = 1


def read_results(results_path, *, repair: bool = False):
    """``(header, runs)`` of a results file; ``runs`` maps ``(scenario, sample_id)`` to the
    record (the first one if a key appears twice).  A last line without its newline (a run
    cut short) is ignored; with ``repair=True`` the file is truncated to its last complete
    line.  A missing file gives ``(None, {})``."""
    path = Path(results_path)
    if not path.exists():
        return None, {}
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if end < len(data) and repair:
        with open(path, "r+b") as fh:
            fh.truncate(end)
            fh.flush()
            os.fsync(fh.fileno())
    header, runs = None, {}
    for n, line in enumerate(data[:end].splitlines()):
        if not line.strip():
            continue
        try:
            rec = json.loads(line)
        except json.JSONDecodeError:
            raise ValueError(
                f"results file {str(path)!r}, line {n + 1}: not valid JSON "
                "(allowed range: one JSON object per line)"
            ) from None
        if rec.get("type") == "campaign":
            if header is None:
                header = rec
        elif rec.get("type") == "run":
            runs.setdefault((rec["scenario"], int(rec["sample_id"])), rec)
    return header, runs


def append_records(fh, records) -> None:
    """Append ``records`` to an open results file, one JSON line each, and sync it to disk."""
    for rec in records:
        fh.write(dumps(rec, sort_keys=True) + "\n")
    fh.flush()
    os.fsync(fh.fileno())


def run_record(scenario_name, sample, path, outcome, metrics, wall_s, error=None) -> dict:
    """A ``{"type": "run", ...}`` line of ``sample``'s run on ``path``: its factors, its
    outcome (a :class:`~biped_zmp.simulation.monitors.RunOutcome`), its metrics, the error
    where its set-up failed and its wall time [s]."""
    return {
        "type": "run",
        "scenario": scenario_name,
        "sample_id": int(sample.sample_id),
        "path": path,
        "factors": sample.factors,
        "outcome": outcome.to_dict(),
        "metrics": metrics,
        "error": error,
        "wall_s": round(float(wall_s), 3),
    }
