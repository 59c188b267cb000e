"""franka-sim's single-arm server on 127.0.0.1 (its command line binds every interface), stopped cleanly by SIGTERM or SIGINT.

Run with the franka-sim environment's Python, ``$FR3_MJCF`` set: ``python serve_loopback.py``.
Both of franka-sim's enforcement flags are on: a motion aborts as the real robot's would
(``communication_constraints_violation``, ``controller_torque_discontinuity``…). The port is
franka-sim's (libfranka's) 1337, so one server at a time.
"""

from __future__ import annotations

import signal

from franka_sim import FrankaSimServer
from franka_sim.run_server import _shutdown


def _interrupt(signum, frame):
    raise KeyboardInterrupt


def main() -> None:
    server = FrankaSimServer(
        host="127.0.0.1",
        enable_vis=False,
        enable_gripper=False,
        physics="mujoco",
        enforce_comm_constraints=True,
        enforce_motion_limits=True,
    )
    signal.signal(signal.SIGTERM, _interrupt)
    signal.signal(signal.SIGINT, _interrupt)
    print("serving on 127.0.0.1:1337", flush=True)
    try:
        server.start()
    except KeyboardInterrupt:
        pass
    finally:
        _shutdown(server)


if __name__ == "__main__":
    main()
