"""Running a sweep: one Dask task per case, rows written as cases complete, resumable, failures kept.

Each case runs [`run_case`][pvfc.sweep.run_case] on a worker: the scenario at the case's settings, its metrics
(or the error it raised) returned as one row. Rows go to a results table
([`pvfc.sweep.table`][pvfc.sweep.table]: marked, locked, rewritten atomically at most once a second and at the
end), so a killed sweep keeps what it finished; rerun with the same config, it skips the cases whose key is
already in the table (and reruns the failed ones with ``retry_failed``).

Dask faults: a case whose worker dies is rescheduled by Dask on another worker, up to
``distributed.scheduler.allowed-failures`` times (3 by default); after that it is recorded as
failed with ``error = "worker died: ..."``. With no live worker for ``worker_timeout`` seconds, or
with the scheduler lost, the sweep stops with a [`SweepError`][pvfc.errors.SweepError]; the rows already
finished are in the table, and a rerun resumes from them.

A case that would run on for hours (an adaptive integrator at an extreme setting) would hold its
worker as long: with ``case_time_limit`` its simulations stop once they have taken that much wall
time ([`pvfc.time_limit`][pvfc.time_limit]), and the case is recorded as failed with a
``TimeLimitError``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import os
import signal
import threading
import time
import uuid
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm import tqdm

from ..errors import InvalidParameterError, MissingDependencyError, SweepError
from ..time_limit import time_limit
from .config import Case, SweepConfig, check_case_time_limit, check_worker_timeout, read_sweep_config
from .table import SUFFIXES, lock_table, read_table, table_path, write_table

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["SETTING_PREFIX", "SUFFIXES", "max_workers", "read_table", "run", "run_case"]

#: setting columns are named ``setting.<dotted name>``, so a setting never collides with a metric
SETTING_PREFIX = "setting."
#: the shortest time between two rewrites of the table while rows come in [s]; a table slow to write
#: (a 10 000-row CSV takes about 0.6 s) waits ten times its last write, so writing stays under 10 %
WRITE_INTERVAL = 1.0
#: how often the Dask loop looks at the scheduler and its workers [s]
POLL = 0.5
#: the longest a finished case's row may take to fetch; longer, and its worker is taken as lost [s]
RESULT_TIMEOUT = 10.0


def run_case(config: SweepConfig, case: Case) -> dict[str, Any]:
    """One case's row: key, seed, status (``ok`` or ``failed``), error, wall time, settings, metrics.

    A case that raises is recorded with its error, never re-raised: the sweep goes on.
    """
    np.random.seed(case.seed % 2**32)  # noqa: NPY002 - seeds the legacy generator a user's field may draw from
    row = _row(case)
    started = time.perf_counter()
    try:
        study = config.study
        with time_limit(config.case_time_limit):
            metrics = study.run(study.complete(case.settings, config.scenario))
        row.update(status="ok", error="", **{name: float(value) for name, value in metrics.items()})
    except Exception as err:  # noqa: BLE001 - any failure of one case is that case's result
        row.update(status="failed", error=f"{type(err).__name__}: {err}")
    row["wall_time"] = time.perf_counter() - started
    return row


def _row(case: Case) -> dict[str, Any]:
    row: dict[str, Any] = {"key": case.key, "seed": case.seed}
    row.update({SETTING_PREFIX + name: _cell(value) for name, value in case.settings.items()})
    return row


def _failed(case: Case, error: str) -> dict[str, Any]:
    return {**_row(case), "status": "failed", "error": error, "wall_time": float("nan")}


def _cell(value: Any) -> Any:
    """Scalars as they are; lists (per-joint settings, q) as JSON text, so every column has one type."""
    return json.dumps(value) if isinstance(value, list | tuple) else value


def max_workers() -> int:
    """The most local worker processes a sweep starts: the CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _check_workers(workers: Any, scheduler: Any) -> None:
    if scheduler is not None:
        if not isinstance(scheduler, str) or not scheduler.strip():
            raise InvalidParameterError(
                f"scheduler = {scheduler!r}; expected an address such as tcp://HOST:8786"
            )
        if workers is not None:
            raise InvalidParameterError(
                f"workers = {workers!r} with scheduler = {scheduler!r}: the scheduler's own workers run the "
                "cases; give one or the other"
            )
        return
    if workers is None:
        return
    limit = max_workers()
    if not isinstance(workers, int | np.integer) or isinstance(workers, bool):
        raise InvalidParameterError(f"workers = {workers!r}; expected a whole number from 0 to {limit}")
    if not 0 <= workers <= limit:
        raise InvalidParameterError(
            f"workers = {workers}; expected 0 (here, serially) to {limit} (this machine's CPUs: "
            "more processes than CPUs only share them)"
        )


