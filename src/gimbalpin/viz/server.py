"""A meshcat server that listens on loopback only, started and stopped cleanly, that stays up.

meshcat-python's own server binds its web server to every interface (tornado's
``listen(port)`` with no address: 0.0.0.0 and [::]). gimbalpin runs meshcat's
``ZMQWebSocketBridge`` in a child process whose web application listens on ``host`` only
(127.0.0.1 unless the user asks for another address: a non-loopback address needs
``allow_remote``, and is said with a :class:`~gimbalpin.errors.RemoteViewerWarning`), with its
ZMQ socket on the same host. The child is ended with the program: on :meth:`ViewerServer.stop`,
at interpreter exit, and on Ctrl-C; if the program is killed outright, the child notices within a
second that its parent is gone and exits. Its ports close with it.

Nothing from outside can stop it: the parent reads everything the child writes, for as long as
it runs (two reader threads keep the last lines, for a message if it ends), so a full pipe can
never block the child; the child writes one line per error (no access log, no tracebacks), at
most :data:`gimbalpin.checks.costs.MAX_SERVER_LOG_LINES` of them, then one line saying how many more
it left out; and a browser that goes away in the middle of a scene is dropped quietly, without
stopping the scene's other viewers or the ZMQ replies the drawing program waits for.

Run as ``python -m gimbalpin.viz.server [--host H] [--port P]``: it prints ``zmq_url=...`` and
``web_url=...`` and serves until it is ended.
"""

from __future__ import annotations

import atexit
import collections
import contextlib
import ipaddress
import os
import signal
import subprocess
import sys
import threading
import time
import warnings
from typing import IO, Any

from ..errors import InvalidInputError, RemoteViewerWarning, ServerError

__all__ = ["DEFAULT_HOST", "ServerError", "ViewerServer", "check_host", "is_loopback"]

DEFAULT_HOST = "127.0.0.1"
_START_TIMEOUT = 30.0
_KEPT_LINES = 50  # of the child's output, for a message if it ends


def is_loopback(host: str) -> bool:
    """True for an address only this machine reaches (127.0.0.0/8, localhost)."""
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def check_host(host: Any, allow_remote: bool = False, field: str = "host") -> str:
    """The address the viewer may listen on, checked (module docstring).

    Args:
        host: an IPv4 address, or ``localhost`` (127.0.0.1).
        allow_remote: a non-loopback address is allowed (with a RemoteViewerWarning).
        field: how the caller names the address, for messages (``"--host"``).

    Returns:
        The IPv4 address.

    Raises:
        InvalidInputError: not an IPv4 address (an IPv6 one: meshcat's ZMQ bridge builds
            ``tcp://HOST:PORT`` URLs that it cannot take), or not loopback without
            ``allow_remote``.
    """
    if host == "localhost":
        return DEFAULT_HOST
    try:
        addr = ipaddress.ip_address(host)
    except ValueError:
        raise InvalidInputError(field, "an IPv4 address, e.g. 127.0.0.1 (loopback, the "
                                "default), or localhost", repr(host)) from None
    if addr.version != 4:
        raise InvalidInputError(field, "an IPv4 address: meshcat's ZMQ bridge writes "
                                "tcp://HOST:PORT, which an IPv6 address does not fit (for "
                                "loopback give 127.0.0.1)", repr(host))
    if not addr.is_loopback:
        if not allow_remote:
            flag = "--allow-remote" if field.startswith("--") else "allow_remote=True"
            raise InvalidInputError(field, f"a loopback address (127.x.x.x) unless {flag} is "
                                    f"given: on {host} other hosts could see the scene and "
                                    "send drawing commands to its ZMQ port", repr(host))
        warnings.warn(f"the viewer listens on {host}: other hosts that reach this address "
                      "can see the scene and send drawing commands to its ZMQ port",
                      RemoteViewerWarning, stacklevel=2)
    return str(addr)


