"""A fitted demonstration field as a small ``.npz``: named arrays only, read back without pickle.

The file holds the mixture (priors, means, covariances, τ), the Lyapunov function (P⁰, Pˡ, μₗ),
the target, the scales and bounds, and the demonstrations' samples (for ``error``). It is
written beside its destination and moved into place in one step, so a killed write leaves the old
file or the new one. ``load`` checks the format tag, every key, shape and value, and names the
file and the key of anything wrong.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from pvfc.errors import InvalidParameterError, OutputError, ResourceNotFoundError

from .demonstration_energy import LyapunovFunction
from .demonstration_gmr import MixtureRegression

if TYPE_CHECKING:
    from .demonstration import DemonstrationField

__all__ = ["FORMAT", "load", "save"]

#: the format tag stored in every file, and its version
FORMAT = "pvfc.DemonstrationField/1"

_SCALARS = ("time_scale", "length", "anchor_radius", "anchor_rate", "decrease", "max_speed", "speed_floor")


def _arrays(field: DemonstrationField) -> dict[str, np.ndarray]:
    r, V = field.regression, field.lyapunov
    arrays = {
        "format": np.array(FORMAT),
        "priors": r.priors,
        "means": r.means,
        "covariances": r.covariances,
        "quadratic": V.quadratic,
        "asymmetric": V.asymmetric,
        "centres": V.centres,
        "target": field.target,
        "points": field.points,
        "lengths": field.lengths,
    }
    values = (r.time_scale, field.length, field.anchor_radius, field.anchor_rate, field.decrease)
    for key, value in zip(_SCALARS, (*values, field.max_speed, field.speed_floor), strict=True):
        arrays[key] = np.array(float(value))
    return arrays


def save(field: DemonstrationField, path: str | os.PathLike[str]) -> None:
    """Write ``field`` to ``path`` (.npz, compressed) atomically; an unwritable path is an OutputError naming it."""
    target = Path(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".npz")
    except OSError as err:
        raise OutputError(f"cannot write {str(target)!r}: {err.strerror or err}") from None
    try:
        with os.fdopen(handle, "wb") as stream:
            np.savez_compressed(stream, **_arrays(field))  # type: ignore[arg-type]
        os.replace(temporary, target)
    except OSError as err:
        raise OutputError(f"cannot write {str(target)!r}: {err.strerror or err}") from None
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(temporary)


def _read(path: Path) -> dict[str, np.ndarray]:
    if not path.is_file():
        raise ResourceNotFoundError(f"demonstration field file {str(path)!r} does not exist (or is not a file)")
    try:
        with np.load(path, allow_pickle=False) as archive:
            return {key: archive[key] for key in archive.files}
    except (OSError, ValueError, zipfile.BadZipFile, EOFError) as err:
        raise InvalidParameterError(
            f"{str(path)!r} is not a demonstration field file (an .npz of plain arrays): {err}"
        ) from None


def _checked(path: Path, arrays: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    def bad(key: str, problem: str) -> InvalidParameterError:
        return InvalidParameterError(f"{str(path)!r}: {key!r} {problem}; expected a file that DemonstrationField.save wrote")

    if "format" not in arrays or arrays["format"].shape != () or str(arrays["format"]) != FORMAT:
        raise bad("format", f"is {arrays.get('format')!r}, not {FORMAT!r}")
    expected = ("priors", "means", "covariances", "quadratic", "asymmetric", "centres", "target", "points", "lengths")
    for key in (*expected, *_SCALARS):
        if key not in arrays:
            raise bad(key, "is missing")
        if arrays[key].dtype.kind not in "fiu" or not np.all(np.isfinite(arrays[key])):
            raise bad(key, "is not an array of finite numbers")
    d = arrays["target"].size
    K = arrays["priors"].size
    shapes = {
        "target": (d,),
        "means": (K, 2 * d),
        "covariances": (K, 2 * d, 2 * d),
        "quadratic": (d, d),
        "points": (int(arrays["lengths"].sum()), d),
        **{key: () for key in _SCALARS},
    }
    m = arrays["centres"].shape[0] if arrays["centres"].ndim == 2 else -1
    shapes.update({"centres": (m, d), "asymmetric": (m, d, d)})
    for key, shape in shapes.items():
        if arrays[key].shape != shape:
            raise bad(key, f"has shape {arrays[key].shape}, not {shape}")
    if K == 0 or np.any(arrays["priors"] <= 0.0) or np.any(np.linalg.eigvalsh(arrays["covariances"]) <= 0.0):
        raise bad("covariances", "are not positive definite (or a prior is not positive)")
    if np.linalg.eigvalsh(arrays["quadratic"])[0] <= 0.0:
        raise bad("quadratic", "is not positive definite")
    if any(arrays[key] <= 0.0 for key in _SCALARS):
        raise bad(next(key for key in _SCALARS if arrays[key] <= 0.0), "is not positive")
    return arrays


def load(path: str | os.PathLike[str]) -> DemonstrationField:
    """The field ``save`` wrote to ``path``; a missing file, a damaged one or another format is refused by name."""
    from .demonstration import DemonstrationField

    source = Path(path)
    a = _checked(source, _read(source))
    regression = MixtureRegression(a["priors"], a["means"], a["covariances"], float(a["time_scale"]))
    lyapunov = LyapunovFunction(a["quadratic"], a["asymmetric"], a["centres"])
    return DemonstrationField(
        regression,
        lyapunov,
        a["target"],
        float(a["length"]),
        anchor_radius=float(a["anchor_radius"]),
        anchor_rate=float(a["anchor_rate"]),
        decrease=float(a["decrease"]),
        max_speed=float(a["max_speed"]),
        speed_floor=float(a["speed_floor"]),
        points=a["points"],
        lengths=a["lengths"].astype(int),
    )
