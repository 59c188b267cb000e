"""A recorded run: named, time-major arrays with their units, saved to and loaded from ``.npz``."""

from __future__ import annotations

import json
import os
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import InvalidParameterError, ResourceNotFoundError
from ..files import atomic_path

if TYPE_CHECKING:
    from pvfc.fields import ContourField

__all__ = ["UNITS", "SimulationResult", "beta", "contour_figures", "judged", "load_runs"]

#: Units of the recorded arrays (a controller state named ``flywheel`` gives ``flywheel_velocity``
#: and ``flywheel_torque``).
UNITS = {
    "t": "s",
    "q": "rad (m for prismatic joints)",
    "v": "rad/s (m/s)",
    "flywheel_velocity": "rad/s",
    "tau": "N·m (N)",
    "flywheel_torque": "N·m",
    "curve_parameter_position": "1 (the curve's parameter s)",
    "curve_parameter_velocity": "1/s",
    "curve_parameter_torque": "J (N·m per unit of s)",
    "tau_e": "N·m (N)",
    "energy": "J",
    "external_work": "J",
    "friction_work": "J",
    "control_work": "J",
    "beta": "1",
    "contour_error": "rad",
    "contouring_speed": "rad/s",
}

_ARRAYS = (
    "t",
    "q",
    "v",
    "tau",
    "tau_e",
    "energy",
    "external_work",
    "friction_work",
    "control_work",
    "beta",
    "contour_error",
    "contouring_speed",
)


@dataclass
class SimulationResult:
    """A recorded run; arrays are time-major (``q`` has shape ``(len(t), n)``), units in `UNITS`.

    Attributes:
        t, q, v: time and the robot's state at the output samples.
        tau: torque applied to the robot (after outages and saturation).
        tau_e: external torque.
        energy: augmented kinetic energy k̄ = ½q̇ᵀM_plant q̇ + the controller state's, eq. (8).
        external_work, friction_work, control_work: the work integrals
            ([`pvfc.simulation.loop`][pvfc.simulation.loop]).
        beta: |β| = √(k̄/Ē), eq. (34) (NaN for controllers without Ē).
        state_velocity, state_torque: the controller state's velocity and the torque on it, by
            the state's name (PVFC: ``"flywheel"``); empty for controllers without a state.
        state_position: the position of the state coordinates that have one, by name
            ([`SuspendedPVFC`][pvfc.SuspendedPVFC]: ``"curve_parameter"``, the curve's s); else empty.
        contour_error, contouring_speed: for runs judged against a contour (else None).
        meta: how the run was made (mode, rates, controller, scenario parameters).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_e: np.ndarray
    energy: np.ndarray
    external_work: np.ndarray
    friction_work: np.ndarray
    control_work: np.ndarray
    beta: np.ndarray
    state_velocity: dict[str, np.ndarray] = field(default_factory=dict)
    state_torque: dict[str, np.ndarray] = field(default_factory=dict)
    state_position: dict[str, np.ndarray] = field(default_factory=dict)
    contour_error: np.ndarray | None = None
    contouring_speed: np.ndarray | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def flywheel_velocity(self) -> np.ndarray | None:
        """ẋ_F at the output samples [rad/s], or None for a controller without a flywheel."""
        return self.state_velocity.get("flywheel")

    @property
    def flywheel_torque(self) -> np.ndarray | None:
        """τ̄[-1] at the output samples [N·m], or None for a controller without a flywheel."""
        return self.state_torque.get("flywheel")

    @property
    def balance_residual(self) -> np.ndarray:
        """k̄(t) − k̄(0) − ∫τ_eᵀq̇ − ∫τ_frictionᵀq̇ [J]: the energy the controller and discretization made."""
        residual: np.ndarray = self.energy - self.energy[0] - self.external_work - self.friction_work
        return residual

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded arrays by name (those that exist).

        The controller state's are ``{name}_velocity``, ``{name}_torque`` and ``{name}_position``.
        """
        named = {name: getattr(self, name) for name in _ARRAYS if getattr(self, name) is not None}
        for name in self.state_velocity:
            named[f"{name}_velocity"] = self.state_velocity[name]
            named[f"{name}_torque"] = self.state_torque[name]
        for name in self.state_position:
            named[f"{name}_position"] = self.state_position[name]
        return named

    def save(self, path: str | Path, extras: dict[str, np.ndarray] | None = None) -> Path:
        """Write the arrays to ``path`` (.npz) under their names, with ``meta`` and ``units`` as JSON.

        ``extras`` adds further named arrays (e.g. a comparison run's, prefixed by its label). As
        numpy does, ``.npz`` is appended to a name without it; the path written is returned.
        """
        path = npz_path(path)
        payload: dict[str, Any] = {
            **self.arrays(),
            **(extras or {}),
            "meta": self.meta_text(),
            "units": json.dumps(UNITS),
        }
        with atomic_path(path) as temporary:  # a killed save leaves the old file, not half a zip
            np.savez(temporary, **payload)
        return path

    def meta_text(self) -> str:
        """``meta`` as the JSON a file holds it in, with the names of the state's arrays (which `load` reads by)."""
        return json.dumps(
            {
                **self.meta,
                "state_names": list(self.state_velocity),
                "state_position_names": list(self.state_position),
            }
        )

    @classmethod
    def load(cls, path: str | Path) -> SimulationResult:
        """Read the main run of a file written by `save` (`load_runs` reads them all)."""
        arrays, meta = _read(path)
        result = _from_arrays(arrays, meta, meta.pop("state_names", None))
        result.meta.setdefault("extras", sorted(arrays))
        return result