def _drain(stream: IO[str], kept: collections.deque[str], urls: dict[str, str],
           ready: threading.Event) -> None:
    """Read a child's stream to its end (never leave a pipe full), keeping its last lines."""
    with contextlib.suppress(OSError, ValueError):
        for line in stream:
            if not ready.is_set():
                for key in ("zmq_url", "web_url"):
                    if line.startswith(key + "="):
                        urls[key] = line.strip().split("=", 1)[1]
                if len(urls) == 2:
                    ready.set()
            kept.append(line.rstrip("\n"))
    ready.set()  # the stream ended: the child did


class ViewerServer:
    """A loopback meshcat server in a child process.

    Args:
        host: address to listen on (default 127.0.0.1, loopback only; :func:`check_host`).
        port: web port (1 to 65535); None: the first free one from 7000 up (meshcat's search).
        allow_remote: a non-loopback ``host`` is allowed (with a RemoteViewerWarning).

    Attributes:
        zmq_url: where a ``meshcat.Visualizer`` connects.
        web_url: the page a browser opens.
        process: the child process.
        output: the child's last lines of output (stdout and stderr), newest last.
    """

    def __init__(self, host: str = DEFAULT_HOST, port: int | None = None,
                 allow_remote: bool = False) -> None:
        self.host = check_host(host, allow_remote)
        if port is not None and (isinstance(port, bool) or not isinstance(port, int)
                                 or not 1 <= port <= 65535):
            raise InvalidInputError("port", "a TCP port, 1 to 65535", repr(port))
        self.port = port
        self.process: subprocess.Popen[str] | None = None
        self.zmq_url = ""
        self.web_url = ""
        self.output: collections.deque[str] = collections.deque(maxlen=_KEPT_LINES)
        self._readers: list[threading.Thread] = []

    def start(self) -> ViewerServer:
        """Start the child and wait for its URLs.

        Raises:
            ServerError: the child exited (e.g. the port is in use) or did not answer in time.
        """
        args = [sys.executable, "-u", "-m", "gimbalpin.viz.server", "--host", self.host,
                "--parent", str(os.getpid())]
        if self.port is not None:
            args += ["--port", str(self.port)]
        self.process = subprocess.Popen(
            args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
            text=True, errors="replace",
            start_new_session=True,  # its own process group: a Ctrl-C here is ours to handle
        )
        atexit.register(self.stop)
        urls: dict[str, str] = {}
        ready = threading.Event()
        errors: collections.deque[str] = collections.deque(maxlen=_KEPT_LINES)
        for stream, kept in ((self.process.stdout, self.output), (self.process.stderr, errors)):
            t = threading.Thread(target=_drain, args=(stream, kept, urls, ready), daemon=True,
                                 name="gimbalpin-viewer-output")
            t.start()
            self._readers.append(t)
        self._errors = errors
        deadline = time.monotonic() + _START_TIMEOUT
        while len(urls) < 2:
            ready.wait(timeout=0.1)
            if len(urls) == 2:
                break
            if self.process.poll() is not None:
                for t in self._readers:
                    t.join(timeout=5)
                self.stop()
                last = next((s for s in reversed(errors) if s.strip()), "")
                raise ServerError(f"the viewer server did not start: {last or 'no output'}")
            if time.monotonic() > deadline:  # pragma: no cover - a hung child
                self.stop()
                raise ServerError("the viewer server did not answer within 30 s")
            if ready.is_set():  # a stream ended: the child is ending
                time.sleep(0.05)
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]
        return self

    @property
    def errors(self) -> list[str]:
        """The child's last lines on stderr (one per error), newest last."""
        return list(getattr(self, "_errors", ()))

    def stop(self) -> None:
        """End the child (and its process group) and wait for it; safe to call twice."""
        proc = self.process
        if proc is None:
            return
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError, PermissionError):
                os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:  # pragma: no cover - a stubborn child
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=5)
        for t in self._readers:  # they end with the child's streams
            t.join(timeout=5)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                with contextlib.suppress(OSError, ValueError):
                    stream.close()

    def __enter__(self) -> ViewerServer:
        return self.start()

    def __exit__(self, *exc: Any) -> None:
        self.stop()


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - runs in the child
    """Entry point of the child process (:mod:`gimbalpin.viz.server_child`)."""
    from .server_child import main as child_main

    return child_main(argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
