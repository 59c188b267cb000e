"""The velocity-field contract, and fields built from a plain Python function.

A field gives the desired velocity V(q[, t]) ∈ Rⁿ and its rate along the motion,
``rate(q, v, t) = (∂V/∂q) v + ∂V/∂t`` — the V̇ of eq. (15), with the ∂V/∂t of eq. (43) for
time-varying fields. PVFC needs both: V̇ enters the inverse-dynamics term w̄ of eq. (14).

:func:`compiled` is how the control step's small-array kernels (the law's, the task-space
field's, the central difference's here) get compiled by numba.
"""

from __future__ import annotations

import abc
import functools
import inspect
import os
import warnings
from collections.abc import Callable
from typing import Any, TypeVar, cast

import numpy as np

from pvfc.arguments import jit_enabled
from pvfc.errors import CompileCacheWarning, DimensionError, InvalidParameterError

__all__ = ["ContourField", "FunctionField", "VelocityField", "compiled", "jit_enabled"]

Kernel = TypeVar("Kernel", bound=Callable[..., Any])
_COMPILED: dict[Callable[..., Any], Callable[..., Any]] = {}

_CENTRAL_STEP = np.finfo(float).eps ** (1.0 / 3.0)
_COMPLEX_STEP = 1e-30


class VelocityField(abc.ABC):
    """A desired velocity field V: configuration (and time) → velocity.

    Attributes:
        dimension: number of coordinates n the field is written for, or None if any.
        time_varying: True when V depends on t (eq. 1–2, rate includes ∂V/∂t of eq. 43).
    """

    dimension: int | None = None
    time_varying: bool = False

    @abc.abstractmethod
    def value(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Desired velocity V(q, t) ∈ Rⁿ [rad/s or m/s]."""

    @abc.abstractmethod
    def rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V̇ = (∂V/∂q) v + ∂V/∂t ∈ Rⁿ along a motion with velocity v, eqs. (15), (43) [rad/s²]."""

    def value_and_rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """(V, V̇) together; fields whose two share work (task-space fields) override it."""
        return self.value(q, t), self.rate(q, v, t)


class ContourField(VelocityField):
    """A field whose integral curves wind onto a contour, with the measures a run is judged by."""

    @abc.abstractmethod
    def contour_error(self, q: np.ndarray) -> np.ndarray:
        """Distance to the contour (signed where the contour has an inside) at each configuration of ``q`` (shape (N, n)) [rad or m]."""

    @abc.abstractmethod
    def contouring_speed(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Speed along the contour at each (q, q̇) of ``q``, ``v`` (shapes (N, n)) [rad/s]."""


class FunctionField(VelocityField):
    """A field from any function ``fn(q) -> V`` or ``fn(q, t) -> V``, with a numerical rate.

    The rate is the directional derivative of V along (v, 1) in (q, t): by a central difference
    (``method="central"``, error O(h²), about 1e-10 relative), or by a complex step
    (``method="complex"``: exact to rounding, but ``fn`` must accept complex arrays and be
    analytic, e.g. built from ``np.cos``, ``np.exp``, not ``abs`` or ``np.linalg.norm``).

    Args:
        fn: the field; a second positional parameter makes it time-varying.
        method: ``"central"`` or ``"complex"``.
        dimension: n, if the function is written for a fixed number of coordinates.
    """

    def __init__(
        self, fn: Callable[..., np.ndarray], *, method: str = "central", dimension: int | None = None
    ):
        if method not in ("central", "complex"):
            raise InvalidParameterError(f"FunctionField method {method!r}; expected 'central' or 'complex'")
        self.fn = fn
        self.method = method
        self.dimension = dimension
        self.time_varying = _takes_time(fn)

    def value(self, q: np.ndarray, t: float = 0.0) -> np.ndarray:
        """Desired velocity V(q, t) = fn(q[, t])."""
        return np.asarray(self.fn(q, t) if self.time_varying else self.fn(q), dtype=float)

    def rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> np.ndarray:
        """V̇ = (∂V/∂q) v + ∂V/∂t by a central difference or a complex step along (v, 1)."""
        fn = self.fn
        if self.method == "complex":
            h = _COMPLEX_STEP
            if self.time_varying:
                return np.imag(np.asarray(fn(q + 1j * h * v, t + 1j * h))) / h
            return np.imag(np.asarray(fn(q + 1j * h * v))) / h
        return self._central_difference(q, v, t)

    def value_and_rate(self, q: np.ndarray, v: np.ndarray, t: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """V and V̇: the function's three calls (one for the complex step's two) and little else."""
        if self.method == "complex":
            return self.value(q, t), self.rate(q, v, t)
        return self.value(q, t), self._central_difference(q, v, t)

    def _central_difference(self, q: np.ndarray, v: np.ndarray, t: float) -> np.ndarray:
        fn = self.fn
        q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        if q.ndim != 1 or v.shape != q.shape:  # checked here: the kernel indexes both by q's size
            raise DimensionError(
                f"FunctionField rate: q {q.shape}, v {v.shape}; expected two vectors of one size"
            )
        n = q.shape[0]
        ahead, behind = np.empty(n), np.empty(n)
        h = compiled(_central_points)(q, v, float(t), self.time_varying, ahead, behind)
        if h == 0.0:
            return np.zeros(n)
        if self.time_varying:
            forward, backward = fn(ahead, t + h), fn(behind, t - h)
        else:
            forward, backward = fn(ahead), fn(behind)
        forward, backward = np.asarray(forward, dtype=float), np.asarray(backward, dtype=float)
        if forward.shape != q.shape or backward.shape != q.shape:  # numpy's rules, then the law's checks
            odd: np.ndarray = (forward - backward) / (2.0 * h)
            return odd
        rate = np.empty(n)  # not into a point: fn may keep the points it was given
        compiled(_difference_quotient)(forward, backward, 2.0 * h, rate)
        return rate

    def __repr__(self) -> str:
        return f"FunctionField({getattr(self.fn, '__name__', self.fn)!r}, method={self.method!r})"


def compiled(kernel: Kernel) -> Kernel:
    """``kernel`` compiled by numba, or ``kernel`` itself where numba is missing or ``PVFC_JIT`` is off.

    A kernel is the small-array work of one control step written as plain loops: at n ≤ 7 each
    numpy call costs more than its arithmetic, and compiled the whole kernel costs less than one
    call. Both paths compute the same to rounding (tests hold them to it); the interpreted one is
    several times slower. numba is imported at the first kernel a controller needs, not by
    ``import pvfc``, and a kernel is compiled at its first call. What it compiles is cached on disk
    (:func:`_compile` says where, and what happens on a read-only install or with a damaged
    entry), so only the first run on a machine pays for compiling (about a second a kernel). A
    compiled kernel is looked up in one dictionary access: hot loops call this each time rather
    than keep their own copies.

    Raises:
        InvalidParameterError: ``PVFC_JIT`` is set to something other than the values
            :func:`pvfc.arguments.jit_enabled` accepts (read when the first kernel is compiled).
    """
    try:
        return cast(Kernel, _COMPILED[kernel])
    except KeyError:
        _COMPILED[kernel] = _compile(kernel)
        return cast(Kernel, _COMPILED[kernel])


def _compile(kernel: Callable[..., Any]) -> Callable[..., Any]:
    """The lazy numba dispatcher of ``kernel``, with pvfc's on-disk cache, or ``kernel`` if the JIT is off.

    The cache folder is the first writable one of numba's own (``NUMBA_CACHE_DIR`` if set, the
    ``__pycache__`` beside the source, numba's per-user folder) and pvfc's per-user folder
    (:func:`_user_cache_folder`). With none writable (a read-only install and a read-only HOME)
    the kernels are compiled in memory, and one :class:`~pvfc.errors.CompileCacheWarning` per
    process says so. A damaged entry (a truncated file) is compiled again and rewritten, with one
    warning; an entry that cannot be written is kept in memory, with one warning.
    """
    if not jit_enabled():
        return kernel
    try:
        import numba
    except ImportError:  # numba is a dependency; without it the kernels run, several times slower
        return kernel
    dispatcher = numba.njit(kernel)  # not compiled until its first call
    if not hasattr(dispatcher, "_cache"):  # NUMBA_DISABLE_JIT=1: numba gave the function back
        return cast(Callable[..., Any], dispatcher)
    try:
        dispatcher._cache = _kernel_cache_class()(kernel)  # what njit(cache=True) does, with pvfc's cache
    except (RuntimeError, OSError):  # numba: "cannot cache function ...: no locator available"
        _warn_once(
            "memory",
            f"no writable folder for the compiled kernels' cache (neither {_source_cache(kernel)} nor "
            f"{_user_cache_folder() or 'a folder in HOME'} can be written); compiling them in memory for "
            "this process, about a second each (set NUMBA_CACHE_DIR to a writable folder to keep them)",
        )
    return cast(Callable[..., Any], dispatcher)


def _source_cache(kernel: Callable[..., Any]) -> str:
    try:
        return os.path.join(os.path.dirname(inspect.getfile(kernel)), "__pycache__")
    except TypeError:
        return "the package's __pycache__"


def _user_cache_folder() -> str | None:
    """The per-user cache folder of pvfc: ``$XDG_CACHE_HOME/pvfc/numba``, else ``~/.cache/pvfc/numba``; None without a home."""
    base = os.environ.get("XDG_CACHE_HOME", "")
    if not os.path.isabs(base):  # the XDG rule: a relative value is ignored
        home = os.path.expanduser("~")
        if not os.path.isabs(home):
            return None
        base = os.path.join(home, ".cache")
    return os.path.join(base, "pvfc", "numba")


_WARNED: set[str] = set()  # the kinds of cache warning already given by this process: one line each


def _warn_once(kind: str, message: str) -> None:
    """One :class:`~pvfc.errors.CompileCacheWarning` of each ``kind`` per process, however many kernels meet it."""
    if kind in _WARNED:
        return
    _WARNED.add(kind)
    warnings.warn(CompileCacheWarning(message), stacklevel=3)


@functools.cache
def _kernel_cache_class() -> type:
    """The FunctionCache of numba, with pvfc's per-user folder last in the search and damaged entries rebuilt.

    Built at the first kernel (numba is imported then, not by ``import pvfc``). It overrides
    numba's cache classes (numba/core/caching.py, not a public API: a test checks them): the locator list of
    ``CompileResultCacheImpl``, and the load and save of ``FunctionCache``, where a damaged file
    raises whatever unpickling it raises (``UnpicklingError``, ``EOFError``, ...).
    """
    from numba.core.caching import (
        CompileResultCacheImpl,
        FunctionCache,
        _CacheLocator,
        _SourceFileBackedLocatorMixin,
    )

    class UserCacheLocator(_SourceFileBackedLocatorMixin, _CacheLocator):
        """pvfc's per-user folder, for when numba's own are not writable."""

        def __init__(self, py_func: Callable[..., Any], py_file: str):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno
            folder = _user_cache_folder()
            self._cache_path = (
                None if folder is None else os.path.join(folder, self.get_suitable_cache_subpath(py_file))
            )

        def get_cache_path(self) -> str | None:
            return self._cache_path

        def ensure_cache_path(self) -> None:
            if self._cache_path is None:
                raise OSError("no home folder")
            super().ensure_cache_path()

    class Impl(CompileResultCacheImpl):
        _locator_classes = [*CompileResultCacheImpl._locator_classes, UserCacheLocator]

    class KernelCache(FunctionCache):
        _impl_class = Impl

        def load_overload(self, sig: Any, target_context: Any) -> Any:
            try:
                return super().load_overload(sig, target_context)
            except Exception as error:  # a damaged entry: whatever unpickling or rebuilding it raised
                try:
                    self.flush()  # an empty index: the entry is compiled again and written anew
                except OSError:
                    self.disable()
                    where = "it cannot be rewritten, so this process compiles it in memory"
                else:
                    where = "compiled it again and rewrote it"
                _warn_once(
                    "damaged",
                    f"damaged compiled-kernel cache in {self.cache_path} ({self._name}: "
                    f"{type(error).__name__}: {_one_line(error)}); {where}",
                )
                return None

        def save_overload(self, sig: Any, data: Any) -> None:
            try:
                super().save_overload(sig, data)
            except Exception as error:  # a full disk, a folder made read-only since it was found
                self.disable()
                _warn_once(
                    "unsaved",
                    f"could not write the compiled-kernel cache in {self.cache_path} "
                    f"({type(error).__name__}: {_one_line(error)}); kept in memory for this process",
                )

    return KernelCache


def _one_line(error: BaseException) -> str:
    text = " ".join(str(error).split())
    return text if len(text) <= 200 else text[:197] + "..."


def _difference_quotient(forward: np.ndarray, backward: np.ndarray, width: float, out: np.ndarray) -> None:
    """``out`` ← (forward − backward)/width, the central difference's quotient: one call, not numpy's two. A kernel."""
    for i in range(out.shape[0]):
        out[i] = (forward[i] - backward[i]) / width


def _central_points(
    q: np.ndarray, v: np.ndarray, t: float, time_varying: bool, ahead: np.ndarray, behind: np.ndarray
) -> float:
    """The step h of the central difference along (v, 1), and ``ahead`` ← q + hv, ``behind`` ← q − hv.

    h is big enough to beat rounding and small against the scale of q (and t); 0 where v = 0 (and
    the field does not vary in time): then there is nothing to difference. A kernel
    (:func:`compiled`): the step costs less than the numpy calls it replaces.
    """
    reach, scale = 0.0, 1.0
    for i in range(q.shape[0]):
        reach, scale = max(reach, abs(v[i])), max(scale, abs(q[i]))
    if time_varying:
        reach, scale = max(reach, 1.0), max(scale, abs(t))
    if reach == 0.0:
        return 0.0
    h = _CENTRAL_STEP * scale / reach
    for i in range(q.shape[0]):
        ahead[i] = q[i] + h * v[i]
        behind[i] = q[i] - h * v[i]
    return h


def _takes_time(fn: Callable[..., np.ndarray]) -> bool:
    try:
        parameters = inspect.signature(fn).parameters.values()
    except (TypeError, ValueError):
        return False
    positional = [
        p
        for p in parameters
        if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD) and p.default is inspect.Parameter.empty
    ]
    return len(positional) >= 2
