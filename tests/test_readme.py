"""The README's Python example runs as printed."""

import re
import runpy
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def test_the_python_example_runs(tmp_path, monkeypatch, capsys):
    text = README.read_text()
    block = re.search(r"## Using it from Python\n\n```python\n(.*?)```", text, re.S)
    assert block, "the README has no Python example under 'Using it from Python'"
    script = tmp_path / "example.py"
    script.write_text(block.group(1))
    monkeypatch.chdir(tmp_path)
    runpy.run_path(str(script), run_name="__main__")
    assert "ZMP at the end" in capsys.readouterr().out
    assert (tmp_path / "bode.png").stat().st_size > 0
