"""A sweep: PVFC and DCCL on Section VI's circle over plant/model inertia mismatch, on Dask workers.

python examples/sweep.py --duration 12 --workers 2 --out results.csv
"""

from __future__ import annotations

import argparse

import pvfc.sweep


def main() -> None:
    """The study below, on ``--workers`` Dask workers, its table printed."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=12.0, help="simulated seconds a case")
    parser.add_argument("--workers", type=int, default=0, help="Dask workers; 0 runs the cases here, in turn")
    parser.add_argument("--out", help="a .csv or .parquet table: a rerun skips the cases it holds")
    args = parser.parse_args()

    study = {  # what a sweep TOML file holds (sweeps/inertia_friction.toml is one), as a dict
        "scenario": "contour-speed",  # any `pvfc run` scenario
        "settings": {  # the same for every case
            "desired_speed": 2.0,
            "simulation.duration": args.duration,
            "simulation.settle": args.duration / 2,  # judged on the run's second half
        },
        "grid": {"plant.inertia_scale": [0.8, 1.0, 1.2]},  # plant / model, both links: one case each
    }
    table = pvfc.sweep.run(study, out=args.out, workers=args.workers, progress=False)  # a pandas DataFrame
    columns = [
        "setting.plant.inertia_scale",
        "pvfc_rms_contour_error",
        "dccl_rms_contour_error",
        "pvfc_mean_speed",
    ]
    print(table[columns].to_string(index=False))  # RMS ||q| − 1| [rad], mean contouring speed [rad/s]


if __name__ == "__main__":  # Dask's worker processes import this file again: they must not rerun the sweep
    main()
