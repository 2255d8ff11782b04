"""The house's layout: old module paths keep working (warned) and give the new module itself."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

from gimbalpin._legacy import MOVED_MODULES


@pytest.mark.parametrize("old", sorted(MOVED_MODULES))
def test_old_module_path_warns_and_is_the_new_module(old):
    code = (
        "import importlib, warnings\n"
        "with warnings.catch_warnings(record=True) as caught:\n"
        "    warnings.simplefilter('always')\n"
        f"    mod = importlib.import_module('gimbalpin.{old}')\n"
        f"new = importlib.import_module({MOVED_MODULES[old]!r})\n"
        "assert mod is new, (mod, new)\n"
        "assert new.__spec__.name == new.__name__, new.__spec__\n"
        "msgs = [str(w.message) for w in caught if issubclass(w.category, DeprecationWarning)]\n"
        f"assert any({MOVED_MODULES[old]!r} in m for m in msgs), msgs\n"
    )
    # a fresh interpreter: the first import of the old path is the one that must warn
    subprocess.run([sys.executable, "-c", code], check=True)


def test_attribute_access_to_an_old_module_warns():
    import gimbalpin as gp

    with pytest.warns(DeprecationWarning, match="gimbalpin.motion.optics"):
        mod = gp.optics
    assert mod is importlib.import_module("gimbalpin.motion.optics")
    with pytest.raises(AttributeError, match="no attribute 'no_such_thing'"):
        gp.no_such_thing  # noqa: B018
