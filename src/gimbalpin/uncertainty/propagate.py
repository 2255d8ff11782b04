"""First-order propagation: Sigma_out = J Sigma_in J^T, and the error budget.

The blocks' errors are independent (:mod:`.inputs`), so the output covariance is the sum of
each block's contribution J_b Sigma_b J_b^T (J_b: the Jacobian's columns of block b): the
error budget, which sums to the total by construction (the tests check it to rounding). A
block the result does not depend on has no columns; a block the errors do not give
contributes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .chain import Layout
from .inputs import InputErrors

__all__ = ["Propagated", "propagate"]


@dataclass(frozen=True, eq=False)
class Propagated:
    """An output's value, Jacobian, first-order covariance and error budget.

    Attributes:
        names: the output's components (e.g. ``("u", "v")``), their units in ``units``.
        value: (m,) the output at the given inputs.
        jacobian: (m, k) d output / d inputs (the layout's columns, SI units).
        layout: where each input block's columns are.
        covariance: (m, m) first-order covariance (units of ``names`` squared).
        budget: input block -> (m, m) its contribution; they sum to ``covariance``.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    value: np.ndarray
    jacobian: np.ndarray
    layout: Layout
    covariance: np.ndarray
    budget: dict[str, np.ndarray]

    @property
    def std(self) -> np.ndarray:
        """(m,) standard deviations."""
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    def dominant(self) -> tuple[str | None, ...]:
        """Per component, the block of the largest variance contribution (None: no error)."""
        out: list[str | None] = []
        for i in range(len(self.names)):
            best = max(self.budget, key=lambda b: self.budget[b][i, i], default=None)
            out.append(best if best is not None and self.budget[best][i, i] > 0 else None)
        return tuple(out)

    def share(self) -> dict[str, np.ndarray]:
        """Block -> (m,) its fraction of each component's variance (they sum to 1)."""
        var = np.diag(self.covariance)
        with np.errstate(divide="ignore", invalid="ignore"):
            return {b: np.where(var > 0, np.diag(c) / var, 0.0) for b, c in self.budget.items()}

    def to_dict(self) -> dict[str, Any]:
        """The covariance, the standard deviations and the budget, for JSON."""
        share = self.share()
        return {
            "components": list(self.names), "units": list(self.units),
            "std": self.std.tolist(), "covariance": self.covariance.tolist(),
            "budget": {b: {"variance": np.diag(c).tolist(), "share": share[b].tolist()}
                       for b, c in self.budget.items()},
            "dominant": list(self.dominant()),
        }


def propagate(names: tuple[str, ...], units: tuple[str, ...], value: Any, jacobian: Any,
              layout: Layout, errors: InputErrors) -> Propagated:
    """The first-order covariance and budget of an output (module docstring).

    Args:
        names: the output's components.
        units: their units.
        value: (m,) the output.
        jacobian: (m, k) its derivatives in ``layout``'s columns.
        layout: the columns' blocks.
        errors: the inputs' covariances (blocks outside the layout are ignored).
    """
    J = np.asarray(jacobian, dtype=float)
    m = J.shape[0]
    budget: dict[str, np.ndarray] = {}
    total = np.zeros((m, m))
    for name, (start, size) in layout.blocks.items():
        if name not in errors:
            continue
        Jb = J[:, start:start + size]
        c = Jb @ errors.sized(name, size) @ Jb.T
        c = 0.5 * (c + c.T)
        budget[name] = c
        total += c
    return Propagated(tuple(names), tuple(units), np.asarray(value, dtype=float), J, layout,
                      total, budget)


def relative_frobenius(a: np.ndarray, b: np.ndarray) -> float:
    """|a - b|_F / |b|_F (inf where b is zero and a is not)."""
    nb = float(np.linalg.norm(b))
    d = float(np.linalg.norm(np.asarray(a) - np.asarray(b)))
    return d / nb if nb > 0 else (0.0 if d == 0 else math.inf)
