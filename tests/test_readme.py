"""The README's quick start runs as written, and its two commands are the ones CI runs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_every_python_block_runs_as_written_in_order(tmp_path, monkeypatch):
    """The README's python blocks, in one namespace, from a scratch folder: what a reader would paste."""
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    blocks = re.findall(r"```python\n(.*?)```", README, flags=re.S)
    assert len(blocks) >= 5
    for index, block in enumerate(blocks):
        exec(compile(block, f"README python block {index + 1}", "exec"), namespace)
    run = namespace["run"]
    gain, work = run.energy[-1] - run.energy[0], run.external_work[-1]
    assert abs(gain - work) < 1e-8 * run.energy.max()
    assert abs(namespace["tau_bar"][:2] @ [0.0, 1.0] + namespace["tau_bar"][2] * 2.0) < 1e-9
    assert abs(namespace["controller"].ledger.coupling) < 1e-9  # the fixed-rate loop made no energy
    assert (tmp_path / "compare.html").stat().st_size > 10_000


def test_ci_runs_the_readme_test_command():
    commands = re.findall(r"```bash\n(.*?)```", README, flags=re.S)[0].splitlines()
    test_command = commands[1].split("#")[0].strip()
    assert test_command == "python3 -m pytest"
    assert test_command in (ROOT / ".ci" / "run").read_text()
