"""One owner of each rig's derived state: the rig's :class:`Engine`, and the :class:`Rig` itself.

A :class:`Rig` is its model (:class:`~gimbalpin.model.rig.RigModel`: what the URDF and the rig
file say, read-only) plus one :class:`Engine`, built on first use and held by the rig: the
configuration solver (:mod:`gimbalpin.configuration`), the batch path's chain
(:mod:`.batch`), the gimbal's chain (:mod:`.gimbal`) and the engine's own Pinocchio ``Data``.
Every path and job asks the rig's engine; nothing else keeps state per rig, and no library
function writes a ``Data`` its caller holds (a :class:`~gimbalpin.motion.pipeline.Pipeline`
owns its own). A rig, like Pinocchio's ``Data``, is not thread-safe: give each thread its own
(``rig.copy()``: the same read-only model, a new engine).
"""

from __future__ import annotations

import copy as _copy
from collections.abc import Callable
from functools import cached_property
from typing import Any

from ..configuration import ConfigurationSolver, HeadSolver, JointSolution, solver_for
from ..configuration.head_solver import TWO_AXIS_ONLY as _TWO_AXIS_ONLY
from ..errors import InvalidInputError, RigError
from ..model.rig import RigModel
from ..state import State, StateBatch
from .batch import BatchChain
from .gimbal import GimbalChain

__all__ = ["Engine", "Rig", "configure"]


class Engine:
    """One rig's derived state (module docstring).

    Args:
        rig: the rig's model (read, never changed).

    Attributes:
        model: the rig's ``pinocchio.Model`` (shared, read-only).
        data: this engine's own ``pinocchio.Data``: the reference path, the frame poses and
            the gimbal's Jacobians run on it (one call at a time).
        solver: the :class:`~gimbalpin.configuration.ConfigurationSolver` (the note's
            stabilizer + 2-axis gimbal) or :class:`~gimbalpin.configuration.HeadSolver` (a
            3-axis head), as ``rig.head`` says.
    """

    def __init__(self, rig: RigModel) -> None:
        self._rig = rig
        self.model = rig.model
        self.data = rig.model.createData()
        self.solver: ConfigurationSolver | HeadSolver = solver_for(rig)
        self._derived: dict[str, Any] = {}

    def derived(self, key: str, build: Callable[[], Any]) -> Any:
        """What a higher floor derives from this rig (e.g. the aim's screws): ``build()``, once."""
        return self._derived[key] if key in self._derived else self._derived.setdefault(
            key, build())

    def __repr__(self) -> str:
        return f"Engine({self._rig.source or 'in-memory model'!r}, mode={self.solver.mode!r})"

    @cached_property
    def chain(self) -> BatchChain:
        """The batch path's chain (:class:`~gimbalpin.motion.batch.BatchChain`), built once."""
        return BatchChain(self._rig, self.solver)

    @cached_property
    def gimbal(self) -> GimbalChain:
        """The gimbal's chain (:class:`~gimbalpin.motion.gimbal.GimbalChain`), on :attr:`data`.

        Raises:
            RigError: on a 3-axis head (the 2-axis aim's chain; a head's aim is
                :mod:`gimbalpin.sensor.head_aim`).
        """
        if self._rig.head == "3-axis":
            raise RigError(_TWO_AXIS_ONLY)
        return GimbalChain(self._rig, self.solver, self.data)


class Rig(RigModel):
    """A UAV + stabilizer + gimbal + camera: the rig's model and its engine.

    Load one with :meth:`default`, :meth:`from_config`, :meth:`from_urdf` or
    :meth:`from_urdf_string` (:class:`~gimbalpin.model.rig.RigModel` documents the model's
    attributes and the Pinocchio layout of q and v). :attr:`engine` holds everything derived
    from it (module docstring).
    """

    @cached_property
    def engine(self) -> Engine:
        """This rig's :class:`Engine`, built on first use."""
        return Engine(self)

    def copy(self) -> Rig:
        """The same (read-only) model with a new engine (its own Data): one per thread."""
        new = _copy.copy(self)
        new.__dict__.pop("engine", None)
        return new


def _as_rig(rig: Any) -> Rig:
    if not isinstance(rig, Rig):
        raise InvalidInputError("rig", "a gimbalpin.Rig (Rig.default(), Rig.from_config(...))",
                                type(rig).__name__)
    return rig


def configure(rig: Rig, states: State | StateBatch, *, limits: str | None = None
              ) -> JointSolution:
    """The role joints' angles and rates for one state or N states (the configuration core).

    Args:
        rig: the rig.
        states: a :class:`~gimbalpin.state.State` (a solution of one) or a
            :class:`~gimbalpin.state.StateBatch`.
        limits: the limit policy, ``"raise"``, ``"clamp"`` or ``"ignore"`` (None: the rig's;
            :mod:`gimbalpin.configuration.solver`).

    Returns:
        A :class:`~gimbalpin.configuration.JointSolution` ((N,) arrays per joint role).

    Raises:
        InvalidInputError: ``states`` is neither a State nor a StateBatch.
        SingularityError: a state at the stabilizer's singularity (``error.index``: which).
        JointLimitError: a gimbal joint beyond its limits with the ``"raise"`` policy.
    """
    rig = _as_rig(rig)
    if isinstance(states, State):
        states = StateBatch.from_states([states])
    elif not isinstance(states, StateBatch):
        raise InvalidInputError("states", "a gimbalpin.State or gimbalpin.StateBatch",
                                type(states).__name__)
    return rig.engine.solver.solve(states, limits)
