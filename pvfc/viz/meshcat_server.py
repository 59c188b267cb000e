"""A meshcat server that listens on 127.0.0.1 only and ends with the process that started it.

meshcat 0.3.2's ``ZMQWebSocketBridge`` calls tornado's ``app.listen(port)`` with no address, so
its web server listens on every interface, and its ``host`` argument only shapes the URL. This
entry point makes the bridge's web server listen on loopback (its ZMQ socket already binds to
``tcp://127.0.0.1``), and polls its parent: when the parent is gone (even killed by SIGTERM or
SIGKILL, when no ``atexit`` handler runs) the server stops too.

    python -m pvfc.viz.meshcat_server --parent PID      # prints zmq_url=... and web_url=...
"""

from __future__ import annotations

import argparse
import os
import sys

LOOPBACK = "127.0.0.1"
PARENT_POLL_MS = 250


def main(argv: list[str] | None = None) -> int:
    """Run the loopback bridge until the parent process exits."""
    import tornado.ioloop
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--parent", type=int, required=True, help="PID to outlive never")
    args = parser.parse_args(argv)

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self):
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **options: listen(port, address=LOOPBACK, **options)
            return app

    bridge = LoopbackBridge(host=LOOPBACK)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)

    def stop_if_orphaned() -> None:
        if not _alive(args.parent) or os.getppid() != args.parent:
            bridge.ioloop.stop()

    tornado.ioloop.PeriodicCallback(stop_if_orphaned, PARENT_POLL_MS).start()
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


if __name__ == "__main__":
    sys.exit(main())
