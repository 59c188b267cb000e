"""Piecewise-constant gain schedules, e.g. the γ = 0.1 → −0.1 switch of Section V."""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass

from ..arguments import finite_number
from ..errors import InvalidParameterError

__all__ = ["PiecewiseConstant", "as_schedule"]


@dataclass(frozen=True)
class PiecewiseConstant:
    """``values[k]`` on ``(switch_times[k-1], switch_times[k]]``: value(t) = values[0] for t ≤ switch_times[0].

    Section V's γ is ``PiecewiseConstant(values=(0.1, -0.1), switch_times=(20.0,))``: 0.1 for
    t ≤ 20 s, −0.1 after. The simulator breaks its integration at ``switch_times`` so each switch is
    exact.
    """

    values: tuple[float, ...]
    switch_times: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "values", tuple(finite_number("schedule value", x) for x in self.values))
        object.__setattr__(
            self, "switch_times", tuple(finite_number("switch time", x, unit="s") for x in self.switch_times)
        )
        if len(self.values) != len(self.switch_times) + 1:
            raise InvalidParameterError(
                f"PiecewiseConstant needs one more value than switch times; got {len(self.values)} values "
                f"and {len(self.switch_times)} switch times"
            )
        if list(self.switch_times) != sorted(self.switch_times):
            raise InvalidParameterError(f"switch_times {self.switch_times} must be increasing")

    def __call__(self, t: float) -> float:
        """The value in force at time t [s]."""
        return self.values[bisect.bisect_left(self.switch_times, t)]

    @classmethod
    def constant(cls, value: float) -> PiecewiseConstant:
        """A schedule that never switches."""
        return cls(values=(value,))


def as_schedule(value: float | PiecewiseConstant | Sequence[float]) -> PiecewiseConstant:
    """A float becomes a constant schedule; a schedule is returned as it is."""
    if isinstance(value, PiecewiseConstant):
        return value
    return PiecewiseConstant.constant(finite_number("gamma", value))
