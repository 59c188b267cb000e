"""Every benchmark row now against the same row of an earlier version, measured in one session.

A row of a benchmark is a ratio (pvfc's call / the raw work it needs, both timed in the same
process), so it moves with pvfc's code, not with the machine. This driver runs each benchmark
script of the earlier version (its own scripts, on its own install) and of this checkout
alternately, ``--pairs`` times, so both see the same load, and prints each row's best ratio before
and now, the range over the pairs, and now / before (a row more than 5 % slower is marked).

The earlier version is a folder holding its installed package (``pip install --no-deps --target
DIR CHECKOUT``) and its checkout's ``benchmarks/`` folder::

    git worktree add /tmp/before COMMIT
    python -m pip install --no-deps --target /tmp/before-site /tmp/before
    python benchmarks/against_baseline.py --site /tmp/before-site --benchmarks /tmp/before/benchmarks \\
        bench_torque bench_step bench_task_space
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

from tqdm import tqdm

HERE = Path(__file__).resolve().parent
#: a report row of common.report: "name   1.23×  1.20–1.31"
ROW = re.compile(r"^(?P<name>.+?)\s+(?P<best>\d+(?:\.\d+)?)×\s+\S+\s*$")
SLOWER = 1.05  # a row this much slower than before is marked


def rows(output: str) -> dict[str, float]:
    """The ratio rows a benchmark printed, by name."""
    found = {}
    for line in output.splitlines():
        match = ROW.match(line.rstrip())
        if match:
            found[match["name"].strip()] = float(match["best"])
    return found


def run(script: Path, site: Path | None) -> dict[str, float]:
    """One run of a benchmark script, on the earlier install (``site``) or this checkout's (None)."""
    environment = dict(os.environ)
    if site is not None:
        environment["PYTHONPATH"] = str(site)  # found before this checkout's editable install
    done = subprocess.run(
        [sys.executable, str(script)], cwd=script.parent, env=environment, capture_output=True, text=True
    )
    if done.returncode != 0:
        raise SystemExit(f"{script} failed ({'earlier' if site else 'this'} install):\n{done.stderr[-2000:]}")
    return rows(done.stdout)


def compare(name: str, site: Path, earlier: Path, pairs: int) -> list[str]:
    """The table lines of one benchmark: each row shared by both versions, before and now."""
    before: dict[str, list[float]] = {}
    now: dict[str, list[float]] = {}
    for _ in tqdm(range(pairs), desc=name, leave=False):
        for row, value in run(earlier / f"{name}.py", site).items():
            before.setdefault(row, []).append(value)
        for row, value in run(HERE / f"{name}.py", None).items():
            now.setdefault(row, []).append(value)
    lines = []
    for row in [row for row in now if row in before]:
        b, n = before[row], now[row]
        change = min(n) / min(b)
        mark = "  SLOWER" if change > SLOWER else ""
        lines.append(
            f"{name}: {row}: before {min(b):.2f}× ({min(b):.2f}–{max(b):.2f}), now {min(n):.2f}× "
            f"({min(n):.2f}–{max(n):.2f}), now/before {change:.3f}{mark}"
        )
    for row in [row for row in now if row not in before]:
        lines.append(f"{name}: {row}: new row, now {min(now[row]):.2f}×")
    return lines


def main() -> None:
    """Parse the arguments and print the comparison of every benchmark named."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--site", type=Path, required=True, help="the earlier version's installed package folder"
    )
    parser.add_argument("--benchmarks", type=Path, required=True, help="the earlier version's benchmarks/")
    parser.add_argument("--pairs", type=int, default=3, help="alternating runs of each version")
    parser.add_argument("names", nargs="+", help="benchmark scripts, e.g. bench_torque")
    arguments = parser.parse_args()
    for name in arguments.names:
        for line in compare(name.removesuffix(".py"), arguments.site, arguments.benchmarks, arguments.pairs):
            print(line, flush=True)


if __name__ == "__main__":
    main()
