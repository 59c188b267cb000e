"""Running a sweep: one Dask task per case, rows written as cases complete, resumable, failures kept.

Each case runs :func:`run_case` on a worker: the scenario at the case's settings, its metrics (or
the error it raised) returned as one row. Rows go to a tidy table (Parquet or CSV, by the file's
suffix) rewritten atomically after every completed case, so a killed sweep keeps what it finished;
rerun with the same config, it skips the cases whose key is already in the table.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from ..errors import InvalidParameterError, MissingDependencyError, PVFCError
from ..files import atomic_path
from .config import Case, SweepConfig, read_sweep_config

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["SETTING_PREFIX", "read_table", "run", "run_case"]

#: setting columns are named ``setting.<dotted name>``, so a setting never collides with a metric
SETTING_PREFIX = "setting."
SUFFIXES = (".parquet", ".csv")


def run_case(config: SweepConfig, case: Case) -> dict[str, Any]:
    """One case's row: key, seed, status (``ok`` or ``failed``), error, wall time, settings, metrics.

    A case that raises is recorded with its error, never re-raised: the sweep goes on.
    """
    np.random.seed(case.seed % 2**32)  # noqa: NPY002 - seeds the legacy generator a user's field may draw from
    row: dict[str, Any] = {"key": case.key, "seed": case.seed}
    row.update({SETTING_PREFIX + name: _cell(value) for name, value in case.settings.items()})
    started = time.perf_counter()
    try:
        study = config.study
        metrics = study.run(study.complete(case.settings, config.scenario))
        row.update(status="ok", error="", **{name: float(value) for name, value in metrics.items()})
    except Exception as err:  # noqa: BLE001 - any failure of one case is that case's result
        row.update(status="failed", error=f"{type(err).__name__}: {err}")
    row["wall_time"] = time.perf_counter() - started
    return row


def _cell(value: Any) -> Any:
    """Scalars as they are; lists (per-joint settings, q) as JSON text, so every column has one type."""
    return json.dumps(value) if isinstance(value, list | tuple) else value


def run(
    config: str | Path | dict[str, Any] | SweepConfig,
    *,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
) -> pd.DataFrame:
    """Run every case of a sweep not already in ``out``; returns the whole table, one row per case.

    Args:
        config: a sweep file, its parsed table, or a :class:`SweepConfig`.
        out: the results table (``.parquet`` or ``.csv``); None keeps the rows in memory only.
        workers: 0 runs the cases here, one after another; otherwise a Dask ``LocalCluster`` of
            that many worker processes (default: one per core). Ignored with ``scheduler``.
        scheduler: the address of a running Dask scheduler (``tcp://host:port``) to use instead.
        progress: a progress bar of the cases done; None shows it only on a terminal.
    """
    import pandas as pd

    sweep = config if isinstance(config, SweepConfig) else read_sweep_config(config)
    path = None if out is None else _table_path(out)
    cases = sweep.cases()
    previous = read_table(path) if path is not None and path.exists() else pd.DataFrame()
    done = set(previous["key"]) if "key" in previous else set()
    pending = [case for case in cases if case.key not in done]
    rows = previous.to_dict("records")
    invocation = uuid.uuid4().hex[:12]
    bar = tqdm(
        total=len(cases),
        initial=len(cases) - len(pending),
        desc="sweep cases",
        unit="case",
        disable=None if progress is None else not progress,
    )
    try:
        for row in _rows(sweep, pending, workers, scheduler):
            row["run"] = invocation
            rows.append(row)
            if path is not None:
                _write(rows, path, [case.key for case in cases])
            bar.update()
    finally:
        bar.close()
    return _table(rows, [case.key for case in cases])


def _rows(
    sweep: SweepConfig, cases: list[Case], workers: int | None, scheduler: str | None
) -> Iterator[dict[str, Any]]:
    if not cases:
        return
    if scheduler is None and workers == 0:
        for case in cases:
            yield run_case(sweep, case)
        return
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise MissingDependencyError(
            'sweeps on Dask need the sweep extra: pip install "pvfc[sweep]"'
        ) from err
    if workers is not None and workers < 0:
        raise InvalidParameterError(f"workers = {workers}; expected 0 (here, serially) or more")
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as err:
            raise PVFCError(f"cannot reach the Dask scheduler at {scheduler!r}: {err}") from None
        cluster = None
    else:
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,  # the runs are pure Python and numpy: one per process
            processes=True,
            dashboard_address=None,
            host="127.0.0.1",
        )
        client = Client(cluster)
    try:
        futures = [
            client.submit(run_case, sweep, case, key=f"pvfc-case-{case.key}", pure=False) for case in cases
        ]
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _table_path(out: str | Path) -> Path:
    path = Path(out)
    if path.suffix not in SUFFIXES:
        raise InvalidParameterError(f"results table {str(path)!r}: expected a .parquet or .csv file name")
    return path


def _table(rows: list[dict[str, Any]], order: list[str]) -> pd.DataFrame:
    import pandas as pd

    table = pd.DataFrame(rows)
    if table.empty:
        return table
    rank = {key: index for index, key in enumerate(order)}
    table["_order"] = table["key"].map(lambda key: rank.get(key, len(rank)))
    return table.sort_values("_order", kind="stable").drop(columns="_order").reset_index(drop=True)


def _write(rows: list[dict[str, Any]], path: Path, order: list[str]) -> None:
    table = _table(rows, order)
    with atomic_path(path) as temporary:
        if path.suffix == ".parquet":
            table.to_parquet(temporary, index=False)
        else:
            table.to_csv(temporary, index=False)


def read_table(path: str | Path) -> pd.DataFrame:
    """A results table written by :func:`run`."""
    import pandas as pd

    path = _table_path(path)
    if path.suffix == ".parquet":
        return pd.read_parquet(path)
    table = pd.read_csv(path, dtype={"key": str, "status": str, "error": str, "run": str})
    table["error"] = table["error"].fillna("")  # CSV writes an empty message as nothing
    return table
