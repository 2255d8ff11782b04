"""Old module paths of gimbalpin 0.1, kept working for this version with a warning.

Version 0.2 groups the modules by concept (README, "Development"). ``import gimbalpin.optics``
and ``gimbalpin.optics`` (attribute access) still work: they warn, naming the new module, and
give that module itself (the same object, so nothing is defined twice). The table below is the
one list of the renames.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import sys
import warnings
from types import ModuleType
from typing import Any

from .errors import GimbalpinDeprecationWarning

__all__ = ["MOVED_MODULES", "install", "moved_module"]

#: old module (under ``gimbalpin.``) -> its new home.
MOVED_MODULES: dict[str, str] = {
    "batch": "gimbalpin.motion.batch",
    "check": "gimbalpin.routes.check",
    "composition": "gimbalpin.routes.composition",
    "config": "gimbalpin.model.config",
    "derivation": "gimbalpin.routes.derivation",
    "distributed": "gimbalpin.motion.distributed",
    "gimbal_attitude": "gimbalpin.flight.mavlink",
    "kinematics": "gimbalpin.motion.kinematics",
    "optics": "gimbalpin.motion.optics",
    "pipeline": "gimbalpin.motion.pipeline",
    "plots": "gimbalpin.flight.plots",
    "points": "gimbalpin.motion.points",
    "replay": "gimbalpin.flight.replay",
    "rig": "gimbalpin.model",
    "stabilizer": "gimbalpin.configuration",
    "urdf_tools": "gimbalpin.model.build",
    "urdfio": "gimbalpin.model.urdf_io",
}

#: modules the top-level package exposes as attributes without a warning (still current).
CURRENT_ATTRIBUTES = {"derivation"}


def moved_module(old: str, stacklevel: int = 3) -> ModuleType:
    """Import the new home of ``gimbalpin.<old>``, warning that the old path is deprecated."""
    new = MOVED_MODULES[old]
    warnings.warn(f"gimbalpin.{old} is deprecated and will be removed; use {new}",
                  GimbalpinDeprecationWarning, stacklevel=stacklevel)
    return importlib.import_module(new)


class _Alias(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds ``gimbalpin.<old>`` and loads it as the new module object."""

    def find_spec(self, fullname: str, path: Any = None,
                  target: Any = None) -> importlib.machinery.ModuleSpec | None:
        prefix, _, old = fullname.partition(".")
        if prefix != "gimbalpin" or old not in MOVED_MODULES:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        module = moved_module(spec.name.split(".", 1)[1], stacklevel=6)
        self._specs[id(module)] = module.__spec__  # importlib overwrites it next
        return module

    def exec_module(self, module: ModuleType) -> None:
        """Nothing to execute (it is the new module); give it back its own spec."""
        module.__spec__ = self._specs.pop(id(module), module.__spec__)

    def __init__(self) -> None:
        self._specs: dict[int, Any] = {}


_FINDER = _Alias()


def install() -> None:
    """Put the alias finder on ``sys.meta_path`` (once)."""
    if _FINDER not in sys.meta_path:
        sys.meta_path.append(_FINDER)
