"""Optional packages (``gimbalpin.optional``): a missing one names the extra that brings it,
before anything runs, and every hint names an extra pyproject.toml defines."""

from __future__ import annotations

import re
import sys
import tomllib
from pathlib import Path

import pytest

from gimbalpin.cli import main
from gimbalpin.optional import EXTRAS

# ------------------------------------------------------- a missing package, in the commands


@pytest.mark.parametrize("module, argv, extra", [
    ("meshcat", ["view", "--html", "OUT/v.html"], None),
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
    hint = f"\"gimbalpin[{extra}]\"" if extra else f"\"{module}\" (part of gimbalpin's default"
    assert f"needs the package '{module}', which is not installed: pip install {hint}" in err, err
    assert list(out.iterdir()) == []


# -------------------------------------------------------- the hints, against pyproject.toml

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"
#: require()'s hint for a module EXTRAS does not list.
FALLBACK = "(any other module)"


def _name(requirement: str) -> str:
    """The distribution a requirement names, normalised (PEP 503): ``dask[array]>=1`` -> dask."""
    name = re.split(r"[\s\[<>=!~;(]", requirement.strip(), maxsplit=1)[0]
    return re.sub(r"[-_.]+", "-", name).lower()


def _extras() -> dict[str, set[str]]:
    """extra -> the distributions ``pip install "gimbalpin[extra]"`` brings beyond the core
    (``gimbalpin[a,b]`` in an extra expanded), read from pyproject.toml."""
    table = tomllib.loads(PYPROJECT.read_text())["project"]["optional-dependencies"]

    def brings(extra: str) -> set[str]:
        out = set()
        for req in table[extra]:
            inner = re.fullmatch(r"gimbalpin\[([^\]]*)\]", req.strip())
            for sub in inner.group(1).split(",") if inner else ():
                out |= brings(sub.strip())
            if not inner:
                out.add(_name(req))
        return out

    return {extra: brings(extra) for extra in table}


@pytest.mark.parametrize("module", [*sorted(EXTRAS), FALLBACK])
def test_every_install_hint_names_an_extra_that_brings_its_package(module):
    if not PYPROJECT.is_file():
        pytest.skip("not run from a checkout")
    package, extra = EXTRAS.get(module, (None, "all"))
    if extra is None:  # a package of the default install: the hint names it, not an extra
        core = {_name(r) for r in
                tomllib.loads(PYPROJECT.read_text())["project"]["dependencies"]}
        assert _name(package) in core, f"{module}: {package} is not a default dependency"
        return
    extras = _extras()
    assert extra in extras, f"{module}: the hint names gimbalpin[{extra}], which pyproject.toml " \
                            f"does not define (it has {sorted(extras)})"
    assert extras[extra], f"{module}: the hint names gimbalpin[{extra}], empty in pyproject.toml"
    if package is not None:
        assert _name(package) in extras[extra], \
            f"{module}: gimbalpin[{extra}] brings {sorted(extras[extra])}, not {package}"
