"""Checks for scalar arguments, shared by every layer: a bad value raises with its name and what was expected."""

from __future__ import annotations

import math
import numbers
import os

import numpy as np

from .errors import InvalidParameterError, NonFiniteError

__all__ = [
    "at_least_one_period",
    "brief",
    "check_environment",
    "finite_number",
    "jit_enabled",
    "positive_integer",
    "thread_count",
    "whole_number",
]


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
        raise InvalidParameterError(f"{name} = {brief(value)}; expected a real number{where}")
    try:
        number = float(value)
    except OverflowError:  # an int past 1e308
        raise NonFiniteError(f"{name} = {brief(value)}; expected a finite number{where}") from None
    if not math.isfinite(number):
        raise NonFiniteError(f"{name} = {number}; expected a finite number{where}")
    if positive and not number > 0.0:
        raise InvalidParameterError(f"{name} = {number:g}; expected a number > 0{where}")
    if nonnegative and not number >= 0.0:
        raise InvalidParameterError(f"{name} = {number:g}; expected a number >= 0{where}")
    return number


def finite_array(name: str, value: object, shape: tuple[int, ...], expected: str) -> np.ndarray:
    """``value`` as a float array of ``shape``, every entry finite; else refused by ``name``, saying ``expected``.

    A value numpy cannot read as numbers (a string, ragged lists) is refused the same way.
    """
    try:
        array: np.ndarray | None = np.array(value, dtype=float)
    except (TypeError, ValueError):
        array = None
    if array is None or array.shape != shape or not np.all(np.isfinite(array)):
        raise InvalidParameterError(f"{name} = {brief(value)}; expected {expected}")
    return array


def whole_number(name: str, value: object, *, minimum: int = 0, maximum: int | None = None) -> int:
    """``value`` as a Python int in [minimum, maximum], refused otherwise, by name.

    Accepted: Python and numpy integers, and floats with a whole value (``3.0``; not ``3.5``,
    NaN or inf). Refused: ``True``/``False`` (and numpy's bools), strings, anything else.
    """
    bound = f"from {minimum} to {maximum}" if maximum is not None else f">= {minimum}"
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InvalidParameterError(f"{name} = {brief(value)}; expected a whole number {bound}")
    if isinstance(value, numbers.Integral):
        number = int(value)  # exact, however large: float() would overflow past 1e308
    else:
        real = float(value)
        if not (math.isfinite(real) and real == math.floor(real)):
            raise InvalidParameterError(f"{name} = {brief(value)}; expected a whole number {bound}")
        number = int(real)
    if number < minimum or (maximum is not None and number > maximum):
        raise InvalidParameterError(f"{name} = {brief(number)}; expected a whole number {bound}")
    return number


def positive_integer(name: str, value: object, *, maximum: int | None = None) -> int:
    """``value`` as an int ≥ 1 (and ≤ ``maximum``): `whole_number` from 1."""
    return whole_number(name, value, minimum=1, maximum=maximum)


def brief(value: object) -> str:
    """``repr(value)`` on one line and at most 80 characters: a message stays readable whatever was passed.

    A numpy array is shown as its list (``[nan, 0.0]``, not ``array([nan, 0.])``), as the user wrote it
    (its first 20 entries only: a message needs no more), a numpy scalar as its number.
    """
    if isinstance(value, np.ndarray):
        shown: object = value.ravel()[:20].tolist() if value.size > 20 else value.tolist()
    elif isinstance(value, np.generic):
        shown = value.item()
    else:
        shown = value
    text = " ".join(repr(shown).split())
    return text if len(text) <= 80 else text[:77] + "..."


def at_least_one_period(duration: float, control_rate: float) -> None:
    """Refuse a sampled run shorter than one control period (it would have no sample)."""
    if duration * control_rate < 1.0:
        raise InvalidParameterError(
            f"duration = {duration:g} s is shorter than one control period 1/control_rate = "
            f"{1.0 / control_rate:g} s; expected at least one sample"
        )


#: PVFC_JIT's accepted values (compared in lower case), and whether each turns the JIT on
_JIT_SETTINGS = {
    "1": True,
    "true": True,
    "on": True,
    "yes": True,
    "0": False,
    "false": False,
    "off": False,
    "no": False,
}


def jit_enabled() -> bool:
    """Whether the kernels are compiled: the environment variable ``PVFC_JIT``, read strictly.

    Unset: on. ``1``, ``true``, ``on``, ``yes`` turn it on and ``0``, ``false``, ``off``, ``no``
    off, in any case; anything else (an empty value too) is refused by name rather than guessed.
    Read when a kernel is first compiled ([`pvfc.jit.compiled`][pvfc.jit.compiled]), never at import.

    Raises:
        InvalidParameterError: any other value.
    """
    setting = os.environ.get("PVFC_JIT")
    if setting is None:
        return True
    try:
        return _JIT_SETTINGS[setting.lower()]
    except KeyError:
        raise InvalidParameterError(
            f"environment variable PVFC_JIT = {setting!r}; expected 1 or 0 (or true/false, on/off, "
            "yes/no, in any case): whether pvfc compiles its kernels with numba"
        ) from None


def thread_count() -> int:
    """The environment variable ``PVFC_THREADS``: threads of Pinocchio's batch algorithms, 1 when unset.

    A whole number from 1 to the machine's processors, written as digits: more threads than
    processors cannot be faster, and each costs a copy of the model in a pool.
    [`pvfc.control.batch.threads`][pvfc.control.batch.threads] reads it at the first batch call, never at
    import.

    Raises:
        InvalidParameterError: any other value.
    """
    setting = os.environ.get("PVFC_THREADS")
    if setting is None:
        return 1
    processors = os.cpu_count() or 1
    count = int(setting) if setting.isascii() and setting.isdigit() and len(setting) <= 6 else 0
    if not 1 <= count <= processors:
        raise InvalidParameterError(
            f"environment variable PVFC_THREADS = {setting!r}; expected a whole number from 1 to "
            f"{processors} (this machine's processors): the threads of Pinocchio's batch algorithms"
        )
    return count


def check_environment() -> None:
    """Refuse a bad ``PVFC_JIT`` or ``PVFC_THREADS`` by name now, as a command does before it starts a run."""
    jit_enabled()
    thread_count()
