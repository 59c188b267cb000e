"""Checks for scalar arguments, shared by every layer: a bad value raises with its name and what was expected."""

from __future__ import annotations

import math
import numbers

from .errors import InvalidParameterError, NonFiniteError

__all__ = ["at_least_one_period", "finite_number", "positive_integer"]


def finite_number(
    name: str,
    value: object,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    unit: str = "",
) -> float:
    """``value`` as a float, refused unless it is a real, finite number (and > 0 or ≥ 0 when asked).

    ``unit`` (e.g. ``"s"``) is named in the message.
    """
    where = f" [{unit}]" if unit else ""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"{name} = {value!r}; expected a real number{where}")
    number = float(value)
    if not math.isfinite(number):
        raise NonFiniteError(f"{name} = {number}; expected a finite number{where}")
    if positive and not number > 0.0:
        raise InvalidParameterError(f"{name} = {number:g}; expected a number > 0{where}")
    if nonnegative and not number >= 0.0:
        raise InvalidParameterError(f"{name} = {number:g}; expected a number >= 0{where}")
    return number


def positive_integer(name: str, value: object) -> int:
    """``value`` as an int ≥ 1, refused otherwise (a float with an integer value is accepted)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"{name} = {value!r}; expected a whole number >= 1")
    number = float(value)
    if not (math.isfinite(number) and number == math.floor(number) and number >= 1):
        raise InvalidParameterError(f"{name} = {value!r}; expected a whole number >= 1")
    return int(number)


def at_least_one_period(duration: float, control_rate: float) -> None:
    """Refuse a sampled run shorter than one control period (it would have no sample)."""
    if duration * control_rate < 1.0:
        raise InvalidParameterError(
            f"duration = {duration:g} s is shorter than one control period 1/control_rate = "
            f"{1.0 / control_rate:g} s; expected at least one sample"
        )
