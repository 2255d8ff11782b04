"""The command-line tests' few shared steps: a JSON file written, a command's JSON read back, a
refusal checked to be one line (no traceback) naming what it should."""

from __future__ import annotations

import json

from gimbalpin.cli import main


def write(tmp_path, data, name="s.json"):
    """``data`` (JSON-able, or a string as it is) written to ``tmp_path / name``; its path."""
    path = tmp_path / name
    path.write_text(data if isinstance(data, str) else json.dumps(data))
    return str(path)


def run_json(capsys, argv):
    """The command's standard output as JSON, after it exits 0."""
    assert main(argv) == 0, capsys.readouterr().err
    return json.loads(capsys.readouterr().out)


def one_line_error(capsys, argv, *words):
    """The command exits 2 with one line on stderr, no traceback, holding every word."""
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err, err
    assert all(w in err for w in words), err
    return err
