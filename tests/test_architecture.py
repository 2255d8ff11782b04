"""The house's rules, checked on the source: no import cycle, the floors, small modules, no
patched Rig, and a test tree laid out like the package.

Imports made inside functions count (they hide a cycle, they do not remove it); imports under
``if TYPE_CHECKING:`` do not (they never run).
"""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

import gimbalpin

ROOT = Path(gimbalpin.__file__).parent
MAX_LINES = 400


def _modules() -> dict[str, Path]:
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _runtime_nodes(tree: ast.AST):
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                stack.extend(child.orelse)
                continue
            stack.append(child)


def _root_exports() -> dict[str, str]:
    """name -> the module ``gimbalpin/__init__.py`` takes it from (``gp.camera_motion`` ->
    ``gimbalpin.motion.kinematics``); names it defines itself (``__version__``) are not here."""
    out = {}
    for node in ast.parse(MODULES["gimbalpin"].read_text()).body:
        if isinstance(node, ast.ImportFrom) and node.level == 1:
            module = ".".join(["gimbalpin"] + ([node.module] if node.module else []))
            for a in node.names:
                sub = f"{module}.{a.name}"
                out[a.asname or a.name] = sub if sub in MODULES else module
    return out


ROOT_EXPORTS = _root_exports()


def _imports(name: str, tree: ast.AST, is_package: bool):
    """(gimbalpin module, line) of each import in ``tree`` that runs, at any depth. A name taken
    from the package itself (``from gimbalpin import camera_motion``, ``from .. import x``) counts
    as the module the package takes it from; the package's own constants count as nothing."""
    package = name.split(".") if is_package else name.split(".")[:-1]
    for node in _runtime_nodes(tree):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            cands = [target] + [f"{target}.{a.name}" for a in node.names]
            if target == "gimbalpin":
                cands += [ROOT_EXPORTS[a.name] for a in node.names if a.name in ROOT_EXPORTS]
        elif isinstance(node, ast.Import):
            cands = [a.name for a in node.names]
        else:
            continue
        for c in cands:
            if c in MODULES and c != name and not name.startswith(c + ".") and "." in c:
                yield c, node.lineno


def import_graph() -> dict[str, set[str]]:
    """module -> the gimbalpin modules it imports (at any depth of its code, at run time)."""
    return {name: {c for c, _ in _imports(name, ast.parse(path.read_text()),
                                           path.name == "__init__.py")}
            for name, path in MODULES.items()}


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(edges):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle_anywhere():
    found = cycles(import_graph())
    assert not found, f"import cycles (function-level imports count): {found}"


def test_the_cycle_finder_finds_a_cycle_hidden_in_a_function():
    """The check can fail: a cycle made of one top-level and one function-level import."""
    edges = {"gimbalpin.a": {"gimbalpin.b"}, "gimbalpin.b": {"gimbalpin.a"}, "gimbalpin.c": set()}
    assert cycles(edges) == [["gimbalpin.a", "gimbalpin.b"]]
    tree = ast.parse("def f():\n    from .b import x\nif TYPE_CHECKING:\n    from .c import y\n")
    found = [n for n in _runtime_nodes(tree) if isinstance(n, ast.ImportFrom)]
    assert [n.module for n in found] == ["b"]


@pytest.mark.parametrize("name", sorted(MODULES))
def test_no_module_over_400_lines(name):
    n = len(MODULES[name].read_text().splitlines())
    assert n <= MAX_LINES, f"{name}: {n} lines (split it by concept)"


def test_no_module_sets_attributes_on_a_rig():
    """A cache belongs to the module that fills it: nothing assigns ``rig.<x>`` but the Rig."""
    offenders = []
    for name, path in MODULES.items():
        if name == "gimbalpin.model.rig":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            targets = []
            if isinstance(node, ast.Assign):
                targets = node.targets
            elif isinstance(node, ast.AugAssign | ast.AnnAssign):
                targets = [node.target]
            elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                  and node.func.id == "setattr" and node.args
                  and isinstance(node.args[0], ast.Name) and node.args[0].id == "rig"):
                offenders.append(f"{name}:{node.lineno} setattr(rig, ...)")
            for t in targets:
                if (isinstance(t, ast.Attribute) and isinstance(t.value, ast.Name)
                        and t.value.id in ("rig", "self.rig")):
                    offenders.append(f"{name}:{node.lineno} rig.{t.attr} = ...")
    assert not offenders, offenders