def npz_path(path: str | os.PathLike[str]) -> Path:
    """The file `SimulationResult.save` writes for ``path``: ``.npz`` appended to a name without it, as numpy does."""
    path = Path(path)
    return path if path.suffix == ".npz" else path.with_name(path.name + ".npz")


def beta(energy: np.ndarray, target_energy: float | None) -> np.ndarray:
    """|β| = √(k̄/Ē) at every sample, eq. (34): the multiple of the field the closed loop converges to.

    Args:
        energy: the augmented kinetic energy k̄ at each sample [J] (``result.energy``).
        target_energy: Ē [J] of the controller whose closed loop converges to β·V(q), or None (or 0)
            for one without: NaN at every sample.
    """
    if not target_energy:
        return np.full(np.shape(energy)[0], np.nan)
    figure: np.ndarray = np.sqrt(energy / target_energy)
    return figure


def contour_figures(
    contour: ContourField | None, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The contour error and the contouring speed at every sample of (q, q̇), or (None, None) without a contour."""
    if contour is None:
        return None, None
    return contour.contour_error(q), contour.contouring_speed(q, v)


def judged(
    result: SimulationResult, *, target_energy: float | None, contour: ContourField | None
) -> SimulationResult:
    """``result`` with β (eq. 34) and the contour figures filled in from its own arrays, in place.

    What the run is judged against is the experiment's: Ē and the contour it meant the robot to
    follow (for PVFC, the controller's own ``energy`` and ``contour``).
    """
    result.beta = beta(result.energy, target_energy)
    result.contour_error, result.contouring_speed = contour_figures(contour, result.q, result.v)
    return result


def _read(path: str | Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    if not isinstance(path, str | os.PathLike) and not hasattr(
        path, "read"
    ):  # np.load takes a file object too
        raise InvalidParameterError(f"path = {path!r}; expected the path of a results file (.npz)")
    try:
        with np.load(path) as data:
            arrays = {name: data[name] for name in data.files if name not in ("meta", "units")}
            meta = json.loads(str(data["meta"])) if "meta" in data.files else {}
    except FileNotFoundError:
        raise ResourceNotFoundError(f"no results file {str(path)!r}") from None
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:  # a truncated or foreign file
        raise InvalidParameterError(
            f"{str(path)!r} is not a results file written by pvfc ({type(err).__name__}: {err}); "
            "expected a whole .npz that pvfc saved"
        ) from None
    if not isinstance(meta, dict):
        raise InvalidParameterError(
            f"{str(path)!r} is not a results file written by pvfc: its meta is not a table"
        )
    return arrays, meta


def _from_arrays(
    arrays: dict[str, np.ndarray], meta: dict[str, Any], state_names: list[str] | None
) -> SimulationResult:
    """A result from its named arrays, taking them out of ``arrays``; the state's are found by name."""
    if state_names is None:
        state_names = ["flywheel"] if "flywheel_velocity" in arrays else []
    state_velocity = {name: arrays.pop(f"{name}_velocity") for name in state_names}
    state_torque = {name: arrays.pop(f"{name}_torque") for name in state_names}
    positioned = [name for name in state_names if f"{name}_position" in arrays]
    state_position = {name: arrays.pop(f"{name}_position") for name in positioned}
    meta.pop("state_position_names", None)
    known = {name: arrays.pop(name, None) for name in _ARRAYS}
    return SimulationResult(
        **known,  # type: ignore[arg-type]
        state_velocity=state_velocity,
        state_torque=state_torque,
        state_position=state_position,
        meta=meta,
    )


def load_runs(path: str | Path) -> dict[str, SimulationResult]:
    """Every run in a file ``pvfc run`` wrote, by name: the main run and each comparison run.

    The main run is named by its ``meta`` (``"pvfc"`` for ``outage``, ``"pvfc_w1"`` for
    ``contour-speed``, else the scenario), the others by the prefix of their arrays
    (``dccl_q`` → ``"dccl"``), e.g. ``load_runs("pvfc-out/outage.npz")["dccl"].q``.
    """
    arrays, meta = _read(path)
    labels = sorted({name[: -len("_t")] for name in arrays if name.endswith("_t")})
    runs: dict[str, SimulationResult] = {}
    for label in labels:
        prefix = f"{label}_"
        own = {name[len(prefix) :]: arrays.pop(name) for name in list(arrays) if name.startswith(prefix)}
        # its meta (energy report, state names) where the file holds it; older files: the run's label only
        own_meta = json.loads(str(own.pop("meta"))) if "meta" in own else {}
        state_names = own_meta.pop("state_names", None)
        runs[label] = _from_arrays(own, {**own_meta, "run": label}, state_names)
    main = _from_arrays(arrays, meta, meta.pop("state_names", None))
    name = str(meta.get("run") or meta.get("scenario") or "main")
    if name not in runs:  # contour-speed's main run is also saved under its label
        runs = {name: main, **runs}
    return runs
