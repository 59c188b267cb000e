"""docs/realtime.md's Python runs as written, in order (tests/test_docs.py runs the other guides)."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.alone  # its last block drives a loopback robot process at 1 kHz
def test_the_pages_python_runs_in_order(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    page = ROOT / "docs" / "realtime.md"
    blocks = re.findall(r"```python\n(.*?)```", page.read_text(), flags=re.S)
    assert len(blocks) == 3
    for index, block in enumerate(blocks):
        exec(compile(block, f"realtime.md python block {index + 1}", "exec"), namespace)
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].startswith("completed True")
    assert abs(float(printed[1])) < 0.05  # on the circle
    assert printed[-1].startswith("completed")
