"""A viewer that cannot be stopped from outside: after 10,000 bad requests and 1,000 websocket
connections dropped in the middle of a scene, the server still answers (its page, and the ZMQ
commands a drawing program waits on), and what it wrote stays bounded.

Before the fix, the server child wrote a line per request (and a traceback per dropped
websocket) into a pipe its parent never read: about 1,500 short 404s, or 30 dropped websockets,
filled the pipe and froze the server. Loopback only; every loop is bounded and stops by itself,
every socket has a timeout."""

from __future__ import annotations

import http.client
import os
import socket
import struct
import time

import pytest

pytest.importorskip("meshcat")
zmq = pytest.importorskip("zmq")

from gimbalpin.budgets import MAX_SERVER_LOG_LINES  # noqa: E402
from gimbalpin.viz.server import ViewerServer  # noqa: E402

BAD_REQUESTS = 10_000
DROPPED_WEBSOCKETS = 1_000
TIMEOUT = 10.0  # [s] for any one answer


def _port(url: str) -> int:
    return int(url.split(":")[2].split("/")[0])


def _zmq_ok(zmq_url: str, frames: list[bytes]) -> bytes:
    ctx = zmq.Context.instance()
    s = ctx.socket(zmq.REQ)
    s.setsockopt(zmq.RCVTIMEO, int(TIMEOUT * 1000))
    s.setsockopt(zmq.SNDTIMEO, int(TIMEOUT * 1000))
    s.setsockopt(zmq.LINGER, 0)
    try:
        s.connect(zmq_url)
        s.send_multipart(frames)
        return s.recv()
    finally:
        s.close()


def _scene(zmq_url: str, objects: int = 120, size: int = 4096) -> None:
    """A scene of many objects (what a new websocket is sent first, one message each)."""
    for k in range(objects):
        assert _zmq_ok(zmq_url, [b"set_object", f"/meshcat/o{k}".encode(),
                                 os.urandom(size)]) == b"ok"


def _page_answers(port: int) -> bool:
    conn = http.client.HTTPConnection("127.0.0.1", port, timeout=TIMEOUT)
    try:
        conn.request("GET", "/static/")
        r = conn.getresponse()
        return r.status == 200 and b"meshcat" in r.read().lower()
    finally:
        conn.close()


def _bad_requests(port: int, n: int) -> None:
    """n requests that fail: 404s on kept-alive connections, malformed ones, cut ones."""
    done = 0
    conn = None
    while done < n:
        k = done % 50
        if k == 49:  # a malformed request line, then the connection dropped
            with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT) as s:
                s.sendall(b"\x00\xffGARBAGE / HTTP/9.9\r\n\r\n")
            done += 1
            continue
        if k == 48:  # a request cut off mid-header
            with socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT) as s:
                s.sendall(b"GET /static/ HTTP/1.1\r\nHost: x")
            done += 1
            continue
        if conn is None:
            conn = http.client.HTTPConnection("127.0.0.1", port, timeout=TIMEOUT)
        conn.request("GET", f"/no/such/page/{done}")
        r = conn.getresponse()
        r.read()
        assert r.status == 404
        done += 1
        if r.getheader("Connection", "").lower() == "close":
            conn.close()
            conn = None
    if conn is not None:
        conn.close()


HANDSHAKE = ("GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
             "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
             "Sec-WebSocket-Version: 13\r\n\r\n")


def _dropped_websockets(port: int, n: int) -> int:
    """n websockets that open, take the start of the scene, and vanish (a reset)."""
    upgraded = 0
    for k in range(n):
        s = socket.create_connection(("127.0.0.1", port), timeout=TIMEOUT)
        try:
            s.sendall(HANDSHAKE.format(port=port).encode())
            got = b""
            while b"\r\n\r\n" not in got and len(got) < 4096:
                chunk = s.recv(4096)
                if not chunk:
                    break
                got += chunk
            upgraded += got.startswith(b"HTTP/1.1 101")
            if k % 2:
                s.recv(1 + k % 700)  # some of the scene, not all of it
        finally:
            s.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
            s.close()  # a reset, in the middle of the scene
    return upgraded


def test_the_viewer_keeps_answering_after_bad_requests_and_dropped_websockets():
    with ViewerServer() as server:
        port = _port(server.web_url)
        assert server.host == "127.0.0.1"
        _scene(server.zmq_url)
        assert _page_answers(port)
        start = time.monotonic()
        _bad_requests(port, BAD_REQUESTS)
        assert _page_answers(port), "the server froze after the bad requests"
        assert _dropped_websockets(port, DROPPED_WEBSOCKETS) == DROPPED_WEBSOCKETS
        assert _page_answers(port), "the server froze after the dropped websockets"
        # the drawing program's commands still get their replies (with no viewer connected,
        # and with one that connects and reads the whole scene)
        assert _zmq_ok(server.zmq_url, [b"set_transform", b"/meshcat/o1", os.urandom(64)]) == b"ok"
        assert _zmq_ok(server.zmq_url, [b"url"]).startswith(b"http://127.0.0.1:")
        assert server.process.poll() is None
        elapsed = time.monotonic() - start
        errors = server.errors
        assert len(errors) <= MAX_SERVER_LOG_LINES + 10, (len(errors), errors[-3:])
        assert all(len(line) < 400 for line in server.output), "one short line per error"
    assert server.process.poll() is not None
    print(f"{BAD_REQUESTS} bad requests and {DROPPED_WEBSOCKETS} dropped websockets in "
          f"{elapsed:.1f} s; {len(errors)} error lines kept")


def test_the_child_writes_one_bounded_line_per_error():
    import logging

    from gimbalpin.viz.server_child import OneLineLog

    written = []
    handler = OneLineLog(limit=3)
    handler._write = written.append  # type: ignore[method-assign]
    log = logging.getLogger("test.viewer")
    log.addHandler(handler)
    log.propagate = False
    try:
        for k in range(2000):
            try:
                raise ValueError(f"bad\nrequest {k}")
            except ValueError:
                log.exception("Uncaught exception GET /x")
    finally:
        log.removeHandler(handler)
    assert written[:3] == [f"gimbalpin viewer: error: Uncaught exception GET /x: ValueError: "
                           f"bad request {k}" for k in range(3)]
    assert all("\n" not in w for w in written)
    assert len(written) <= 3 + 5  # then one line now and then saying how many were left out
    assert written[-1].endswith("1000 more error(s) left out")
