"""What the sampled loops of :func:`~pvfc.simulation.simulate` and :func:`~pvfc.simulation.simulate_batch` share.

Both hold each sample's torque over the period (zero-order hold) and keep the control work
``∫(τᵀq̇ + τ_stateᵀẋ_state − g_plantᵀq̇)`` as a running Σ τᵀΔq (exact for a held torque) plus two
sums of differences that telescope: the state's energy change and minus the plant's potential
energy change. Those two are taken at the recorded samples only, by :func:`control_work`, one
formula for one run (floats) or a batch (one entry per run).
"""

from __future__ import annotations

from typing import TypeVar

import numpy as np
from tqdm import tqdm

__all__ = ["control_work", "progress_bar"]

_Work = TypeVar("_Work", float, np.ndarray)


def control_work(
    mechanical: _Work,
    stored: _Work,
    stored0: _Work,
    potential: _Work | None = None,
    potential0: _Work | None = None,
) -> _Work:
    """The control work at a sample: Σ τᵀΔq + (E_state − E_state(0)) − (U_plant − U_plant(0)) [J].

    Args:
        mechanical: the held torques' work Σ τᵀΔq so far.
        stored, stored0: the controller state's kinetic energy ½Σ Iᵢ ẋᵢ² now and at the start.
        potential, potential0: the plant's potential energy now and at the start; None where
            gravity does no work on the plant.
    """
    work: _Work = mechanical + stored - stored0
    if potential is not None and potential0 is not None:
        work -= potential - potential0
    return work


def progress_bar(duration: float, description: str, progress: bool | None) -> tqdm:
    """A bar of the simulated seconds; None shows it only on a terminal, and only past a second of computing."""
    return tqdm(
        total=duration,
        desc=description,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]",
        delay=1.0,
        disable=None if progress is None else not progress,
        leave=False,
    )
