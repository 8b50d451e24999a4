"""docs/tutorial.ipynb runs top to bottom (nbclient, a fresh ipykernel) without an error."""

import os
import time
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "docs" / "tutorial.ipynb"

nbformat = pytest.importorskip(
    "nbformat", reason="nbformat is not installed (pip install nbclient nbformat ipykernel)"
)
nbclient = pytest.importorskip(
    "nbclient", reason="nbclient is not installed (pip install nbclient nbformat ipykernel)"
)


def test_notebook_is_stored_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbformat.validate(nb)
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert len(code) >= 7
    assert all(not c.outputs and c.execution_count is None for c in code)


def test_tutorial_runs_top_to_bottom(tmp_path):
    pytest.importorskip("ipykernel", reason="ipykernel is not installed (pip install ipykernel)")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    env_backend = os.environ.get("MPLBACKEND")
    os.environ["MPLBACKEND"] = "Agg"  # the kernel inherits it: no display needed
    t0 = time.perf_counter()
    try:
        client = nbclient.NotebookClient(
            nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
        )
        client.execute()
    finally:
        if env_backend is None:
            os.environ.pop("MPLBACKEND", None)
        else:
            os.environ["MPLBACKEND"] = env_backend
    wall = time.perf_counter() - t0
    text = "\n".join(
        o.get("text", "")
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.outputs
        if o.get("output_type") == "stream"
    )
    assert "biped_plant" in text and "zmp_hinf_controller" in text
    assert "run: completed" in text
    assert "closed loop stable: True" in text
    assert "20 runs of e1_load_steps:m1_front" in text
    print(f"tutorial: {wall:.0f} s")
