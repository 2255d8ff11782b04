"""The house's rules, checked on the source: no import cycle, small modules, no patched Rig.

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


def import_graph() -> dict[str, set[str]]:
    """module -> the gimbalpin modules it imports (at any depth of its code, at run time)."""
    edges: dict[str, set[str]] = {m: set() for m in MODULES}
    for name, path in MODULES.items():
        package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        for node in _runtime_nodes(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                if node.level:
                    base = package[: len(package) - (node.level - 1)]
                    target = ".".join(base + ([node.module] if node.module else []))
                else:
                    target = node.module or ""
                cands = [target] + [f"{target}.{a.name}" for a in node.names]
            elif isinstance(node, ast.Import):
                cands = [a.name for a in node.names]
            else:
                continue
            edges[name] |= {c for c in cands if c in MODULES and c != name
                            and not name.startswith(c + ".") and "." in c}
    return edges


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
