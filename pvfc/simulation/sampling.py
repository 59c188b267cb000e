"""What the sampled loops of [`simulate`][pvfc.simulation.simulate] and `simulate_batch` share.

Both run on one clock (`Schedule`: the periods, and which samples are recorded) and in one
order, `run_periods`: at every sample the previous period's torque is settled and the next
one held (zero-order hold), the sample recorded where the clock says, and the plant stepped over
the period; the run's last sample is settled and recorded without advancing the controller. A
loop says what each of those steps is for it (`SampledLoop`): one run, or N in lock-step.

Both keep the control work ``∫(τᵀq̇ + τ_stateᵀẋ_state − g_plantᵀq̇)`` as a running Σ τᵀΔq (exact
for a held torque) plus two sums of differences that telescope: the state's energy change and
minus the plant's potential energy change. Those two are taken at the recorded samples only, by
`control_work`, one formula for one run (floats) or a batch (one entry per run).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, NamedTuple, Protocol, TypeVar

import numpy as np
from tqdm import tqdm

from ..time_limit import current_deadline

__all__ = [
    "CHECK_PERIODS",
    "SampledLoop",
    "Schedule",
    "bar_label",
    "control_work",
    "progress_bar",
    "run_periods",
    "schedule",
]


#: under a time limit, the periods run between two looks at the clock (a few ms of a run's work)
CHECK_PERIODS = 256


class Schedule(NamedTuple):
    """A sampled run's clock: its control periods and the samples it records.

    Sample k is at t = k / control_rate, k = 0 … steps; recorded where k is a multiple of
    ``every``, and at the run's end (k = steps) whether or not it is one.
    """

    control_rate: float  # [Hz]
    steps: int  # control periods
    every: int  # periods per recorded sample

    @property
    def samples(self) -> int:
        """How many samples are recorded: every ``every``-th, and the last."""
        return self.steps // self.every + 1 + (self.steps % self.every != 0)


def schedule(duration: float, control_rate: float, output_rate: float) -> Schedule:
    """The clock of a run of ``duration`` [s] at ``control_rate`` [Hz], recorded at about ``output_rate`` [Hz].

    The periods are round(duration · control_rate); the output rate is rounded to a divisor of the
    control rate (one sample in ``every``). An output rate below one sample per run records only
    the first and the last (and keeps an infinite ratio out of ``round``). The arguments are
    finite and positive (checked by the callers).
    """
    steps = int(round(duration * control_rate))
    every = max(1, int(round(min(control_rate / output_rate, steps + 1.0))))
    return Schedule(control_rate, steps, every)


class SampledLoop(Protocol):
    """What a sampled loop does at each step of `run_periods`: one run, or N in lock-step."""

    def hold(self, k: int, t: float, recorded: bool) -> None:
        """At sample k < steps (time t): settle the last period's torque, and hold the next period's."""

    def final(self, t: float) -> None:
        """At the run's last sample: settle, and the torque there for the record, the controller not advanced."""

    def record(self, t: float) -> None:
        """Record the sample just held (or the final one)."""

    def advance(self, k: int, t: float) -> None:
        """The plant over period k, [t, t + 1/control_rate), under the held torque; the works added to."""


def run_periods(loop: SampledLoop, clock: Schedule, bar: tqdm) -> None:
    """The zero-order hold, period by period: hold → record (where ``clock`` says) → advance; the last sample recorded.

    ``bar`` counts simulated seconds, updated every ten recorded samples. Under a
    [`time_limit`][pvfc.time_limit.time_limit] the clock is looked at every `CHECK_PERIODS` periods
    (between them the periods run with no check at all).
    """
    rate, steps, every = clock
    hold, record, advance = loop.hold, loop.record, loop.advance
    deadline = current_deadline()
    stride = steps if deadline is None else CHECK_PERIODS
    for first in range(0, steps, max(stride, 1)):
        if deadline is not None:
            deadline.check(f"at t = {first / rate:g} s of a {steps / rate:g} s sampled run")
        for k in range(first, min(first + stride, steps)):
            t = k / rate
            recorded = k % every == 0
            hold(k, t, recorded)
            if recorded:
                record(t)
                if k % (10 * every) == 0 and k:
                    bar.update(10 * every / rate)
            advance(k, t)
    t = steps / rate
    loop.final(t)
    loop.record(t)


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


class _SimulatedSeconds(tqdm):
    """A tqdm bar of simulated seconds whose count never passes its total.

    Sums of float steps (0.1 + 0.1 + 0.1 > 0.3) would otherwise pass it by an ulp, and tqdm then
    warns ``TqdmWarning: clamping frac to range [0, 1]``.
    """

    def update(self, n: float | None = 1) -> bool | None:
        """Add ``n`` simulated seconds [s], at most what is left of the total."""
        step = max(0.0, min(float(n or 0.0), self.total - self.n))
        if self.n + step > self.total:
            step = 0.0
        shown: bool | None = super().update(step)  # tqdm's stubs type it Any
        return shown


def bar_label(controller: object, mode: str, meta: Mapping[str, Any] | None = None) -> str:
    """A run's progress-bar label: its scenario, its run (or the controller's class) and the mode.

    Args:
        controller: the run's controller; its class names the run where ``meta`` does not.
        mode: ``"adaptive"`` or ``"sampled"``.
        meta: the run's ``meta`` entries; ``scenario`` and ``run`` (or ``controller_label``) are read.

    Returns:
        e.g. ``"outage: dccl (sampled)"``, or ``"PVFC (adaptive)"`` for a run without meta.
    """
    meta = meta or {}
    run = meta.get("run") or meta.get("controller_label") or type(controller).__name__
    scenario = meta.get("scenario")
    return f"{scenario}: {run} ({mode})" if scenario else f"{run} ({mode})"


def progress_bar(duration: float, description: str, progress: bool | None) -> tqdm:
    """A bar of the simulated seconds; None shows it only on a terminal, and only past a second of computing."""
    return _SimulatedSeconds(
        total=duration,
        desc=description,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.1f}/{total:.1f} s simulated [{elapsed}<{remaining}]",
        delay=1.0,
        disable=None if progress is None else not progress,
        leave=False,
    )
