"""The README's quick start runs as written, and its two commands are the ones CI runs."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def test_quick_start_runs(capsys):
    quick_start = re.findall(r"```python\n(.*?)```", README, flags=re.S)[0]
    namespace: dict = {}
    exec(compile(quick_start, "README quick start", "exec"), namespace)
    run = namespace["run"]
    gain, work = run.energy[-1] - run.energy[0], run.external_work[-1]
    assert abs(gain - work) < 1e-8 * run.energy.max()
    assert abs(namespace["tau_bar"][:2] @ [0.0, 1.0] + namespace["tau_bar"][2] * 2.0) < 1e-9


def test_ci_runs_the_readme_test_command():
    commands = re.findall(r"```bash\n(.*?)```", README, flags=re.S)[0].splitlines()
    test_command = commands[1].split("#")[0].strip()
    assert test_command == "python3 -m pytest"
    assert test_command in (ROOT / ".ci" / "run").read_text()