def test_import_gimbalpin_is_light_and_every_module_imports():
    import subprocess
    import sys

    code = ("import sys, gimbalpin; heavy = {'meshcat', 'yourdfpy', 'matplotlib', 'pyulog', "
            "'dask', 'mujoco', 'lxml'} & set(sys.modules); print(sorted(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout
    for name in MODULES:
        if name.endswith("__main__"):
            continue
        importlib.import_module(name)


# ------------------------------------------------------------------ the floors

#: The floors, bottom to top: a module imports modules of its own package and of lower floors,
#: never a higher floor nor another package of its own floor. Floor 0 (the top-level modules) is
#: in the order of their own imports (0.0 imports nothing of gimbalpin, 0.1 only 0.0, ...); each
#: subpackage is one package, whole. Where two packages share a floor, neither imports the other
#: (today: routes and sensor; viz and bench). cli, the top, imports bench and viz.
FLOORS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("0.0", ("conventions", "errors", "numerics", "rotations", "vectors")),
    ("0.1", ("optional", "checks")),
    ("0.2", ("io", "euler", "state", "plotting")),
    ("0.3", ("scenario",)),
    ("0.4", ("earth",)),
    ("1", ("model",)),
    ("2", ("configuration",)),
    ("3", ("motion",)),
    ("4", ("routes", "sensor")),
    ("4.5", ("uncertainty",)),
    ("5", ("flight",)),
    ("6.0", ("viz", "bench")),
    ("6.1", ("cli",)),
)
#: Outside the floors: the package (it imports the floors it exports) and ``python -m``. A module
#: on a floor imports neither.
OUTSIDE_FLOORS = ("gimbalpin", "gimbalpin.__main__")
#: Imports that break the floors and stay for now, each with its reason: (importer, imported).
#: Empty: today's code keeps every floor. An entry here is a debt, not a rule.
ALLOWED_ACROSS_FLOORS: frozenset[tuple[str, str]] = frozenset()

FLOOR_OF = {pkg: (rank, label) for rank, (label, pkgs) in enumerate(FLOORS) for pkg in pkgs}


def _package(module: str) -> str:
    """``gimbalpin.model.rig`` -> ``model``; ``gimbalpin.state`` -> ``state``."""
    return module.split(".")[1]


def floor_violations(edges: dict[str, dict[str, int]]) -> list[str]:
    """Each import (importer -> {imported: line}) that reaches up, across or outside the floors."""
    out = []
    for a in sorted(edges):
        if a in OUTSIDE_FLOORS:
            continue
        for b, line in sorted(edges[a].items()):
            where = f"{a} (line {line}) imports {b}"
            if (a, b) in ALLOWED_ACROSS_FLOORS:
                continue
            if b in OUTSIDE_FLOORS:
                out.append(f"{where}, which is outside the floors (it reaches every floor)")
                continue
            if _package(a) == _package(b) or not {_package(a), _package(b)} <= FLOOR_OF.keys():
                continue  # (a package on no floor: test_every_package_is_on_one_floor says so)
            (ra, la), (rb, lb) = FLOOR_OF[_package(a)], FLOOR_OF[_package(b)]
            if rb > ra:
                out.append(f"{where}: floor {la} ({_package(a)}) imports the higher floor "
                           f"{lb} ({_package(b)})")
            elif rb == ra:
                out.append(f"{where}: {_package(a)} imports {_package(b)}, another package of "
                           f"its own floor {la}")
    return out


def floor_edges() -> dict[str, dict[str, int]]:
    """module -> {imported gimbalpin module: the first line importing it} (as import_graph)."""
    out: dict[str, dict[str, int]] = {}
    for name, path in MODULES.items():
        out[name] = {}
        for c, line in _imports(name, ast.parse(path.read_text()), path.name == "__init__.py"):
            out[name].setdefault(c, line)
    return out