def run(
    config: str | Path | dict[str, Any] | SweepConfig,
    *,
    out: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: bool | None = None,
    max_cases: int | None = None,
    retry_failed: bool | None = None,
    worker_timeout: float | None = None,
    case_time_limit: float | None = None,
) -> pd.DataFrame:
    """Run every case of a sweep not already in ``out``; returns the whole table, one row per case.

    Everything is checked before any case runs: the config's values, the case cap, the workers, the
    table (marked as a sweep's, of this scenario, not in use by another sweep, writable).

    Args:
        config: a sweep file, its parsed table, or a [`SweepConfig`][pvfc.sweep.SweepConfig].
        out: the results table (``.parquet`` or ``.csv``); None keeps the rows in memory only.
        workers: 0 runs the cases here, one after another; otherwise a Dask ``LocalCluster`` of
            that many worker processes, at most [`max_workers`][pvfc.sweep.max_workers] (default: one per
            CPU).
        scheduler: the address of a running Dask scheduler (``tcp://host:port``) to use instead.
        progress: a progress bar of the cases done; None shows it only on a terminal.
        max_cases: the case cap (default: the file's ``[sweep] max_cases``, else
            `pvfc.sweep.config.MAX_CASES`).
        retry_failed: rerun the cases the table holds as failed (default: ``[sweep] retry_failed``).
        worker_timeout: seconds with no live Dask worker before the sweep stops with a
            [`SweepError`][pvfc.errors.SweepError] (default: ``[sweep] worker_timeout``).
        case_time_limit: seconds of wall time each case's simulations may take; a case past it is
            recorded as failed with a ``TimeLimitError`` (default: ``[sweep] case_time_limit``, else
            none).

    Raises:
        SweepError: the scheduler was lost or no worker was alive; the table holds the finished rows.
        ResultsTableError: ``out`` is not a sweep's table, is damaged, or is in use.
    """
    import pandas as pd

    sweep = config if isinstance(config, SweepConfig) else read_sweep_config(config)
    _check_workers(workers, scheduler)
    sweep = _overridden(sweep, retry_failed, worker_timeout, case_time_limit)
    retry, timeout = sweep.retry_failed, sweep.worker_timeout
    cases = sweep.cases(max_cases)
    order = [case.key for case in cases]
    path = None if out is None else table_path(out)
    with contextlib.ExitStack() as stack:
        if path is not None:
            stack.enter_context(lock_table(path))
        previous = read_table(path, sweep.scenario) if path is not None and path.exists() else pd.DataFrame()
        rows = {row["key"]: row for row in previous.to_dict("records")}
        pending = [
            case for case in cases if case.key not in rows or (retry and rows[case.key].get("status") != "ok")
        ]
        invocation = uuid.uuid4().hex[:12]
        bar = tqdm(
            total=len(cases),
            initial=len(cases) - len(pending),
            desc=f"sweep {sweep.scenario}",
            unit="case",
            disable=None if progress is None else not progress,
        )
        unwritten, written_at, interval = 0, time.monotonic(), WRITE_INTERVAL
        try:
            for row in _rows(sweep, pending, workers, scheduler, timeout):
                row["run"] = invocation
                rows[row["key"]] = row
                unwritten += 1
                bar.update()
                if path is not None and time.monotonic() - written_at >= interval:
                    started = time.monotonic()
                    write_table(_table(list(rows.values()), order), path, sweep.scenario)
                    unwritten, written_at = 0, time.monotonic()
                    interval = max(WRITE_INTERVAL, 10 * (written_at - started))
        finally:
            bar.close()
            if path is not None and unwritten:  # what finished is kept, whatever stopped the sweep
                write_table(_table(list(rows.values()), order), path, sweep.scenario)
    return _table(list(rows.values()), order)


