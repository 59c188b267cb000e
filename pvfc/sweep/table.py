"""A sweep's results table as a store: marked as the sweep's, locked while in use, written atomically.

- **Mark.** A Parquet table carries a ``pvfc.sweep`` key in its schema metadata; a CSV table's
  first line is ``# pvfc.sweep {...}``. Both hold the same JSON: the format version and the
  scenario. A table without the mark was not written by a sweep and is refused by name
  ([`ResultsTableError`][pvfc.errors.ResultsTableError]), as is one of another scenario. A table of the same
  scenario but other settings (a grid that grew, an edited custom scenario file) keeps its rows:
  rows are keyed by the case key, so each case's row is found again and no other row is touched.
- **Lock.** A sweep holds an exclusive ``fcntl.flock`` on ``.NAME.lock`` beside the table for as
  long as it runs; a second sweep on the same table is refused at once, naming the holder's pid.
  The lock file stays (removing it would race with a sweep opening it); it is a few bytes.
- **Atomic writes.** The table is written to a temporary file beside it and moved over it in one
  step (`pvfc.files.atomic_path`), so a crash leaves the old table or the new one.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..errors import InvalidParameterError, OutputError, ResultsTableError
from ..files import atomic_path

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["FORMAT", "MARK", "SUFFIXES", "lock_table", "read_table", "table_path", "write_table"]

#: the metadata key (Parquet) and first-line tag (CSV) of a table a sweep wrote
MARK = "pvfc.sweep"
#: the version of the table's layout
FORMAT = 1
SUFFIXES = (".parquet", ".csv")
#: columns every row has
REQUIRED = ("key", "status", "error")
_REMEDY = "choose another --out, or delete the file (its cases then run again)"


def table_path(out: str | os.PathLike[str]) -> Path:
    """``out`` as a results table's path: a ``.parquet`` or ``.csv`` file name that is not a folder."""
    if not isinstance(out, str | os.PathLike) or not str(out):
        raise InvalidParameterError(f"results table {out!r}: expected a .parquet or .csv file name")
    path = Path(out)
    if path.suffix.lower() not in SUFFIXES:
        raise InvalidParameterError(f"results table {str(path)!r}: expected a .parquet or .csv file name")
    if path.is_dir():
        raise ResultsTableError(
            f"results table {str(path)!r} is a folder; expected a file name, e.g. {path / 'results.parquet'}"
        )
    if path.exists() and not path.is_file():
        raise ResultsTableError(f"results table {str(path)!r} is not a regular file; {_REMEDY}")
    return path


def _is_parquet(path: Path) -> bool:
    return path.suffix.lower() == ".parquet"


def _mark(scenario: str) -> str:
    return json.dumps({"format": FORMAT, "scenario": scenario}, sort_keys=True)


def _check_mark(path: Path, text: str | None, scenario: str | None) -> None:
    if text is None:
        raise ResultsTableError(
            f"{str(path)!r} was not written by a pvfc sweep (it has no {MARK} mark); {_REMEDY}"
        )
    try:
        mark = json.loads(text)
        version, owner = mark["format"], mark["scenario"]
    except (ValueError, TypeError, KeyError):
        raise ResultsTableError(
            f"{str(path)!r} has a damaged {MARK} mark ({text[:80]!r}); {_REMEDY}"
        ) from None
    if version != FORMAT:
        raise ResultsTableError(
            f"{str(path)!r} is a sweep table of format {version!r}; this pvfc reads format {FORMAT}: {_REMEDY}"
        )
    if scenario is not None and owner != scenario:
        raise ResultsTableError(
            f"{str(path)!r} holds a sweep of scenario {owner!r}, not {scenario!r}; {_REMEDY}"
        )


def read_table(path: str | os.PathLike[str], scenario: str | None = None) -> pd.DataFrame:
    """A results table written by a sweep; refused by name if unmarked, damaged or of another scenario.

    Args:
        path: the ``.parquet`` or ``.csv`` table.
        scenario: if given, the scenario the table must hold.
    """
    import pandas as pd

    path = table_path(path)
    if not path.exists():
        raise ResultsTableError(f"results table {str(path)!r} does not exist")
    if _is_parquet(path):
        import pyarrow as pa
        import pyarrow.parquet as pq

        try:
            arrow = pq.read_table(path)
        except (pa.ArrowException, OSError, ValueError) as err:
            raise ResultsTableError(
                f"{str(path)!r} is not a readable Parquet table ({type(err).__name__}: {str(err)[:200]}); "
                f"it may be truncated or not Parquet at all: {_REMEDY}"
            ) from None
        metadata = arrow.schema.metadata or {}
        raw = metadata.get(MARK.encode())
        _check_mark(path, None if raw is None else raw.decode("utf-8", "replace"), scenario)
        table = arrow.to_pandas()
    else:
        try:
            with path.open(encoding="utf-8", newline="") as handle:
                first = handle.readline()
                prefix = f"# {MARK} "
                _check_mark(path, first[len(prefix) :] if first.startswith(prefix) else None, scenario)
                text = handle.read()
            _check_rows_whole(path, text)
            table = pd.read_csv(
                io.StringIO(text), dtype={"key": str, "status": str, "error": str, "run": str}
            )
        except ResultsTableError:
            raise
        except (OSError, UnicodeDecodeError, ValueError, pd.errors.ParserError) as err:
            raise ResultsTableError(
                f"{str(path)!r} is not a readable CSV table ({type(err).__name__}: {str(err)[:200]}); {_REMEDY}"
            ) from None
        if "error" in table:
            table["error"] = table["error"].fillna("")  # CSV writes an empty message as nothing
    missing = [column for column in REQUIRED if column not in table]
    if missing and len(table.columns):
        raise ResultsTableError(
            f"{str(path)!r} is damaged: it lacks the column(s) {', '.join(missing)}; {_REMEDY}"
        )
    if len(table):
        bad_status = ~table["status"].isin(("ok", "failed"))
        bad_key = ~table["key"].map(lambda key: isinstance(key, str) and len(key) == 16)
        damaged = bad_status | bad_key
        if damaged.any():
            row = int(damaged.to_numpy().argmax())
            raise ResultsTableError(
                f"{str(path)!r} is damaged: row {row + 1} has key {table['key'].iloc[row]!r} and status "
                f"{table['status'].iloc[row]!r} (expected a 16-digit key, ok or failed); {_REMEDY}"
            )
    if len(table) and not table["key"].is_unique:
        twice = table.loc[table["key"].duplicated(), "key"].iloc[0]
        raise ResultsTableError(f"{str(path)!r} is damaged: it holds case {twice!r} twice; {_REMEDY}")
    return table


