"""A meshcat server that listens on loopback only, started and stopped cleanly.

meshcat-python's own server binds its web server to every interface (tornado's
``listen(port)`` with no address: 0.0.0.0 and [::]). gimbalpin runs meshcat's
``ZMQWebSocketBridge`` in a child process whose web application listens on ``host`` only
(127.0.0.1 unless the user asks for another address), with its ZMQ socket on the same host.
The child is ended with the program: on :meth:`ViewerServer.stop`, at interpreter exit, and on
Ctrl-C; if the program is killed outright, the child notices within a second that its parent is
gone and exits. Its ports close with it.

Run as ``python -m gimbalpin.viz.server [--host H] [--port P]``: it prints ``zmq_url=...`` and
``web_url=...`` and serves until it is ended.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import signal
import subprocess
import sys
import time
from typing import Any

from ..errors import ServerError

__all__ = ["DEFAULT_HOST", "ServerError", "ViewerServer"]

DEFAULT_HOST = "127.0.0.1"
_START_TIMEOUT = 30.0


class ViewerServer:
    """A loopback meshcat server in a child process.

    Args:
        host: address to listen on (default 127.0.0.1, loopback only).
        port: web port; None: the first free one from 7000 up (meshcat's default search).

    Attributes:
        zmq_url: where a ``meshcat.Visualizer`` connects.
        web_url: the page a browser opens.
        process: the child process.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int | None = None) -> None:
        self.host = host
        self.port = port
        self.process: subprocess.Popen[str] | None = None
        self.zmq_url = ""
        self.web_url = ""

    def start(self) -> ViewerServer:
        """Start the child and wait for its URLs.

        Raises:
            ServerError: the child exited (e.g. the port is in use) or did not answer in time.
        """
        args = [sys.executable, "-u", "-m", "gimbalpin.viz.server", "--host", self.host]
        if self.port is not None:
            args += ["--port", str(self.port)]
        self.process = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            start_new_session=True,  # its own process group: a Ctrl-C here is ours to handle
        )
        atexit.register(self.stop)
        deadline = time.monotonic() + _START_TIMEOUT
        assert self.process.stdout is not None
        while not (self.zmq_url and self.web_url):
            line = self.process.stdout.readline()
            if not line:
                err = self.process.stderr.read() if self.process.stderr else ""
                self.stop()
                last = next((s for s in reversed(err.strip().splitlines()) if s.strip()), "")
                raise ServerError(f"the viewer server did not start: {last or 'no output'}")
            if line.startswith("zmq_url="):
                self.zmq_url = line.strip().split("=", 1)[1]
            elif line.startswith("web_url="):
                self.web_url = line.strip().split("=", 1)[1]
            if time.monotonic() > deadline:  # pragma: no cover - a hung child
                self.stop()
                raise ServerError("the viewer server did not answer within 30 s")
        return self

    def stop(self) -> None:
        """End the child (and its process group) and wait for it; safe to call twice."""
        proc = self.process
        if proc is None or proc.poll() is not None:
            return
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # pragma: no cover - a stubborn child
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=5)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()

    def __enter__(self) -> ViewerServer:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()


def _serve(host: str, port: int | None) -> int:  # pragma: no cover - runs in the child
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self) -> Any:
            app = super().make_app()
            listen_anywhere = app.listen

            def listen_on_host(port: int, address: str = "", **kwargs: Any) -> Any:
                return listen_anywhere(port, address=host, **kwargs)

            app.listen = listen_on_host  # meshcat calls app.listen(port): bind it to host
            return app

    try:
        bridge = LoopbackBridge(host=host, port=port)
    except OSError as exc:
        print(f"cannot listen on {host}:{port}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    signal.signal(signal.SIGTERM, lambda *a: bridge.ioloop.add_callback_from_signal(
        bridge.ioloop.stop))
    parent = os.getppid()

    def watch_parent() -> None:  # a parent killed hard (SIGKILL) must not leave us behind
        if os.getppid() != parent:
            bridge.ioloop.stop()
        else:
            bridge.ioloop.call_later(1.0, watch_parent)

    bridge.ioloop.call_later(1.0, watch_parent)
    bridge.ioloop.start()
    return 0


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - runs in the child
    """Entry point of the child process."""
    p = argparse.ArgumentParser(prog="python -m gimbalpin.viz.server")
    p.add_argument("--host", default=DEFAULT_HOST)
    p.add_argument("--port", type=int, default=None)
    a = p.parse_args(argv)
    return _serve(a.host, a.port)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
