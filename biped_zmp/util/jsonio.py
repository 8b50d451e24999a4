"""The package's one JSON encoding for metrics, run metadata and reports.

One rule for values JSON has no word for: NaN becomes ``null``; +-infinity become the
strings ``"inf"`` and ``"-inf"``; complex numbers become ``[real, imag]``; numpy scalars and
arrays become plain numbers and lists; paths become strings; dataclasses become dicts.
"""

import dataclasses
import json
import math
import os
from pathlib import Path

import numpy as np

__all__ = ["to_jsonable", "dumps", "write_json", "read_json"]


def to_jsonable(value):
    """``value`` in plain JSON types by the rule above."""
    if isinstance(value, dict):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        x = float(value)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return x
    if isinstance(value, (complex, np.complexfloating)):
        return [to_jsonable(value.real), to_jsonable(value.imag)]
    if isinstance(value, Path):
        return str(value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return to_jsonable(dataclasses.asdict(value))
    return value


def dumps(value, **kwargs) -> str:
    """``json.dumps`` of :func:`to_jsonable` (strict: no NaN literals in the output)."""
    return json.dumps(to_jsonable(value), allow_nan=False, **kwargs)


def write_json(path, value, *, indent: int = 2) -> Path:
    """Write ``value`` atomically (temporary file, then rename), so a reader never sees half."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(dumps(value, indent=indent) + "\n")
    os.replace(tmp, path)
    return path


def read_json(path):
    """The parsed content of a JSON file written by :func:`write_json`."""
    return json.loads(Path(path).read_text())