def _check_rows_whole(path: Path, text: str) -> None:
    """Refuse a CSV table cut mid-row: pandas would fill the cut row's missing cells with NaN and keep it.

    Every write ends with a newline, and every row has the header's number of cells.
    """
    if text and not text.endswith("\n"):
        raise ResultsTableError(f"{str(path)!r} is damaged: its last row is cut (no line end); {_REMEDY}")
    rows = csv.reader(io.StringIO(text))
    header = next(rows, None)
    for number, row in enumerate(rows, start=1):
        if header is not None and len(row) != len(header):
            raise ResultsTableError(
                f"{str(path)!r} is damaged: row {number} has {len(row)} cells, the header {len(header)}; {_REMEDY}"
            )


def _uniform(table: pd.DataFrame) -> pd.DataFrame:
    """Object columns of mixed types as text, so Parquet can store them (an old table may differ)."""
    for column in table.columns:
        values = table[column]
        if values.dtype == object:
            kinds = {type(value) for value in values if value is not None and value == value}
            if len(kinds) > 1 or (kinds and not kinds <= {str}):
                table[column] = values.map(
                    lambda v: v if isinstance(v, str) or v is None or v != v else json.dumps(v, default=str)
                )
    return table


def write_table(table: pd.DataFrame, path: Path, scenario: str) -> None:
    """Write ``table`` to ``path`` atomically, marked as a sweep of ``scenario``."""
    table = _uniform(table.copy())
    with atomic_path(path) as temporary:
        if _is_parquet(path):
            import pyarrow as pa
            import pyarrow.parquet as pq

            arrow = pa.Table.from_pandas(table, preserve_index=False)
            metadata = {**(arrow.schema.metadata or {}), MARK.encode(): _mark(scenario).encode()}
            pq.write_table(arrow.replace_schema_metadata(metadata), temporary)
        else:
            with temporary.open("w", encoding="utf-8", newline="") as handle:
                handle.write(f"# {MARK} {_mark(scenario)}\n")
                table.to_csv(handle, index=False)


def _lock_path(path: Path) -> Path:
    return path.with_name(f".{path.name}.lock")


@contextlib.contextmanager
def lock_table(path: Path) -> Iterator[None]:
    """Hold the table's lock for the block; refused at once if another sweep holds it."""
    lock = _lock_path(path)
    try:
        lock.parent.mkdir(parents=True, exist_ok=True)
        handle = lock.open("a+", encoding="ascii")
    except OSError as err:
        raise OutputError(f"cannot write the results table {str(path)!r}: {err.strerror or err}") from None
    with handle:
        if not _try_lock(handle):
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            raise ResultsTableError(
                f"results table {str(path)!r} is in use by another sweep (pid {holder}); "
                "wait for it to finish, or choose another --out"
            )
        try:
            handle.seek(0)
            handle.truncate()
            handle.write(str(os.getpid()))
            handle.flush()
            yield
        finally:
            _unlock(handle)


def _try_lock(handle: Any) -> bool:
    if sys.platform == "win32":  # pragma: no cover - no flock on Windows
        import msvcrt

        try:
            msvcrt.locking(handle.fileno(), msvcrt.LK_NBLCK, 1)
        except OSError:
            return False
        return True
    import fcntl

    try:
        fcntl.flock(handle.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return False
    except OSError as err:
        raise OutputError(f"cannot lock {handle.name!r}: {err.strerror or err}") from None
    return True


def _unlock(handle: Any) -> None:
    if sys.platform == "win32":  # pragma: no cover
        import msvcrt

        with contextlib.suppress(OSError):
            msvcrt.locking(handle.fileno(), msvcrt.LK_UNLCK, 1)
        return
    import fcntl

    fcntl.flock(handle.fileno(), fcntl.LOCK_UN)