def _overridden(
    sweep: SweepConfig, retry_failed: Any, worker_timeout: Any, case_time_limit: Any
) -> SweepConfig:
    """The sweep with `run`'s options (checked) in place of its file's; None keeps the file's.

    The cases read the time limit from the config they are sent with.
    """
    if retry_failed is not None and not isinstance(retry_failed, bool):
        raise InvalidParameterError(f"retry_failed = {retry_failed!r}; expected True or False")
    changes: dict[str, Any] = {}
    if retry_failed is not None:
        changes["retry_failed"] = retry_failed
    if worker_timeout is not None:
        changes["worker_timeout"] = check_worker_timeout(worker_timeout, "run")
    if case_time_limit is not None:
        changes["case_time_limit"] = check_case_time_limit(case_time_limit, "run")
    return dataclasses.replace(sweep, **changes) if changes else sweep


def _rows(
    sweep: SweepConfig, cases: list[Case], workers: int | None, scheduler: str | None, timeout: float
) -> Iterator[dict[str, Any]]:
    if not cases:
        return
    if scheduler is None and workers == 0:
        for case in cases:
            yield run_case(sweep, case)
        return
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError as err:  # pragma: no cover - depends on the environment
        raise MissingDependencyError(
            'sweeps on Dask need the sweep extra: pip install "pvfc[sweep]"'
        ) from err
    cluster = None
    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except Exception as err:  # noqa: BLE001 - OSError, TimeoutError, ValueError for a bad address
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler!r}: {err}") from None
    else:
        with warnings.catch_warnings():
            # its HTTP server moves to a free port when 8787 is taken (another cluster, a parallel
            # test): nothing here uses it, so say nothing of it
            warnings.filterwarnings("ignore", message="Port .* is already in use", category=UserWarning)
            with _ctrl_c_ignored():
                cluster = LocalCluster(
                    n_workers=workers or max_workers(),
                    threads_per_worker=1,  # the runs are pure Python and numpy: one per process
                    processes=True,
                    dashboard_address=None,
                    host="127.0.0.1",
                )
        client = Client(cluster)
    where = scheduler or "the local cluster"
    quiet = _quiet_dask()
    if cluster is not None:  # ours alone: a user's scheduler keeps its plugins for every later client
        with contextlib.suppress(Exception):  # a cluster lost already: _gather says so
            client.register_plugin(_quiet_worker_logs())
    try:
        yield from _gather(client, sweep, cases, where, timeout)
    finally:
        with (
            _ctrl_c_ignored()
        ):  # a second Ctrl-C must not cut the close short (Dask's atexit would try again)
            with contextlib.suppress(Exception):
                client.close(timeout=5)
            if cluster is not None:
                with contextlib.suppress(Exception):
                    cluster.close(timeout=10)
        quiet.close()


#: Dask's loggers whose lines about a lost scheduler, worker or connection the sweep reports itself
#: (in one line, and a failed row for the case); "distributed.worker" and "distributed.nanny" also
#: log a heartbeat that outlived the scheduler while a cluster closes, a traceback after a good sweep
QUIET_LOGGERS = (
    "distributed.scheduler",  # "Removing worker ... lose already computed task(s)": the row says it
    "distributed.client",
    "distributed.core",
    "distributed.comm",
    "distributed.batched",
    "distributed.nanny",
    "distributed.worker",
)


