"""Headless Chromium for screenshots of the viewer (tests, the README's picture).

Started as FIELD-NOTES prescribes for this kind of machine: ``--headless --no-sandbox
--enable-unsafe-swiftshader --use-angle=swiftshader`` (WebGL in software), no background
networking, a fresh ``--user-data-dir`` each time.
"""

from __future__ import annotations

import contextlib
import shutil
import subprocess
import tempfile
from pathlib import Path
from typing import Any

from ..errors import BrowserError

__all__ = ["BrowserError", "HeadlessBrowser", "find_chromium", "screenshot"]

_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
    "--use-angle=swiftshader", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--disable-dev-shm-usage", "--hide-scrollbars", "--mute-audio",
]


def find_chromium() -> str | None:
    """Path of a Chromium (Debian's ``chromium``) or Chrome binary, or None."""
    for name in ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _binary() -> str:
    path = find_chromium()
    if path is None:
        raise BrowserError("no Chromium found (on Debian: apt-get install chromium)")
    return path


def screenshot(url: str | Path, out: str | Path, size: tuple[int, int] = (800, 600),
               virtual_time_ms: int = 5000, timeout: float = 180.0) -> Path:
    """Load ``url`` (or a local HTML file) in headless Chromium and save a PNG screenshot.

    Args:
        url: a URL, or the path of an HTML file.
        out: the PNG to write.
        size: window (width, height) [px].
        virtual_time_ms: virtual time the page runs before the shot [ms] (animations advance
            with it).
        timeout: wall-clock limit [s].

    Raises:
        BrowserError: no Chromium, or it failed to write the picture.
    """
    target = Path(url).resolve().as_uri() if Path(str(url)).exists() else str(url)
    out = Path(out)
    with tempfile.TemporaryDirectory(prefix="gimbalpin-chromium-") as profile:
        cmd = [_binary(), *_FLAGS, f"--user-data-dir={profile}",
               f"--window-size={size[0]},{size[1]}", f"--virtual-time-budget={virtual_time_ms}",
               f"--screenshot={out}", target]
        try:
            proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise BrowserError(f"Chromium took more than {timeout:.0f} s on {target}") from None
    if not out.is_file():
        last = next((s for s in reversed(proc.stderr.splitlines()) if s.strip()), "")
        raise BrowserError(f"Chromium wrote no screenshot of {target}: {last}")
    return out


class HeadlessBrowser:
    """A headless Chromium that keeps a page open (to be a live viewer's client).

    Use as a context manager; the browser and its profile are removed on exit.
    """

    def __init__(self, url: str, size: tuple[int, int] = (800, 600)) -> None:
        self.url = url
        self.size = size
        self.process: subprocess.Popen[bytes] | None = None
        self._profile: tempfile.TemporaryDirectory[str] | None = None

    def __enter__(self) -> HeadlessBrowser:
        self._profile = tempfile.TemporaryDirectory(prefix="gimbalpin-chromium-")
        cmd = [_binary(), *_FLAGS, f"--user-data-dir={self._profile.name}",
               f"--window-size={self.size[0]},{self.size[1]}", self.url]
        self.process = subprocess.Popen(cmd, stdout=subprocess.DEVNULL,
                                        stderr=subprocess.DEVNULL, start_new_session=True)
        return self

    def __exit__(self, *exc: Any) -> None:
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:  # pragma: no cover
                self.process.kill()
                self.process.wait()
        if self._profile is not None:
            with contextlib.suppress(OSError):
                self._profile.cleanup()
