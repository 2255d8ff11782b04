"""Optional packages (``gimbalpin.optional``): a missing one names the extra that brings it,
before anything runs, and every hint names an extra pyproject.toml defines."""

from __future__ import annotations

import sys

import pytest

from gimbalpin.cli import main
from gimbalpin.optional import EXTRAS

# ------------------------------------------------------------------ missing packages, bench


@pytest.mark.parametrize("module, argv, extra", [
    ("meshcat", ["view", "--html", "OUT/v.html"], "viz"),
    ("matplotlib", ["series", "CSV", "--point", "1", "0", "0", "--out", "OUT/o.csv", "--plot",
                    "OUT/o.png"], "plot"),
    ("pyulog", ["replay", "LOG", "--point", "1", "0", "0", "--out", "OUT/o.csv"], "replay"),
    ("matplotlib", ["bench", "--quick", "--plot", "OUT/b.png"], "plot"),
])
def test_a_missing_package_names_its_extra_before_anything_runs(tmp_path, capsys, monkeypatch,
                                                                module, argv, extra):
    from gimbalpin.bench import runner
    from gimbalpin.flight.series import STATE_COLUMNS

    csv = tmp_path / "s.csv"
    csv.write_text(",".join(STATE_COLUMNS) + "\n0,0,0,30,0,0,0,1,1,0,0,0,0,0,0,0.5,0,0\n")
    log = tmp_path / "x.ulg"
    log.write_bytes(b"ULog\x01\x12\x35\x01" + bytes(8))
    out = tmp_path / "out"
    out.mkdir()
    argv = [str(csv) if a == "CSV" else str(log) if a == "LOG" else a.replace("OUT", str(out))
            for a in argv]
    monkeypatch.setitem(sys.modules, module, None)  # import fails, as if not installed
    monkeypatch.setattr(runner, "run_suite", lambda **k: pytest.fail("ran without the package"))
    assert main(argv) == 2
    o, err = capsys.readouterr()
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert f"needs the package '{module}', which is not installed: pip install " \
           f"\"gimbalpin[{extra}]\"" in err, err
    assert list(out.iterdir()) == []


def test_every_optional_package_names_its_own_extra():
    assert EXTRAS["pymavlink"][1] == "mavlink" and EXTRAS["numba"][1] == "fast"
    assert EXTRAS["mujoco"][1] == "bench" and EXTRAS["distributed"][1] == "dask"
