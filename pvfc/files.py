"""Writing output files atomically: a killed run leaves the old file or the new one, never half of one."""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import OutputError

__all__ = ["atomic_path", "check_writable"]


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; when the block succeeds it replaces ``path`` in one step.

    The temporary name keeps ``path``'s suffix, so writers that infer the format from it (numpy's
    ``savez``, matplotlib's ``savefig``) behave as for the real name. The folder is created if
    missing. Any ``OSError`` becomes an [`OutputError`][pvfc.errors.OutputError] naming the path.
    """
    target = Path(path)
    temporary_path = _temporary_beside(target)
    try:
        yield temporary_path
        # mkstemp made it private (0600); the file written is an ordinary output: the umask's mode
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary_path, 0o666 & ~umask)
        os.replace(temporary_path, target)
    except OSError as err:
        raise OutputError(f"cannot write {str(target)!r}: {err.strerror or err}") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            temporary_path.unlink()


def check_writable(path: str | os.PathLike[str]) -> Path:
    """Check now that `atomic_path` could write ``path``, leaving nothing behind. Returns the path.

    For work whose output comes at its end (a robot's run, a scenario): a path that cannot be
    written is refused before the work starts, not after it. Where the folder exists a file is
    created and removed in it; where it does not, the nearest folder above that exists must be one
    this process may create folders in (nothing is created: a run refused later leaves no folder).

    Raises:
        OutputError: as `atomic_path` would, naming the path.
    """
    target = Path(path)
    if target.parent.is_dir():
        _temporary_beside(target).unlink()
        return target
    existing = _nearest_folder(target)
    if existing is not None and not os.access(existing, os.W_OK | os.X_OK):
        raise OutputError(
            f"cannot write {str(target)!r}: no permission to create folders in {str(existing)!r}"
        )
    return target


def _temporary_beside(target: Path) -> Path:
    """An empty temporary file beside ``target`` (its folder made), or the `OutputError` that says why not."""
    _nearest_folder(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        if target.exists() and not target.is_file():
            raise OutputError(
                f"{str(target)!r} exists and is not a regular file; expected a file path to write"
            )
        handle, temporary = tempfile.mkstemp(
            dir=target.parent, prefix=f".{target.stem}.", suffix=target.suffix
        )
        os.close(handle)
    except OutputError:
        raise
    except OSError as err:
        raise OutputError(f"cannot write {str(target)!r}: {err.strerror or err}") from None
    return Path(temporary)


def _nearest_folder(target: Path) -> Path | None:
    """The nearest folder above ``target`` that exists (None: none does), or the `OutputError` where it is a file.

    mkdir would say only "File exists" of a file where a folder belongs.
    """
    existing = next((folder for folder in target.parents if folder.exists()), None)
    if existing is not None and not existing.is_dir():
        raise OutputError(
            f"cannot write {str(target)!r}: {str(existing)!r} is a file; expected a folder to write in"
        )
    return existing
