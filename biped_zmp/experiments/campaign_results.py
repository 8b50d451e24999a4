"""A campaign's results file: JSON lines, a ``{"type": "campaign", ...}`` header then one
``{"type": "run", ...}`` line per finished run, appended and synced as each task returns, so
that a killed campaign resumes without losing or repeating runs
(``docs/faults_and_campaigns.md``).  A line is :func:`record_line` of its record, which a
worker may encode itself (:func:`append_lines` writes its lines as they are).
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from biped_zmp.util.jsonio import dumps

__all__ = [
    "RESULTS_FORMAT_VERSION",
    "read_results",
    "append_records",
    "append_lines",
    "record_line",
    "jsonable_line",
    "run_record",
]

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


def record_line(record) -> str:
    """The results file's line of ``record`` (without its newline): sorted keys, NaN as null
    and infinities as strings (:func:`biped_zmp.util.jsonio.dumps`)."""
    return dumps(record, sort_keys=True)


def jsonable_line(record) -> str:
    """:func:`record_line` of a record already in plain JSON types
    (:func:`biped_zmp.util.jsonio.to_jsonable`'s output, which that function leaves as it
    is): the encoding alone, without a second pass over the record."""
    return json.dumps(record, sort_keys=True, allow_nan=False)


def append_records(fh, records) -> None:
    """Append ``records`` to an open results file, one JSON line each, and sync it to disk."""
    append_lines(fh, [record_line(rec) for rec in records])


def append_lines(fh, lines) -> None:
    """Append the :func:`record_line` texts ``lines`` to an open results file and sync it to
    disk (a writer killed meanwhile leaves at most its last line cut, which
    :func:`read_results` drops)."""
    if lines:
        fh.write("".join(line + "\n" for line in lines))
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
