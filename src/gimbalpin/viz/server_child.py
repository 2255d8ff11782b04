"""The viewer server's child process: meshcat's bridge on one address, quiet, bounded, robust.

Run by :class:`gimbalpin.viz.server.ViewerServer` (``python -m gimbalpin.viz.server``). What
it changes in meshcat's ``ZMQWebSocketBridge`` (module docstring of :mod:`gimbalpin.viz.server`):

* the web application listens on the one address it is given, not on every interface;
* a websocket that closes while its scene is being sent, or while a command is forwarded, is
  dropped from the pool without an exception (meshcat's own handler raised, which left the
  drawing program's ZMQ request without its reply), and the write's failure is consumed;
* no line per connection (meshcat prints "opened:" and "closed:"), no access log (tornado logs
  every 404), no traceback: one line per error, at most
  :data:`gimbalpin.checks.costs.MAX_SERVER_LOG_LINES`, then one line saying how many more were left
  out. The parent reads whatever is written, but a flood of bad requests must not become a
  flood of output either.
"""

from __future__ import annotations

import argparse
import logging
import os
import signal
import sys
from typing import Any

from ..checks.costs import MAX_SERVER_LOG_LINES

__all__ = ["OneLineLog", "main"]


class OneLineLog(logging.Handler):
    """Errors as one line each on stderr, at most ``limit`` of them (module docstring)."""

    def __init__(self, limit: int = MAX_SERVER_LOG_LINES) -> None:
        super().__init__(level=logging.ERROR)
        self.limit = limit
        self.written = 0
        self.left_out = 0

    def emit(self, record: logging.LogRecord) -> None:
        """Write the record as one line (its exception as ``Type: message``), if in bounds."""
        if self.written >= self.limit:
            self.left_out += 1
            if self.left_out in (1, 10, 100, 1000) or self.left_out % 10000 == 0:
                self._write(f"gimbalpin viewer: {self.left_out} more error(s) left out")
            return
        self.written += 1
        text = record.getMessage()
        if record.exc_info and record.exc_info[1] is not None:
            exc = record.exc_info[1]
            text += f": {type(exc).__name__}: {exc}"
        self._write("gimbalpin viewer: error: " + " ".join(text.split())[:300])

    @staticmethod
    def _write(line: str) -> None:
        try:
            sys.stderr.write(line + "\n")
            sys.stderr.flush()
        except (OSError, ValueError):  # the parent is gone: nobody to tell
            pass


def _quiet_logging() -> OneLineLog:
    handler = OneLineLog()
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(logging.ERROR)
    logging.getLogger("tornado.access").setLevel(logging.CRITICAL + 1)  # no line per request
    for name in ("tornado.application", "tornado.general", "asyncio"):
        lg = logging.getLogger(name)
        lg.handlers[:] = []
        lg.propagate = True
    return handler


def _send(ws: Any, data: bytes, pool: set[Any]) -> None:
    """Write to one websocket; a closed one is dropped, a failed write consumed."""
    from tornado.websocket import WebSocketClosedError

    try:
        fut = ws.write_message(data, binary=True)
    except WebSocketClosedError:
        pool.discard(ws)
        return
    if fut is not None and hasattr(fut, "add_done_callback"):
        fut.add_done_callback(lambda f: f.cancelled() or f.exception())


def _bridge_class(host: str) -> Any:  # pragma: no cover - runs in the child
    import tornado.web
    from meshcat.servers.tree import walk
    from meshcat.servers.zmqserver import (
        VIEWER_HTML,
        VIEWER_ROOT,
        StaticFileHandlerNoCache,
        WebSocketHandler,
        ZMQWebSocketBridge,
    )

    class QuietHandler(WebSocketHandler):
        def open(self) -> None:
            self.bridge.websocket_pool.add(self)
            self.bridge.send_scene(self)

        def on_close(self) -> None:
            self.bridge.websocket_pool.discard(self)

    class LoopbackBridge(ZMQWebSocketBridge):
        def make_app(self) -> Any:
            app = tornado.web.Application([
                (r"/static/(.*)", StaticFileHandlerNoCache,
                 {"path": VIEWER_ROOT, "default_filename": VIEWER_HTML}),
                (r"/", QuietHandler, {"bridge": self}),
            ])
            listen_anywhere = app.listen

            def listen_on_host(port: int, address: str = "", **kwargs: Any) -> Any:
                return listen_anywhere(port, address=host, **kwargs)

            app.listen = listen_on_host  # meshcat calls app.listen(port): bind it to host
            return app

        def forward_to_websockets(self, frames: Any) -> None:
            _cmd, _path, data = frames
            for ws in list(self.websocket_pool):
                _send(ws, data, self.websocket_pool)

        def send_scene(self, websocket: Any) -> None:
            for node in walk(self.tree):
                for data in (node.object, *node.properties, node.transform, node.animation):
                    if data is not None:
                        _send(websocket, data, self.websocket_pool)
                        if websocket not in self.websocket_pool:
                            return  # it went away in the middle of the scene

    return LoopbackBridge


def _serve(host: str, port: int | None, parent: int | None = None
           ) -> int:  # pragma: no cover - runs in the child
    # The parent's pid as the parent said it (the command line), not os.getppid() read later:
    # a parent killed while this child starts would already have handed it to init.
    parent = os.getppid() if parent is None else parent
    if os.getppid() != parent:
        return 0  # the parent is already gone
    _quiet_logging()
    bridge_class = _bridge_class(host)
    try:
        bridge = bridge_class(host=host, port=port)
    except OSError as exc:
        print(f"cannot listen on {host}:{port}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    signal.signal(signal.SIGTERM, lambda *a: bridge.ioloop.add_callback_from_signal(
        bridge.ioloop.stop))

    def watch_parent() -> None:  # a parent killed hard (SIGKILL) must not leave us behind
        if os.getppid() != parent:
            # Nobody to tell and nothing to keep: leave now. Stopping the loop and returning
            # could wait on ZMQ's context, which lingers on unsent messages to the dead parent.
            os._exit(0)
        else:
            bridge.ioloop.call_later(1.0, watch_parent)

    bridge.ioloop.call_later(1.0, watch_parent)
    bridge.ioloop.start()
    return 0


def main(argv: list[str] | None = None) -> int:  # pragma: no cover - runs in the child
    """Entry point of the child process: ``--host H [--port P]``."""
    p = argparse.ArgumentParser(prog="python -m gimbalpin.viz.server")
    p.add_argument("--host", default="127.0.0.1")
    p.add_argument("--port", type=int, default=None)
    p.add_argument("--parent", type=int, default=None, help="the parent's pid (exit when gone)")
    a = p.parse_args(argv)
    return _serve(a.host, a.port, a.parent)
