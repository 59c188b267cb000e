"""The loopback robot's process, started and stopped from Python (tests, benchmarks, a user's first try).

``with LoopbackServer(urdf, q0) as server: run(controller, server.backend(), duration=...)``
starts ``python -m pvfc.realtime.loopback_server`` in its own process, waits until it listens,
and ends it (SIGTERM, then SIGKILL after a grace period) on the way out, whatever happened.
"""

from __future__ import annotations

import os
import select
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType
from typing import IO, Any

from numpy.typing import ArrayLike

from ..errors import BackendError
from .loopback import LoopbackBackend

__all__ = ["LoopbackServer"]


class LoopbackServer:
    """A loopback robot in its own process (module docstring).

    Args:
        urdf: the robot's URDF.
        q0: the positions each motion starts from [rad or m].
        v0: the velocities (None: zeros) [rad/s or m/s].
        substeps: the server's ``--substeps``, RK4 steps of the plant per period.
        reflex_after: its ``--reflex-after``, consecutive lost commands that stop it.
        torque_rate: its ``--torque-rate`` [N·m/s] (None: no discontinuity reflex).
        startup_timeout: the longest wait for it to listen [s].
    """

    def __init__(
        self,
        urdf: str | os.PathLike[str],
        q0: ArrayLike,
        v0: ArrayLike | None = None,
        *,
        substeps: int = 1,
        reflex_after: int = 20,
        torque_rate: float | None = None,
        startup_timeout: float = 60.0,
    ):
        command = [sys.executable, "-m", "pvfc.realtime.loopback_server", "--urdf", str(Path(urdf))]
        command += ["--q0", *(repr(float(x)) for x in _flat(q0))]
        if v0 is not None:
            command += ["--v0", *(repr(float(x)) for x in _flat(v0))]
        command += ["--substeps", str(substeps), "--reflex-after", str(reflex_after)]
        if torque_rate is not None:
            command += ["--torque-rate", repr(float(torque_rate))]
        self.command = command
        self.startup_timeout = startup_timeout
        self.process: subprocess.Popen[str] | None = None
        self._errors: IO[str] | None = None
        self.port = 0

    def start(self) -> LoopbackServer:
        """Start the process and wait until it listens (its first line names the port)."""
        self._errors = tempfile.TemporaryFile(
            mode="w+"
        )  # a file, not a pipe: a full pipe would stall the robot
        process = subprocess.Popen(
            self.command, stdout=subprocess.PIPE, stderr=self._errors, text=True, start_new_session=True
        )
        self.process = process
        assert process.stdout is not None
        ready, _, _ = select.select([process.stdout], [], [], self.startup_timeout)
        line = process.stdout.readline() if ready else ""
        if not line.startswith("listening on "):
            exited = process.poll()  # before close, which ends it either way
            self.close(grace=0.5)
            self._errors.seek(0)
            error = self._errors.read()
            said = (line + error).strip()
            why = (
                f"it exited with status {exited}"
                if exited is not None
                else f"it did not start within {self.startup_timeout:g} s"
            )
            raise BackendError(f"the loopback robot failed to start ({why}): {said!r}", "not_started")
        self.port = int(line.rsplit(":", 1)[1])
        return self

    def backend(self, **options: Any) -> LoopbackBackend:
        """A backend for this robot (options: `LoopbackBackend`'s)."""
        return LoopbackBackend(self.port, **options)

    def kill(self) -> None:
        """End the process at once (SIGKILL), as a crash would."""
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait()

    def close(self, grace: float = 5.0) -> None:
        """End the process: SIGTERM, then SIGKILL after ``grace`` seconds."""
        process = self.process
        if process is None:
            return
        if process.poll() is None:
            process.send_signal(signal.SIGTERM)
            deadline = time.monotonic() + grace
            while process.poll() is None and time.monotonic() < deadline:
                time.sleep(0.01)
            if process.poll() is None:
                process.kill()
            process.wait()
        if process.stdout is not None:
            process.stdout.close()

    def errors(self) -> str:
        """What the process wrote to its standard error so far."""
        if self._errors is None:
            return ""
        self._errors.seek(0)
        return self._errors.read()

    def __enter__(self) -> LoopbackServer:
        return self.start()

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()


def _flat(values: ArrayLike) -> list[float]:
    import numpy as np

    return [float(x) for x in np.asarray(values, dtype=float).ravel()]
