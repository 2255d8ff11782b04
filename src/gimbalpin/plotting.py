"""How gimbalpin draws: matplotlib (optional), headless, each figure in the format its name says.

The one home of what every figure shares; what each one draws stays with its job
(:mod:`gimbalpin.flight.plots`, :mod:`gimbalpin.flight.track_plot`,
:mod:`gimbalpin.sensor.flow_plot`, the benchmark's plot in :mod:`gimbalpin.bench.runner`).

* :func:`plot_format` checks, before anything is computed, that matplotlib is installed and
  can write a name's format (its suffix: ``.png``, ``.pdf``, ``.svg``, ...; none: PNG), so that
  a command refuses ``--plot f.xyz`` up front and writes a PDF where the name says ``.pdf``.
* :func:`pyplot` gives ``matplotlib.pyplot`` on the headless Agg backend (no display needed).
* :func:`save` writes a figure in that format and closes it.

matplotlib is an optional extra (``pip install "gimbalpin[plot]"``); a missing one is a
:class:`~gimbalpin.errors.MissingDependencyError` naming the extra (:mod:`gimbalpin.optional`).
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from .errors import InvalidInputError
from .optional import require

__all__ = ["plot_format", "pyplot", "save"]


def plot_format(path: str | os.PathLike[str], what: str = "--plot") -> str:
    """The format matplotlib writes ``path`` in (its suffix, else ``"png"``), checked first.

    Raises:
        MissingDependencyError: matplotlib is not installed (``gimbalpin[plot]``).
        InvalidInputError: matplotlib cannot write that format (the message lists those it
            can).
    """
    require("matplotlib", what)
    from matplotlib.backend_bases import FigureCanvasBase

    fmt = Path(path).suffix[1:].lower() or "png"
    formats = FigureCanvasBase.get_supported_filetypes()
    if fmt not in formats:
        raise InvalidInputError(what, f"a file name ending in one of {sorted(formats)}",
                                repr(os.fspath(path)))
    return fmt


def pyplot(what: str) -> Any:
    """``matplotlib.pyplot`` on the Agg backend (headless), for ``what`` (named if missing).

    Raises:
        MissingDependencyError: matplotlib is not installed (``gimbalpin[plot]``).
    """
    require("matplotlib", what).use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: str | os.PathLike[str], *, dpi: int = 100,
         fmt: str | None = None) -> Path:
    """Write a figure to ``path`` in ``fmt`` (default: the format its name says) and close it.

    Returns:
        The path written.
    """
    import matplotlib.pyplot as plt

    try:
        fig.savefig(path, dpi=dpi, format=fmt or plot_format(path))
    finally:
        plt.close(fig)
    return Path(path)
