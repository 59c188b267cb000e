"""Sweep throughput on Dask: cases per second serially, on 1 and on 2 workers, and the cost of 1000 cases.

The same sweep (32 two-task cases of 10 s, sampled at 1 kHz, PVFC's lossless fixed-rate loop)
runs serially in this process, then on a LocalCluster of 1 and of 2 worker processes started once
beforehand (so the cluster's start-up, about 2 s, is not counted); each figure is the best of
three, with the spread. With two free cores the 2-worker throughput should be about 1.8× the
1-worker one; on a shared machine it is less. Last, the cost of one rewrite of a results table of
1 000 and 10 000 rows (marked, atomic), the reason the table is rewritten at most once a second.

    python benchmarks/bench_sweep.py
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd
from dask.distributed import LocalCluster

import pvfc.sweep

CASES = {
    "scenario": "two-task",
    "settings": {"simulation.duration": 10.0, "simulation.mode": "sampled"},
    "grid": {
        "controller.energy": [15.0, 20.0, 25.0, 30.0],
        "controller.gamma": [0.05, 0.1, 0.15, 0.2],
        "controller.flywheel_inertia": [1.0, 2.0],
    },
}


def throughput(repeats: int = 3, **where: object) -> tuple[float, float]:
    """Best and spread (max − min) of cases per second over ``repeats`` sweeps."""
    rates = []
    for _ in range(repeats):
        started = time.perf_counter()
        table = pvfc.sweep.run(CASES, progress=False, **where)  # type: ignore[arg-type]
        rates.append(len(table) / (time.perf_counter() - started))
        assert set(table["status"]) == {"ok"}
    return max(rates), max(rates) - min(rates)


def table_rewrite(rows: int, suffix: str) -> float:
    """Seconds for one atomic, marked rewrite of a results table of ``rows`` rows (best of three)."""
    rng = np.random.default_rng(0)
    table = pd.DataFrame(
        {
            "key": [f"{i:016x}" for i in range(rows)],
            "status": "ok",
            "error": "",
            **{f"setting.s{j}": rng.uniform(size=rows) for j in range(4)},
            **{f"metric_{j}": rng.uniform(size=rows) for j in range(20)},
        }
    )
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / f"t{suffix}"
        times = []
        for _ in range(3):
            started = time.perf_counter()
            pvfc.sweep.write_table(table, path, "contour-speed")
            times.append(time.perf_counter() - started)
    return min(times)


def main() -> None:
    rows = {"serial, in-process": throughput(workers=0)}
    for workers in (1, 2):
        with LocalCluster(
            n_workers=workers, threads_per_worker=1, dashboard_address=None, host="127.0.0.1"
        ) as cluster:
            rows[f"{workers} worker{'s' if workers > 1 else ''}"] = throughput(
                scheduler=cluster.scheduler_address
            )
    print(
        f"{'32 two-task cases (10 s, sampled 1 kHz)':40s} {'cases/s':>8s} {'spread':>7s} {'1000 cases':>11s}"
    )
    for label, (rate, spread) in rows.items():
        print(f"{label:40s} {rate:8.2f} {spread:7.2f} {1000 / rate / 60:8.1f} min")
    print(f"2 workers / 1 worker: {rows['2 workers'][0] / rows['1 worker'][0]:.2f}×")
    for size in (1000, 10000):
        for suffix in (".parquet", ".csv"):
            print(f"one rewrite of a {size}-row {suffix} table: {1e3 * table_rewrite(size, suffix):.1f} ms")


if __name__ == "__main__":
    main()