@contextlib.contextmanager
def _ctrl_c_ignored() -> Iterator[None]:
    """Worker processes started in the block never see the terminal's Ctrl-C; this process does, after it.

    Also around the cluster's close, which a second Ctrl-C would cut short.

    A Ctrl-C reaches every process of the terminal's foreground group: a worker still importing
    printed its traceback beside ``pvfc: interrupted``. SIGINT is ignored while the cluster starts
    (a second or two): an ignored signal stays ignored in the processes started meanwhile (across
    exec; Python then installs no handler of its own), so the workers are deaf to it and end with
    the cluster's close. A signal mask would not do: multiprocessing clears it in the child. A
    Ctrl-C during the start itself is lost; the next one stops the sweep.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _quiet_worker_logs() -> Any:
    """A Dask worker plugin: `QUIET_LOGGERS` silenced inside each worker process, restarted ones too."""
    from distributed.diagnostics.plugin import WorkerPlugin  # here: Dask is imported only for a cluster

    class QuietWorkerLogs(WorkerPlugin):  # defined here, so cloudpickle sends it by value
        name = "pvfc-quiet-logs"

        def setup(self, worker: Any) -> None:
            for logger in QUIET_LOGGERS:
                logging.getLogger(logger).setLevel(logging.CRITICAL)

    return QuietWorkerLogs()


def _quiet_dask() -> contextlib.ExitStack:
    """Silence Dask's own log lines about a lost scheduler or worker here: the sweep reports them itself."""
    stack = contextlib.ExitStack()
    for name in QUIET_LOGGERS:
        logger = logging.getLogger(name)
        level = logger.level
        logger.setLevel(logging.CRITICAL)
        stack.callback(logger.setLevel, level)
    return stack


def _gather(
    client: Any, sweep: SweepConfig, cases: list[Case], where: str, timeout: float
) -> Iterator[dict[str, Any]]:
    """The cases' rows as they finish; a case whose workers all died gets a failed row."""
    from dask.distributed import wait
    from distributed.scheduler import KilledWorker

    futures = {
        client.submit(run_case, sweep, case, key=f"pvfc-case-{case.key}", pure=False): case for case in cases
    }
    pending = set(futures)
    alive_at = time.monotonic()
    while pending:
        with contextlib.suppress(Exception):  # a timeout, or futures cancelled: looked at below
            wait(list(pending), timeout=POLL, return_when="FIRST_COMPLETED")
        # "lost": its row died with a worker before it was fetched; Dask reruns it, so it stays pending
        for future in [f for f in pending if f.status not in ("pending", "lost")]:
            pending.discard(future)
            case = futures[future]
            if future.status == "finished":
                try:
                    row = future.result(timeout=RESULT_TIMEOUT)
                except Exception:  # noqa: BLE001 - its result died with its worker: Dask reruns it
                    if future.status == "cancelled":
                        raise SweepError(_lost(where, len(pending) + 1)) from None
                    pending.add(future)
                    continue
                yield row
            elif future.status == "error":
                error = future.exception()
                if isinstance(error, KilledWorker):
                    last = getattr(error.last_worker, "address", error.last_worker)
                    yield _failed(
                        case,
                        f"worker died: {error.allowed_failures + 1} worker(s) died running this case, "
                        f"the last {last} (out of memory? see its log)",
                    )
                else:  # the task itself could not run (it does not raise): a worker-side fault
                    yield _failed(case, f"{type(error).__name__}: {error}")
            else:  # cancelled: the scheduler has gone
                raise SweepError(_lost(where, len(pending) + 1))
        if client.status != "running":
            raise SweepError(_lost(where, len(pending)))
        try:
            # scheduler_info() has no timeout; its docs name scheduler.identity as the call behind it
            identity = client.sync(client.scheduler.identity, n_workers=-1, callback_timeout=RESULT_TIMEOUT)
            live = len(identity["workers"])
        except Exception:  # noqa: BLE001 - the scheduler did not answer
            raise SweepError(_lost(where, len(pending))) from None
        if live:
            alive_at = time.monotonic()
        elif time.monotonic() - alive_at > timeout:
            raise SweepError(
                f"no Dask worker alive at {where} for {timeout:g} s; {len(pending)} cases not run "
                "(the finished rows are in the table: start workers and rerun to resume)"
            )


def _lost(where: str, left: int) -> str:
    return (
        f"lost the Dask scheduler at {where}; {left} cases not run "
        "(the finished rows are in the table: rerun to resume)"
    )


def _table(rows: list[dict[str, Any]], order: list[str]) -> pd.DataFrame:
    import pandas as pd

    table = pd.DataFrame(rows)
    if table.empty:
        return table
    rank = {key: index for index, key in enumerate(order)}
    table["_order"] = table["key"].map(lambda key: rank.get(key, len(rank)))
    return table.sort_values("_order", kind="stable").drop(columns="_order").reset_index(drop=True)
