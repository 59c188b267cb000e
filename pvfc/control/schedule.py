"""Piecewise-constant gain schedules, e.g. the γ = 0.1 → −0.1 switch of Section V."""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..arguments import brief, finite_number
from ..errors import InvalidParameterError, PVFCError

__all__ = ["PiecewiseConstant", "as_schedule"]


@dataclass(frozen=True)
class PiecewiseConstant:
    """``values[k]`` on ``(switch_times[k-1], switch_times[k]]``: value(t) = values[0] for t ≤ switch_times[0].

    Section V's γ is ``PiecewiseConstant(values=(0.1, -0.1), switch_times=(20.0,))``: 0.1 for
    t ≤ 20 s, −0.1 after. The simulator breaks its integration at ``switch_times`` so each switch is
    exact.

    Args:
        values: the values in force, in time order: a tuple, list or 1-D array of finite real
            numbers (not a lone number, a string or a set), one more than ``switch_times``.
        switch_times: the instants of the switches [s]: finite and strictly increasing (a time
            given twice would be a switch with no interval of its own).
    """

    values: tuple[float, ...]
    switch_times: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        values = _numbers("values", "schedule value", self.values, "")
        switch_times = _numbers("switch_times", "switch time", self.switch_times, "s")
        object.__setattr__(self, "values", values)
        object.__setattr__(self, "switch_times", switch_times)
        if len(values) != len(switch_times) + 1:
            raise InvalidParameterError(
                f"PiecewiseConstant needs one more value than switch times; got {len(values)} values "
                f"and {len(switch_times)} switch times"
            )
        for k in range(1, len(switch_times)):
            if not switch_times[k] > switch_times[k - 1]:
                raise InvalidParameterError(
                    f"switch_times {switch_times} must be strictly increasing: switch_times[{k}] = "
                    f"{switch_times[k]:g} s is not after switch_times[{k - 1}] = {switch_times[k - 1]:g} s"
                )

    def __call__(self, t: float) -> float:
        """The value in force at time t [s] (finite: a NaN t would pass every comparison as the first value)."""
        if type(t) is not float or not math.isfinite(t):  # the common case costs one type test
            if isinstance(t, np.ndarray) and t.ndim == 0:  # a 0-d array, as the law takes
                t = t.item()
            t = finite_number("t", t, unit="s")
        return self.values[bisect.bisect_left(self.switch_times, t)]

    @classmethod
    def constant(cls, value: float) -> PiecewiseConstant:
        """A schedule that never switches."""
        return cls(values=(value,))


def _numbers(argument: str, name: str, given: object, unit: str) -> tuple[float, ...]:
    """``given`` as a tuple of finite floats; anything but a sequence of real numbers refused, naming ``argument``."""
    if isinstance(given, np.ndarray):
        if given.ndim != 1:
            raise InvalidParameterError(
                f"PiecewiseConstant {argument} is an array of shape {given.shape}; expected a 1-D sequence "
                "of numbers"
            )
        given = given.tolist()
    if isinstance(given, str | bytes | bytearray) or not isinstance(given, Sequence):
        raise InvalidParameterError(
            f"PiecewiseConstant {argument} = {brief(given)}; expected a sequence (tuple or list) of numbers"
            + (f" [{unit}]" if unit else "")
            + (
                f", e.g. {argument}=({brief(given)},)"
                if isinstance(given, int | float) and not isinstance(given, bool)
                else ""
            )
        )
    checked = []
    for k, x in enumerate(given):
        try:
            checked.append(finite_number(name, x, unit=unit))
        except PVFCError as err:  # the same error, told which entry
            raise type(err)(f"{err} (PiecewiseConstant {argument}[{k}])") from None
    return tuple(checked)


def as_schedule(value: float | PiecewiseConstant) -> PiecewiseConstant:
    """A float becomes a constant schedule; a schedule is returned as it is."""
    if isinstance(value, PiecewiseConstant):
        return value
    return PiecewiseConstant.constant(finite_number("gamma", value))
