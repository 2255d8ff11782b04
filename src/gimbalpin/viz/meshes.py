"""Which mesh files the viewer can load: a file that exists but is not a mesh becomes a box.

A URDF's mesh reference may name a file that exists but is no mesh (a text file called
``hull.stl``, a truncated download) or is far too large. Pinocchio's geometry loader (coal, with
assimp) raises on the first such file, which would end the whole drawing. :class:`MeshProbe`
loads each mesh once, before Pinocchio does, with coal's cached loader, and reports the ones
that fail; :func:`gimbalpin.urdfio.resolve_meshes_for_drawing` draws those as placeholder boxes
with a :class:`~gimbalpin.urdfio.MissingMeshWarning`, and Pinocchio is handed the same loader,
so a good mesh is read only once. Folders, devices and named pipes never get this far: they are
not regular files, so they count as missing.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["MAX_MESH_BYTES", "MeshProbe"]

#: Largest mesh file the viewer loads [bytes]; a larger one is drawn as a placeholder.
MAX_MESH_BYTES = 200 << 20


def _coal() -> Any:
    try:
        import coal  # Pinocchio's collision library (pin >= 3.4 depends on it)
    except ImportError:  # pragma: no cover - declared with pin
        return None
    return coal


class MeshProbe:
    """Loads mesh files with coal's cached mesh loader and says why one cannot be loaded.

    Attributes:
        loader: the ``CachedMeshLoader`` to hand to ``pin.buildGeomFromUrdfString`` (None where
            neither coal nor hpp-fcl is installed; then nothing is checked).
    """

    def __init__(self, max_bytes: int = MAX_MESH_BYTES) -> None:
        coal = _coal()
        self.loader = coal.CachedMeshLoader() if coal is not None else None
        self.max_bytes = max_bytes

    def __call__(self, path: Path, scale: tuple[float, float, float] = (1.0, 1.0, 1.0),
                 ) -> str | None:
        """Why the mesh at ``path`` cannot be drawn, or None if it loads (then it is cached)."""
        try:
            size = os.stat(path).st_size
        except OSError as exc:
            return f"cannot be read ({exc.strerror or exc})"
        if size > self.max_bytes:
            return f"is {size} bytes, larger than the viewer's limit ({self.max_bytes} bytes)"
        if self.loader is None:  # pragma: no cover - coal comes with Pinocchio
            return None
        try:
            self.loader.load(str(path), np.asarray(scale, dtype=float))
        except Exception as exc:  # coal raises ValueError, with assimp's reason inside
            text = " ".join(str(exc).split())
            reason = text.split("message:", 1)[-1].split(" Hint:", 1)[0].strip()
            return reason or type(exc).__name__
        return None
