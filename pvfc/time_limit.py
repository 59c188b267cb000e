"""A wall-clock limit on a computation, which the simulation loops check between their steps.

A sweep's case that would run for hours (an adaptive integrator taking ever smaller steps at an
extreme setting, a sampled run of millions of periods) would hold its Dask worker for as long: a
task's thread cannot be stopped from outside. Inside [`time_limit`][pvfc.time_limit.time_limit] the
loops of [`simulate`][pvfc.simulation.simulate] and `simulate_batch` look at the clock every few
hundred control periods (sampled) or at every right-hand side (adaptive) and raise
[`TimeLimitError`][pvfc.errors.TimeLimitError] once it has run out, so the computation ends with
that error, and a sweep records the case as failed and goes on.

Below every layer that has loops (``simulation``) and every layer that sets a limit (``sweep``);
the limit is a context variable, so each thread (each Dask task) has its own.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator
from contextvars import ContextVar
from typing import NamedTuple

from .errors import InvalidParameterError, TimeLimitError

__all__ = ["Deadline", "current_deadline", "time_limit"]


class Deadline(NamedTuple):
    """When a limited computation must end (``time.monotonic()`` [s]), and the limit it was given [s]."""

    end: float
    seconds: float

    def check(self, where: str) -> None:
        """Raise `TimeLimitError` if the deadline has passed; ``where`` says what was running."""
        if time.monotonic() > self.end:
            raise TimeLimitError(f"ran past its time limit of {self.seconds:g} s ({where})")


_DEADLINE: ContextVar[Deadline | None] = ContextVar("pvfc_deadline", default=None)


@contextlib.contextmanager
def time_limit(seconds: float | None) -> Iterator[None]:
    """Limit the simulations run inside to ``seconds`` of wall time in all; None sets no limit.

    Nested limits keep the earlier deadline.

    Raises:
        InvalidParameterError: ``seconds`` is not a finite number > 0 (or None).
        TimeLimitError: from the simulation loops inside, once the time has run out.
    """
    if seconds is None:
        yield
        return
    if isinstance(seconds, bool) or not isinstance(seconds, int | float) or not (0 < seconds < math.inf):
        raise InvalidParameterError(f"time limit = {seconds!r}; expected a finite number of seconds > 0")
    deadline = Deadline(time.monotonic() + float(seconds), float(seconds))
    outer = _DEADLINE.get()
    if outer is not None and outer.end < deadline.end:
        deadline = outer
    token = _DEADLINE.set(deadline)
    try:
        yield
    finally:
        _DEADLINE.reset(token)


def current_deadline() -> Deadline | None:
    """The deadline the calling context runs under, or None: what a loop reads once, before it starts."""
    return _DEADLINE.get()
