"""The project's exceptions: one root, one subclass per kind of bad input or failure.

Every error pvfc raises derives from [`PVFCError`][pvfc.PVFCError]. Where a built-in type fits, the error
derives from it too (``InvalidParameterError`` is a ``ValueError``), so ``except ValueError`` keeps
working for code written against plain Python.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = [
    "DescriptionNotFoundError",
    "DimensionError",
    "EnergyTooLowError",
    "IntegrationError",
    "InvalidParameterError",
    "MissingDependencyError",
    "NonFiniteError",
    "OutputError",
    "PVFCError",
    "RealtimeError",
    "BackendError",
    "ResourceNotFoundError",
    "ResultsTableError",
    "SweepError",
    "TimeLimitError",
    "URDFError",
    "UnsafeDescriptionError",
    "URDFWarning",
    "ViewerError",
    "CompileCacheWarning",
    "ReachWarning",
]


class PVFCError(Exception):
    """Root of every error raised by pvfc."""


class InvalidParameterError(PVFCError, ValueError):
    """An argument or setting outside what is allowed; the message names it, its value and what was expected."""


class DimensionError(InvalidParameterError):
    """An array argument of the wrong shape."""


class NonFiniteError(InvalidParameterError):
    """A NaN or infinite value where a finite one is needed (an argument, or a result it led to)."""


class URDFError(InvalidParameterError):
    """A robot description that cannot give a valid model.

    The message names the file, the element (link or joint) and the bad value.
    """

    def __init__(self, source: str, element: str, problem: str):
        self.source = source
        self.element = element
        self.problem = problem
        super().__init__(f"{source}: {element}: {problem}")


class URDFWarning(PVFCError, UserWarning):
    """A robot description loaded with ``validation="warn"`` although a link or body is physically impossible.

    Issued with `warnings.warn`, never raised by pvfc itself; it derives from
    [`PVFCError`][pvfc.PVFCError] so that ``-W error`` turns it into an error of the one tree. The message
    names the file, the element and the violated condition, as [`URDFError`][pvfc.URDFError]'s does.
    """

    def __init__(self, source: str, element: str, problem: str):
        self.source = source
        self.element = element
        self.problem = problem
        super().__init__(f"{source}: {element}: {problem}")


class UnsafeDescriptionError(URDFError):
    """An untrusted robot description asks for what pvfc will not do for data.

    That is: run code, read a file outside its allowed folders, read the environment. The message names the file, the element and
    the construct refused, and how to opt in (``trusted=True``) where one exists.
    """


class ResourceNotFoundError(PVFCError, FileNotFoundError):
    """A named file, robot or scenario that does not exist."""


class DescriptionNotFoundError(URDFError, ResourceNotFoundError):
    """A robot description file that does not exist: a `URDFError` naming it, and a ``FileNotFoundError``.

    So ``except FileNotFoundError`` takes it as it takes a missing scenario file.
    """


class OutputError(PVFCError, OSError):
    """An output file or folder that cannot be written; the message names the path and why."""


class ResultsTableError(OutputError):
    """A sweep's results table that pvfc did not write, is damaged, or is in use by another sweep.

    The message names the file and what to do about it.
    """


class SweepError(PVFCError, RuntimeError):
    """A sweep that cannot go on: its Dask scheduler was lost, or no worker is alive to run it.

    The rows already written stay in the table, and the sweep resumes from them.
    """


class CompileCacheWarning(PVFCError, UserWarning):
    """The compiled kernels' on-disk cache could not be used where it was looked for.

    A read-only install, or a damaged entry; the message says where the kernels are cached or compiled instead.
    """


class ReachWarning(PVFCError, UserWarning):
    """A task the robot cannot reach: a contour point beyond the longest its arm can stretch.

    Issued with `warnings.warn` when a task-space field is made; the field still works (its damped
    pseudo-inverse stretches the arm toward the point), but the frame will not follow the contour there.
    """


class MissingDependencyError(PVFCError, ImportError):
    """An optional part needs a package that is not installed; the message says how to install it."""


class IntegrationError(PVFCError, RuntimeError):
    """The simulator's integrator failed on an interval."""


class TimeLimitError(PVFCError, RuntimeError):  # not a TimeoutError: an OSError, which `except OSError` takes
    """A simulation ran past the wall-time limit it was given ([`pvfc.time_limit.time_limit`][pvfc.time_limit.time_limit]).

    A sweep's ``[sweep] case_time_limit`` sets one for each case: the case is recorded as failed
    with this error, and the sweep goes on.
    """


class ViewerError(PVFCError, RuntimeError):
    """The viewer's meshcat server could not be started or reached."""


class RealtimeError(PVFCError, RuntimeError):
    """A real-time run (`pvfc.realtime.run`) that stopped on a failure, its controller's or its robot's.

    The message says why and where the partial record went. Attributes: ``reason``, the stop's
    short name (``"backend"``, ``"controller"``…); ``run``, the
    [`pvfc.realtime.RealtimeRun`][pvfc.realtime.RealtimeRun] of the partial record, where the runner made one
    (else None).
    """

    def __init__(self, message: str, reason: str = "error", run: object | None = None):
        self.reason = reason
        self.run = run
        super().__init__(message)


class BackendError(RealtimeError):
    """The robot, or the link to it, failed: a reflex, a lost connection, a refused command.

    ``reason`` names it as the robot does (``"communication_constraints_violation"``,
    ``"controller_torque_discontinuity"``, ``"connection_lost"``…).
    """


class EnergyTooLowError(InvalidParameterError):
    """The total energy Ē is too small for the field: V_F of eq. (11) is not real.

    Attributes:
        configuration: the joint configuration q where ½VᵀM(q)V ≥ Ē.
        field_energy: ½VᵀM(q)V at that configuration [J].
        energy: the Ē that was given [J].
        row: the row of a batch ([`pvfc.control.batch.torque_batch`][pvfc.control.batch.torque_batch]) it
            happened in, or None.
    """

    def __init__(
        self,
        configuration: Sequence[float] | np.ndarray,
        field_energy: float,
        energy: float,
        time: float | None = None,
        row: int | None = None,
    ):
        self.configuration = configuration
        self.field_energy = float(field_energy)
        self.energy = float(energy)
        self.row = row
        when = "" if time is None else f" at t = {time:.6g} s"
        where = "" if row is None else f" (row {row} of the batch)"
        super().__init__(
            f"energy Ē = {energy:.6g} J is too small for the velocity field at q = "
            f"{[round(float(x), 6) for x in configuration]}{where}{when}: ½VᵀM(q)V = {field_energy:.6g} J there, "
            f"and eq. (11) needs Ē > ½VᵀMV; choose energy > {field_energy:.6g} J "
            "(pvfc.suggest_energy proposes a safe value for a region of configurations)"
        )