def test_every_package_is_on_one_floor():
    packages = {_package(m) for m in MODULES if m not in OUTSIDE_FLOORS}
    listed = [pkg for _, pkgs in FLOORS for pkg in pkgs]
    assert len(listed) == len(set(listed)), f"a package on two floors: {sorted(listed)}"
    unplaced = sorted(packages - set(listed))
    assert not unplaced, f"put {unplaced} on a floor in FLOORS (tests/test_architecture.py)"
    gone = sorted(set(listed) - packages)
    assert not gone, f"FLOORS names a package that is gone: {gone}"


def test_no_module_imports_a_higher_floor():
    found = floor_violations(floor_edges())
    assert not found, "imports against the floors (function-level imports count):\n" + \
        "\n".join(found)


def test_the_allowed_imports_across_floors_still_exist():
    edges = floor_edges()
    stale = sorted((a, b) for a, b in ALLOWED_ACROSS_FLOORS if b not in edges.get(a, {}))
    assert not stale, f"remove from ALLOWED_ACROSS_FLOORS (no longer imported): {stale}"


def test_the_floor_check_finds_an_import_up_across_and_through_the_package():
    """The check can fail: an import of a higher floor (in a function), between two packages of
    one floor, of a name the package re-exports from a higher floor, and of ``python -m``."""
    edges = {"gimbalpin.motion.kinematics": {"gimbalpin.model.rig": 3},  # down: fine
             "gimbalpin.model.rig": {"gimbalpin.motion.points": 7},
             "gimbalpin.routes.check": {"gimbalpin.sensor.aim": 9},
             "gimbalpin.state": {"gimbalpin.errors": 1, "gimbalpin.__main__": 2}}
    found = floor_violations(edges)
    assert len(found) == 3, found
    assert found[0].startswith("gimbalpin.model.rig (line 7) imports gimbalpin.motion.points: "
                               "floor 1 (model) imports the higher floor 3 (motion)"), found
    assert "routes imports sensor, another package of its own floor 4" in found[1], found
    assert "outside the floors" in found[2], found
    tree = ast.parse("def f():\n    from .. import camera_motion, __version__\n")
    assert list(_imports("gimbalpin.model.rig", tree, False)) == [
        ("gimbalpin.motion.kinematics", 2)]


# ------------------------------------------------------------------ the test tree

TESTS = Path(__file__).resolve().parent


def test_the_test_tree_is_laid_out_like_the_package():
    """tests/<subpackage>/ (tests/core/ for the top-level modules), shared helpers at the top;
    pytest imports test files by their name from folders without ``__init__.py`` (so that
    ``from conftest import`` works everywhere), so no two test files share a name."""
    subpackages = {p.name for p in ROOT.iterdir() if (p / "__init__.py").is_file()}
    folders = {p.name for p in TESTS.iterdir() if p.is_dir() and p.name[0] not in "._"}
    assert folders <= subpackages | {"core"}, \
        f"test folders that are no subpackage of gimbalpin: {sorted(folders - subpackages)}"
    names = [p.name for p in TESTS.rglob("test_*.py")]
    twice = sorted({n for n in names if names.count(n) > 1})
    assert not twice, f"test files named alike in two folders (rename one): {twice}"
    assert not list(TESTS.rglob("__init__.py")), "an __init__.py in tests/ breaks 'from conftest'"


def test_every_exception_and_warning_class_is_in_errors_py():
    """Issue 16: one module defines gimbalpin's exceptions and warnings (gimbalpin.errors)."""
    src = Path(gimbalpin.__file__).parent
    found = []
    for path in sorted(src.rglob("*.py")):
        if path.name == "errors.py" and path.parent == src:
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef):
                bases = {b.id if isinstance(b, ast.Name) else getattr(b, "attr", "")
                         for b in node.bases}
                if any(b.endswith(("Error", "Warning", "Exception")) for b in bases):
                    found.append(f"{path.relative_to(src)}: {node.name}")
    assert not found, found
