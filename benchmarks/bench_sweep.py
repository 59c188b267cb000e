"""Sweep throughput on Dask: cases per second with 1 and 2 workers, and the cost of 1000 cases.

The same sweep (16 two-task cases of 10 s, sampled at 1 kHz, PVFC's lossless fixed-rate loop)
runs serially in this process, then on a LocalCluster of 1 and of 2 worker processes; each
figure is the best of three. On a machine with two free cores the 2-worker throughput should be
about 1.8× or more the 1-worker one.

    python benchmarks/bench_sweep.py
"""

from __future__ import annotations

import time

import pvfc.sweep

CASES = {
    "scenario": "two-task",
    "settings": {"simulation.duration": 10.0, "simulation.mode": "sampled"},
    "grid": {"controller.energy": [15.0, 20.0, 25.0, 30.0], "controller.gamma": [0.05, 0.1, 0.15, 0.2]},
}


def throughput(workers: int, repeats: int = 3) -> tuple[float, float]:
    """Best and spread (max − min) of cases per second over ``repeats`` sweeps."""
    rates = []
    for _ in range(repeats):
        started = time.perf_counter()
        table = pvfc.sweep.run(CASES, workers=workers, progress=False)
        rates.append(len(table) / (time.perf_counter() - started))
        assert set(table["status"]) == {"ok"}
    return max(rates), max(rates) - min(rates)


def main() -> None:
    rows = {label: throughput(workers) for label, workers in (("serial, in-process", 0), ("1 worker", 1), ("2 workers", 2))}
    print(f"{'sweep of 16 two-task cases (10 s, sampled 1 kHz)':48s} {'cases/s':>8s} {'spread':>7s} {'1000 cases':>11s}")
    for label, (rate, spread) in rows.items():
        print(f"{label:48s} {rate:8.2f} {spread:7.2f} {1000 / rate / 60:8.1f} min")
    speedup = rows["2 workers"][0] / rows["1 worker"][0]
    print(f"2 workers / 1 worker: {speedup:.2f}× (the cluster's start-up is included in each sweep)")


if __name__ == "__main__":
    main()
