"""Children under a memory cap and a deadline: a regression fails fast, never takes the machine.

``run(argv, cwd)`` runs ``python -m gimbalpin ARGV`` (or ``python -c CODE`` with ``code=``) in
a child whose address space is capped (RLIMIT_AS, set in the child before it starts) and which
is killed at a deadline; a blow-up then ends in a MemoryError, a crash or a timeout of that
child, which the test reports, instead of growing past the machine's memory.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
from pathlib import Path

#: Address space a child may take [bytes]: gimbalpin, Pinocchio and numpy need well under 1 GiB
#: (threads reserve more address space than they use).
MEMORY_CAP = 3 << 30
#: Seconds a child may take: each takes a second or two; a loaded machine, more.
DEADLINE = 120.0


def limit_memory(cap: int = MEMORY_CAP) -> None:
    """In the child, before it runs: cap its address space."""
    resource.setrlimit(resource.RLIMIT_AS, (cap, cap))


def run(argv: list[str], cwd: str | os.PathLike[str] | None = None, *, code: str | None = None,
        cap: int = MEMORY_CAP, timeout: float = DEADLINE, stdin: bytes | None = None,
        env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    """Run ``python -m gimbalpin *argv`` (or ``python -c code *argv``), capped (module doc)."""
    cmd = [sys.executable, "-c", code, *argv] if code is not None else [
        sys.executable, "-m", "gimbalpin", *argv]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=cwd,
                          input=None if stdin is None else stdin.decode(),
                          stdin=None if stdin is not None else subprocess.DEVNULL,
                          env={**os.environ, "GIMBALPIN_DEBUG": "", **(env or {})},
                          preexec_fn=lambda: limit_memory(cap))


def snapshot(folder: str | os.PathLike[str]) -> dict[str, bytes | str]:
    """Every entry under ``folder`` -> its bytes (a file), its kind (anything else)."""
    out: dict[str, bytes | str] = {}
    root = Path(folder)
    for p in sorted(root.rglob("*")):
        key = str(p.relative_to(root))
        if p.is_symlink():
            out[key] = f"link -> {os.readlink(p)}"
        elif p.is_file():
            out[key] = p.read_bytes()
        else:
            out[key] = "folder" if p.is_dir() else "special"
    return out


def one_line_refusal(r: subprocess.CompletedProcess[str], needle: str = "") -> str | None:
    """Why ``r`` is not the contract (exit 2, one line, no traceback, nothing on stdout)."""
    lines = r.stderr.strip().splitlines()
    if r.returncode != 2:
        return f"exit {r.returncode}: {r.stderr[-400:]!r}"
    if len(lines) != 1 or "Traceback" in r.stderr:
        return f"not one line: {r.stderr[-400:]!r}"
    if r.stdout:
        return f"stdout: {r.stdout[:200]!r}"
    if needle and needle not in lines[0]:
        return f"{needle!r} not in {lines[0]!r}"
    return None
