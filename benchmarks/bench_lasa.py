"""The LASA experiment's targets (issue 26) and its wall times.

- the default ``pvfc run lasa`` (Angle on the SCARA: a fit, 7 closed loops, 3 pushed runs), wall
  time, three repeats: the median and the range (target ≤ 30 s for a user);
- ``pvfc sweep sweeps/lasa.toml`` over the 30 shapes with 2 workers (target ≤ 10 min), once (it
  is minutes long; ``--repeat 3`` for its spread), and the targets read off its table:
  shapes whose 7 closed loops reach the target (30/30; 1e-3 rad), the median over the shapes of
  closed-loop DTW / rollout DTW (≤ 1.10), the largest energy balance of any run (≤ 1e-9
  relative); and for each pushed controller the share of shapes where it still reaches the
  target and still draws the shape.

    OPENBLAS_NUM_THREADS=1 python benchmarks/bench_lasa.py [--table T.parquet] [--repeat N] [--out T.parquet]

``--table`` reads a sweep's table instead of running the sweep; ``--out`` keeps the sweep's table.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

os.environ.setdefault(
    "OPENBLAS_NUM_THREADS", "1"
)  # the EM is several times slower with threaded BLAS on few cores

import pandas as pd  # noqa: E402

from pvfc.experiments.lasa import lasa  # noqa: E402
from pvfc.sweep import run  # noqa: E402

SWEEP = Path(__file__).resolve().parents[1] / "sweeps" / "lasa.toml"


def spread(values: list[float]) -> str:
    return f"median {statistics.median(values):.1f} s (range {min(values):.1f}–{max(values):.1f} s, {len(values)} runs)"


def default_run(repeat: int) -> None:
    times = []
    for _ in range(repeat):
        started = time.perf_counter()
        lasa(progress=False)
        times.append(time.perf_counter() - started)
    print(f"pvfc run lasa (Angle, scara): {spread(times)}; target <= 30 s")


def sweep(repeat: int, keep: Path | None) -> pd.DataFrame:
    times, table = [], None
    for k in range(repeat):
        with tempfile.TemporaryDirectory() as folder:
            out = keep if keep is not None and k == repeat - 1 else Path(folder) / "lasa.parquet"
            if out.exists():
                out.unlink()  # a fresh table: every case runs and is timed
            started = time.perf_counter()
            table = run(SWEEP, out=out, workers=2, progress=False)
            times.append(time.perf_counter() - started)
    print(f"pvfc sweep sweeps/lasa.toml, 2 workers: {spread(times)}; target <= 600 s")
    assert table is not None
    return table


def targets(table: pd.DataFrame) -> None:
    ok = table[table["status"] == "ok"]
    print(f"cases: {len(table)}, ok: {len(ok)}")
    for _, row in table[table["status"] != "ok"].iterrows():
        print(f"  failed {row['setting.shape']}: {row['error']}")
    print(
        f"shapes whose 7 closed loops reach the target: {int(ok['closed_all_reached'].sum())}/{len(table)} (target 30/30)"
    )
    print(
        f"closed-loop DTW / rollout DTW, median over the shapes: {ok['dtw_ratio'].median():.3f} "
        f"(range {ok['dtw_ratio'].min():.3f}–{ok['dtw_ratio'].max():.3f}; target <= 1.10)"
    )
    worst = max(ok["energy_balance_relative"].max(), ok["pvfc_pushed_energy_balance_relative"].max())
    print(f"largest energy balance of any PVFC run, relative: {worst:.2e} (target <= 1e-9)")
    print(
        f"swept error area, median over the shapes of the 7 demos' mean [mm²]: rollout "
        f"{ok['rollout_swept_error_area'].median():.1f}, closed loop {ok['closed_swept_error_area'].median():.1f}"
    )
    for name in ("pvfc", "tracker", "dccl"):
        print(
            f"pushed {name:8s}: reaches the target in {int(ok[f'{name}_pushed_reached'].sum())}/{len(ok)} shapes, "
            f"draws the shape in {int(ok[f'{name}_pushed_draws_shape'].sum())}/{len(ok)}; deviation after the push "
            f"median {ok[f'{name}_pushed_deviation'].median():.2f} mm, DTW median {ok[f'{name}_pushed_dtw'].median():.0f} mm"
        )
    never = ok[ok["closed_all_reached"] < 1.0]
    for _, row in never.iterrows():
        print(
            f"  not reached: {row['setting.shape']}: {int(row['closed_reached'])}/7, final "
            f"{row['closed_final_distance_max']:.3g} mm (the field's own rollouts: {int(row['rollout_reached'])}/7)"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--table", type=Path, help="a sweep's results table to read instead of running the sweep"
    )
    parser.add_argument(
        "--repeat", type=int, default=1, help="sweep repeats (the default run is timed 3 times)"
    )
    parser.add_argument("--out", type=Path, help="keep the (last) sweep's table here (.parquet)")
    args = parser.parse_args()
    default_run(3)
    table = pd.read_parquet(args.table) if args.table else sweep(args.repeat, args.out)
    targets(table)


if __name__ == "__main__":
    main()
